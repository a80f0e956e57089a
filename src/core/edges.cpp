#include "hatch/edges.hpp"

#include <algorithm>
#include <bit>
#include <cmath>
#include <vector>

namespace hatch {

LineCandidate TraceLine(const BitImage& across_major,
                        const ImageFrame& frame,
                        Family family,
                        const Line& line,
                        const SegmentCheck& check) {
    LineCandidate out;
    out.family = family;
    out.line = line;

    const double c = frame.cell_m;
    const double cos_t = std::cos(line.theta_rad);
    const double sin_t = std::sin(line.theta_rad);
    const bool along_x = family == Family::kAlongX;
    const uint32_t across = across_major.nx();
    const uint32_t steps = across_major.ny();
    const double walk_origin = along_x ? frame.origin_x_m : frame.origin_y_m;
    const double across_origin = along_x ? frame.origin_y_m : frame.origin_x_m;
    const double denom = along_x ? sin_t : cos_t;  // |denom| ≥ cos δ > 0.7 inside the window
    const double along_coef = along_x ? cos_t : sin_t;
    const auto max_gap_cells = static_cast<uint32_t>(std::floor(check.max_gap_m / c + 1e-9));

    // Eq. (2) solved for the across coordinate, in pixel units with the pixel centres at
    // integers: af(i) = af0 + i·daf. The pixels lo = ⌊af⌋ and lo + 1 bracket the line.
    const double af0 =
        ((line.rho_m - (walk_origin + 0.5 * c) * along_coef) / denom - across_origin) / c - 0.5;
    const double daf = -along_coef / denom;
    auto at = [&](uint32_t i) {
        const double w = walk_origin + (i + 0.5) * c;
        const double a = (line.rho_m - w * along_coef) / denom;
        return along_x ? Eigen::Vector2d(w, a) : Eigen::Vector2d(a, w);
    };
    auto row_bits = [&](int64_t row, uint32_t i, uint32_t len) -> uint64_t {
        if (row < 0 || row >= static_cast<int64_t>(across)) {
            return 0;
        }
        return across_major.Bits(static_cast<std::size_t>(row) * steps + i, len);
    };

    bool open = false;
    uint32_t first = 0, last = 0, hits = 0;
    uint32_t best_first = 0, best_last = 0, best_hits = 0;
    bool have_best = false;
    auto close = [&] {
        if (open && (!have_best || last - first > best_last - best_first)) {
            best_first = first;
            best_last = last;
            best_hits = hits;
            have_best = true;
        }
    };
    // A run of hit steps [s0, s1]: continue the open segment across a bounded gap or start anew.
    auto add_run = [&](uint32_t s0, uint32_t s1) {
        if (!open || s0 - last - 1U > max_gap_cells) {
            close();
            open = true;
            first = s0;
            hits = 0;
        }
        last = s1;
        hits += s1 - s0 + 1U;
    };

    // ⌊af⌋ of the first step. The next piece's is this one's ± 1 whenever |daf| < 1/2: af(i) is
    // monotone in i (rounding preserves order), moves by less than one cell per step, and the
    // piece ends where ⌊af⌋ changes. Taking it so, rather than as ⌊af(j + 1)⌋, leaves the
    // pieces independent of each other: each piece's division no longer waits for the end of
    // the piece before, a chain of dependent floating-point steps that bounded this loop.
    double lo_d = std::floor(af0 + 0U * daf);
    const bool next_piece_known = std::abs(daf) < 0.5;
    const double piece_step = daf > 0.0 ? 1.0 : -1.0;
    uint32_t i = 0;
    while (i < steps) {
        // The piece of steps over which ⌊af⌋ stays the same (≥ 1/|daf| ≈ 11 steps for δ = 5°).
        if (!next_piece_known) {
            lo_d = std::floor(af0 + i * daf);
        }
        uint32_t j = steps - 1U;
        if (daf > 1e-12) {
            j = static_cast<uint32_t>(std::clamp(std::ceil((lo_d + 1.0 - af0) / daf) - 1.0,
                                                 static_cast<double>(i), static_cast<double>(j)));
        } else if (daf < -1e-12) {
            j = static_cast<uint32_t>(std::clamp(std::ceil((lo_d - af0) / daf) - 1.0,
                                                 static_cast<double>(i), static_cast<double>(j)));
        }
        // The division above can land one step off; settle j against the per-step definition.
        while (j > i && std::floor(af0 + j * daf) != lo_d) {
            --j;
        }
        while (j + 1U < steps && std::floor(af0 + (j + 1U) * daf) == lo_d) {
            ++j;
        }
        const auto lo = static_cast<int64_t>(lo_d);
        if (lo >= -1 && lo < static_cast<int64_t>(across)) {
            for (uint32_t base = i; base <= j; base += 64U) {
                const uint32_t len = std::min(64U, j - base + 1U);
                uint64_t mask = row_bits(lo, base, len) | row_bits(lo + 1, base, len);
                while (mask != 0) {
                    const auto b0 = static_cast<uint32_t>(std::countr_zero(mask));
                    const uint64_t rest = ~(mask >> b0);
                    const uint32_t run =
                        rest == 0 ? 64U - b0 : static_cast<uint32_t>(std::countr_zero(rest));
                    add_run(base + b0, base + b0 + run - 1U);
                    mask = (b0 + run >= 64U) ? 0 : mask & ~((uint64_t{1} << (b0 + run)) - 1U);
                }
            }
        }
        i = j + 1U;
        lo_d += piece_step;
    }
    close();

    if (have_best) {
        out.segment_hits = best_hits;
        out.segment_length_m = (best_last - best_first + 1U) * c / std::abs(denom);
        out.segment_start_m = at(best_first);
        out.segment_end_m = at(best_last);
        out.accepted = out.segment_length_m >= check.min_length_m;
        out.acceptance = out.accepted ? Acceptance::kAbsolute : Acceptance::kNone;
    }
    return out;
}

void SuppressDuplicates(std::span<LineCandidate> candidates, double tolerance_m) {
    std::vector<std::size_t> order;
    for (std::size_t i = 0; i < candidates.size(); ++i) {
        if (candidates[i].accepted) {
            order.push_back(i);
        }
    }
    std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
        return candidates[a].votes > candidates[b].votes;
    });
    auto distance = [](const Line& l, const Eigen::Vector2d& p) {
        return std::abs(p.x() * std::cos(l.theta_rad) + p.y() * std::sin(l.theta_rad) - l.rho_m);
    };
    std::vector<std::size_t> kept;
    for (const std::size_t i : order) {
        LineCandidate& c = candidates[i];
        for (const std::size_t k : kept) {
            const LineCandidate& strong = candidates[k];
            if (strong.family == c.family &&
                distance(strong.line, c.segment_start_m) <= tolerance_m &&
                distance(strong.line, c.segment_end_m) <= tolerance_m) {
                c.accepted = false;
                c.acceptance = Acceptance::kNone;
                c.duplicate = true;
                break;
            }
        }
        if (c.accepted) {
            kept.push_back(i);
        }
    }
}

