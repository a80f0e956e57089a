#include "hatch/edges.hpp"

#include <algorithm>
#include <cmath>
#include <vector>

namespace hatch {

const char* SideName(Side s) {
    switch (s) {
        case Side::kXMin:
            return "x_min";
        case Side::kXMax:
            return "x_max";
        case Side::kYMin:
            return "y_min";
        case Side::kYMax:
            return "y_max";
    }
    return "?";
}

LineCandidate TraceLine(const BitImage& image,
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
    // Walk the axis the line runs along; solve Eq. (2) for the other coordinate.
    const uint32_t steps = along_x ? image.nx() : image.ny();
    const uint32_t across = along_x ? image.ny() : image.nx();
    const double walk_origin = along_x ? frame.origin_x_m : frame.origin_y_m;
    const double across_origin = along_x ? frame.origin_y_m : frame.origin_x_m;
    const double denom = along_x ? sin_t : cos_t;  // |denom| ≥ cos δ > 0.7 inside the window
    const double along_coef = along_x ? cos_t : sin_t;
    const auto max_gap_cells = static_cast<uint32_t>(std::floor(check.max_gap_m / c + 1e-9));

    auto at = [&](uint32_t i) {
        const double w = walk_origin + (i + 0.5) * c;
        const double a = (line.rho_m - w * along_coef) / denom;
        return along_x ? Eigen::Vector2d(w, a) : Eigen::Vector2d(a, w);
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

    for (uint32_t i = 0; i < steps; ++i) {
        const double w = walk_origin + (i + 0.5) * c;
        const double a = (line.rho_m - w * along_coef) / denom;
        // The two pixels whose centres bracket the line (each within one cell of it).
        const double af = (a - across_origin) / c - 0.5;
        if (!(af > -1.0 && af < static_cast<double>(across))) {
            continue;
        }
        const auto lo = static_cast<int64_t>(std::floor(af));
        bool hit = false;
        for (int64_t j = lo; j <= lo + 1 && !hit; ++j) {
            if (j < 0 || j >= static_cast<int64_t>(across)) {
                continue;
            }
            const auto ju = static_cast<uint32_t>(j);
            hit = along_x ? image.Test(i, ju) : image.Test(ju, i);
        }
        if (!hit) {
            continue;
        }
        if (!open || i - last - 1U > max_gap_cells) {
            close();
            open = true;
            first = i;
            hits = 0;
        }
        last = i;
        ++hits;
    }
    close();

    if (have_best) {
        out.segment_hits = best_hits;
        out.segment_length_m = (best_last - best_first + 1U) * c / std::abs(denom);
        out.segment_start_m = at(best_first);
        out.segment_end_m = at(best_last);
        out.accepted = out.segment_length_m >= check.min_length_m;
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

}  // namespace hatch