NearestPair SelectNearest(std::span<const LineCandidate> candidates, Family family) {
    NearestPair out;
    for (std::size_t i = 0; i < candidates.size(); ++i) {
        const LineCandidate& c = candidates[i];
        if (c.family != family || !c.accepted) {
            continue;
        }
        const double rho = c.line.rho_m;
        if (rho < 0.0 && (!out.negative || rho > candidates[*out.negative].line.rho_m)) {
            out.negative = i;
        } else if (rho > 0.0 && (!out.positive || rho < candidates[*out.positive].line.rho_m)) {
            out.positive = i;
        }
    }
    return out;
}

std::optional<Eigen::Vector2d> Intersect(const Line& a, const Line& b) {
    const double ca = std::cos(a.theta_rad), sa = std::sin(a.theta_rad);
    const double cb = std::cos(b.theta_rad), sb = std::sin(b.theta_rad);
    const double det = ca * sb - sa * cb;  // sin(θb − θa)
    if (std::abs(det) < 1e-6) {
        return std::nullopt;
    }
    return Eigen::Vector2d((a.rho_m * sb - b.rho_m * sa) / det,
                           (ca * b.rho_m - cb * a.rho_m) / det);
}

std::optional<std::array<Corner, 4>> CornersFromEdges(const std::array<Edge, 4>& edges) {
    const auto& e = edges;
    const std::array<std::pair<Side, Side>, 4> pairs = {{{Side::kXMin, Side::kYMin},
                                                         {Side::kXMax, Side::kYMin},
                                                         {Side::kXMax, Side::kYMax},
                                                         {Side::kXMin, Side::kYMax}}};
    std::array<Corner, 4> corners;
    for (std::size_t i = 0; i < 4; ++i) {
        const auto [sa, sb] = pairs[i];
        const auto p =
            Intersect(e[static_cast<std::size_t>(sa)].line, e[static_cast<std::size_t>(sb)].line);
        if (!p) {
            return std::nullopt;
        }
        corners[i] = {*p, sa, sb};
    }
    // A proper outline has x_max right of x_min and y_max above y_min at both ends.
    if (!(corners[1].p_m.x() > corners[0].p_m.x() && corners[2].p_m.x() > corners[3].p_m.x() &&
          corners[3].p_m.y() > corners[0].p_m.y() && corners[2].p_m.y() > corners[1].p_m.y())) {
        return std::nullopt;
    }
    Eigen::Vector2d centre = Eigen::Vector2d::Zero();
    for (const Corner& c : corners) {
        centre += c.p_m / 4.0;
    }
    std::sort(corners.begin(), corners.end(), [&](const Corner& a, const Corner& b) {
        const Eigen::Vector2d da = a.p_m - centre, db = b.p_m - centre;
        return std::atan2(da.y(), da.x()) < std::atan2(db.y(), db.x());
    });
    std::size_t nearest = 0;
    for (std::size_t i = 1; i < 4; ++i) {
        if (corners[i].p_m.squaredNorm() < corners[nearest].p_m.squaredNorm()) {
            nearest = i;
        }
    }
    std::rotate(corners.begin(), corners.begin() + static_cast<std::ptrdiff_t>(nearest),
                corners.end());
    return corners;
}

Eigen::Vector2d OutlineSize(const std::array<Corner, 4>& corners) {
    auto at = [&](Side a, Side b) {
        for (const Corner& c : corners) {
            if (c.a == a && c.b == b) {
                return c.p_m;
            }
        }
        return Eigen::Vector2d(0, 0);
    };
    const Eigen::Vector2d c00 = at(Side::kXMin, Side::kYMin), c10 = at(Side::kXMax, Side::kYMin);
    const Eigen::Vector2d c11 = at(Side::kXMax, Side::kYMax), c01 = at(Side::kXMin, Side::kYMax);
    return {0.5 * ((c10 - c00).norm() + (c11 - c01).norm()),
            0.5 * ((c01 - c00).norm() + (c11 - c10).norm())};
}

std::optional<std::array<Corner, 4>> ShrunkOutline(const std::array<Line, 4>& lines,
                                                   const std::array<double, 4>& inward_m,
                                                   const std::array<Corner, 4>& order) {
    std::array<Edge, 4> moved;
    for (std::size_t s = 0; s < 4; ++s) {
        const double sign = (s == 0 || s == 2) ? 1.0 : -1.0;  // the interior lies that way
        moved[s] = {true, {lines[s].rho_m + sign * inward_m[s], lines[s].theta_rad}, 0U, 0.0};
    }
    const auto shrunk = CornersFromEdges(moved);
    if (!shrunk) {
        return std::nullopt;
    }
    std::array<Corner, 4> out = order;
    for (std::size_t i = 0; i < 4; ++i) {
        for (const Corner& c : *shrunk) {
            if (c.a == order[i].a && c.b == order[i].b) {
                out[i] = c;
            }
        }
    }
    return out;
}

}  // namespace hatch
