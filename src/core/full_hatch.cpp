#include "hatch/full_hatch.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <stdexcept>
#include <vector>

namespace hatch {

namespace {

constexpr std::array<Side, 4> kSides = {Side::kXMin, Side::kXMax, Side::kYMin, Side::kYMax};

std::size_t Idx(Side s) {
    return static_cast<std::size_t>(s);
}

std::string Num2(double v) {
    char buf[48];
    std::snprintf(buf, sizeof buf, "%.2f", v);
    return buf;
}
std::string Num1(double v) {
    char buf[48];
    std::snprintf(buf, sizeof buf, "%.1f", v);
    return buf;
}

bool Finite(const LineCandidate& c) {
    return std::isfinite(c.line.rho_m) && std::isfinite(c.line.theta_rad) &&
           std::isfinite(c.segment_length_m) && c.segment_start_m.allFinite() &&
           c.segment_end_m.allFinite();
}

// Signed distance of p from l along its normal.
double Offset(const Line& l, const Eigen::Vector2d& p) {
    return p.x() * std::cos(l.theta_rad) + p.y() * std::sin(l.theta_rad) - l.rho_m;
}
double Along(const Line& l, const Eigen::Vector2d& p) {
    return -std::sin(l.theta_rad) * p.x() + std::cos(l.theta_rad) * p.y();
}

// Thickness of the occupied band across a line, from the image: at each step of the segment,
// the run of set pixels through the line's pixel (either of the two that bracket it); the
// median over the steps where the line's pixel is set. A coaming plate's face is 1–2 pixels;
// heaped ore against the wall sets pixels over a broad, ragged band.
double BandFromImage(const LineCandidate& c,
                     const BitImage& img,
                     const ImageFrame& f,
                     double half_width_m) {
    const bool along_x = c.family == Family::kAlongX;  // PM^x: walk m, across n
    const double cell = f.cell_m;
    const auto walk_n = static_cast<int64_t>(along_x ? img.nx() : img.ny());
    const auto across_n = static_cast<int64_t>(along_x ? img.ny() : img.nx());
    const double walk_o = along_x ? f.origin_x_m : f.origin_y_m;
    const double across_o = along_x ? f.origin_y_m : f.origin_x_m;
    const double cos_t = std::cos(c.line.theta_rad), sin_t = std::sin(c.line.theta_rad);
    const double denom = along_x ? sin_t : cos_t;
    const double coef = along_x ? cos_t : sin_t;
    if (std::abs(denom) < 0.5 || walk_n <= 0 || across_n <= 0 || !(cell > 0.0)) {
        return 0.0;
    }
    auto test = [&](int64_t w, int64_t a) {
        if (a < 0 || a >= across_n) {
            return false;
        }
        return along_x ? img.Test(static_cast<uint32_t>(w), static_cast<uint32_t>(a))
                       : img.Test(static_cast<uint32_t>(a), static_cast<uint32_t>(w));
    };
    const double w0 = along_x ? c.segment_start_m.x() : c.segment_start_m.y();
    const double w1 = along_x ? c.segment_end_m.x() : c.segment_end_m.y();
    const auto first =
        std::clamp(static_cast<int64_t>(std::floor((std::min(w0, w1) - walk_o) / cell)), int64_t{0},
                   walk_n - 1);
    const auto last =
        std::clamp(static_cast<int64_t>(std::floor((std::max(w0, w1) - walk_o) / cell)), int64_t{0},
                   walk_n - 1);
    const auto reach = static_cast<int64_t>(std::ceil(half_width_m / cell));
    std::vector<int64_t> runs;
    runs.reserve(static_cast<std::size_t>(last - first + 1));
    for (int64_t w = first; w <= last; ++w) {
        const double walk = walk_o + (static_cast<double>(w) + 0.5) * cell;
        const double across = (c.line.rho_m - walk * coef) / denom;
        const auto a = static_cast<int64_t>(std::floor((across - across_o) / cell - 0.5));
        int64_t seed = -1;
        if (test(w, a)) {
            seed = a;
        } else if (test(w, a + 1)) {
            seed = a + 1;
        }
        if (seed < 0) {
            continue;
        }
        int64_t lo = seed, hi = seed;
        while (lo - 1 >= seed - reach && test(w, lo - 1)) {
            --lo;
        }
        while (hi + 1 <= seed + reach && test(w, hi + 1)) {
            ++hi;
        }
        runs.push_back(hi - lo + 1);
    }
    if (runs.empty()) {
        return 0.0;
    }
    const auto mid = runs.begin() + static_cast<std::ptrdiff_t>(runs.size() / 2);
    std::nth_element(runs.begin(), mid, runs.end());
    return static_cast<double>(*mid) * cell;
}

// Without the images: the other candidate lines that run beside this one over most of its
// segment, chained while they are within 1.5 cells of each other. A thin plate has one or two
// near duplicates; a thick band yields a ladder of parallel peaks.
double BandFromNeighbours(const CycleResult& cycle, std::size_t i, double half_width_m) {
    const LineCandidate& me = cycle.candidates[i];
    const double a0 = Along(me.line, me.segment_start_m), a1 = Along(me.line, me.segment_end_m);
    const double lo = std::min(a0, a1), hi = std::max(a0, a1);
    std::vector<double> offsets{0.0};
    double cell = 0.05;
    for (std::size_t k = 0; k < cycle.candidates.size(); ++k) {
        const LineCandidate& o = cycle.candidates[k];
        if (k == i || o.family != me.family || !Finite(o) || o.segment_length_m <= 0.0) {
            continue;
        }
        const double b0 = Along(me.line, o.segment_start_m), b1 = Along(me.line, o.segment_end_m);
        const double overlap = std::min(hi, std::max(b0, b1)) - std::max(lo, std::min(b0, b1));
        if (overlap < 0.5 * std::min(hi - lo, o.segment_length_m)) {
            continue;
        }
        const double d = Offset(me.line, 0.5 * (o.segment_start_m + o.segment_end_m));
        if (std::abs(d) <= half_width_m) {
            offsets.push_back(d);
        }
    }
    std::sort(offsets.begin(), offsets.end());
    const auto self =
        static_cast<std::size_t>(std::find(offsets.begin(), offsets.end(), 0.0) - offsets.begin());
    std::size_t b = self, e = self;
    while (b > 0 && offsets[b] - offsets[b - 1] <= 1.5 * cell) {
        --b;
    }
    while (e + 1 < offsets.size() && offsets[e + 1] - offsets[e] <= 1.5 * cell) {
        ++e;
    }
    return offsets[e] - offsets[b] + cell;
}

struct Hypothesis {
    int neg = -1, pos = -1;  // candidate indices; −1: inferred from the other and the size
    double score = -1e300;
    double nearness_m = 1e300;  // Σ|ρ| of the walls: ties go to the smaller (safer) opening
};

}  // namespace

void FullHatchConfig::Validate() const {
    auto positive = [](double v, const char* name) {
        if (!(std::isfinite(v) && v > 0.0)) {
            throw std::invalid_argument(std::string("full_hatch.") + name + " must be > 0");
        }
    };
    positive(size_tolerance_m, "size_tolerance_m");
    positive(parallel_tolerance_rad, "parallel_tolerance_rad");
    positive(min_segment_m, "min_segment_m");
    positive(reference_length_m, "reference_length_m");
    positive(band_half_width_m, "band_half_width_m");
    positive(steel_max_band_m, "steel_max_band_m");
    if (!(std::isfinite(min_fill) && min_fill >= 0.0 && min_fill <= 1.0)) {
        throw std::invalid_argument("full_hatch.min_fill must be in [0, 1]");
    }
    if (!(std::isfinite(inferred_penalty) && inferred_penalty >= 0.0)) {
        throw std::invalid_argument("full_hatch.inferred_penalty must be ≥ 0");
    }
    if (known_size_m && !(std::isfinite(known_size_m->x()) && known_size_m->x() > 0.0 &&
                          std::isfinite(known_size_m->y()) && known_size_m->y() > 0.0)) {
        throw std::invalid_argument("full_hatch.known_size_m must be > 0 on both axes");
    }
}

KnownSize KnownSizeFromTrack(const SizePrior& prior) {
    KnownSize k;
    k.size_m = prior.size_m;
    for (std::size_t a = 0; a < 2; ++a) {
        const double s = prior.size_m(static_cast<Eigen::Index>(a));
        k.source[a] = prior.from_config[a]
                          ? "config (" + Num2(s) + " m)"
                          : "the track (" + Num2(s) + " m, " + std::to_string(prior.cycles_old[a]) +
                                " cycles old)";
    }
    return k;
}

KnownSize KnownSizeFromConfig(const Eigen::Vector2d& size_m) {
    KnownSize k;
    k.size_m = size_m;
    k.source = {"config (" + Num2(size_m.x()) + " m)", "config (" + Num2(size_m.y()) + " m)"};
    return k;
}

LineShape MeasureLineShape(const CycleResult& cycle,
                           std::size_t i,
                           const FullHatchConfig& config,
                           const FullHatchImages* images) {
    LineShape shape;
    if (i >= cycle.candidates.size() || !Finite(cycle.candidates[i])) {
        return shape;
    }
    const LineCandidate& c = cycle.candidates[i];
    const bool along_x = c.family == Family::kAlongX;
    const double cell =
        images != nullptr && images->frame.cell_m > 0.0 ? images->frame.cell_m : 0.05;
    // Steps of the segment along the walk axis (TraceLine counts hits per step).
    const double denom =
        std::abs(along_x ? std::sin(c.line.theta_rad) : std::cos(c.line.theta_rad));
    const double steps = c.segment_length_m * denom / cell;
    shape.fill =
        steps > 0.0 ? std::clamp(static_cast<double>(c.segment_hits) / steps, 0.0, 1.0) : 0.0;
    const BitImage* img =
        images == nullptr ? nullptr : (along_x ? images->image_x : images->image_y);
    shape.band_m = img != nullptr ? BandFromImage(c, *img, images->frame, config.band_half_width_m)
                                  : BandFromNeighbours(cycle, i, config.band_half_width_m);
    shape.steel = shape.fill >= config.min_fill && shape.band_m <= config.steel_max_band_m;
    return shape;
}

FullHatchFit FitFullHatch(const CycleResult& cycle,
                          const KnownSize& size,
                          const FullHatchConfig& config,
                          const FullHatchImages* images) {
    FullHatchFit fit;
    for (const Side s : kSides) {
        fit.walls[Idx(s)].side = s;
    }
    // Shape of every candidate once.
    std::vector<LineShape> shapes(cycle.candidates.size());
    std::vector<bool> usable(cycle.candidates.size(), false);
    for (std::size_t i = 0; i < cycle.candidates.size(); ++i) {
        const LineCandidate& c = cycle.candidates[i];
        if (c.duplicate || !Finite(c) || c.segment_length_m < config.min_segment_m ||
            c.line.rho_m == 0.0) {
            continue;
        }
        shapes[i] = MeasureLineShape(cycle, i, config, images);
        if (!shapes[i].steel) {
            ++fit.candidates_rejected_as_cargo;
            continue;
        }
        usable[i] = true;
    }
    auto weight = [&](int i) {
        const auto k = static_cast<std::size_t>(i);
        return shapes[k].fill *
               std::min(1.0, cycle.candidates[k].segment_length_m / config.reference_length_m);
    };

    std::string reasons;
    for (std::size_t axis = 0; axis < 2; ++axis) {
        const Family fam = axis == 0 ? Family::kAlongY : Family::kAlongX;
        const Side lo_side = axis == 0 ? Side::kXMin : Side::kYMin;
        const Side hi_side = axis == 0 ? Side::kXMax : Side::kYMax;
        const double want = size.size_m(static_cast<Eigen::Index>(axis));
        std::vector<int> neg, pos;
        for (std::size_t i = 0; i < cycle.candidates.size(); ++i) {
            if (usable[i] && cycle.candidates[i].family == fam) {
                (cycle.candidates[i].line.rho_m < 0.0 ? neg : pos).push_back(static_cast<int>(i));
            }
        }
        Hypothesis best;
        auto consider = [&](const Hypothesis& h) {
            if (h.score > best.score + 1e-9 ||
                (std::abs(h.score - best.score) <= 1e-9 && h.nearness_m < best.nearness_m)) {
                best = h;
            }
        };
        auto rho = [&](int i) { return cycle.candidates[static_cast<std::size_t>(i)].line.rho_m; };
        auto theta = [&](int i) {
            return cycle.candidates[static_cast<std::size_t>(i)].line.theta_rad;
        };
        if (std::isfinite(want) && want > 0.0) {
            for (const int i : neg) {
                for (const int j : pos) {
                    const double err = std::abs(rho(j) - rho(i) - want);
                    if (err > config.size_tolerance_m ||
                        std::abs(theta(i) - theta(j)) > config.parallel_tolerance_rad) {
                        continue;
                    }
                    consider({i, j, weight(i) + weight(j) - 0.5 * err / config.size_tolerance_m,
                              std::abs(rho(i)) + std::abs(rho(j))});
                }
            }
            // One wall seen, the other placed from the size (it must stay on its own side).
            for (const int i : neg) {
                if (rho(i) + want > 0.0) {
                    consider({i, -1, weight(i) - config.inferred_penalty,
                              std::abs(rho(i)) + std::abs(rho(i) + want)});
                }
            }
            for (const int j : pos) {
                if (rho(j) - want < 0.0) {
                    consider({-1, j, weight(j) - config.inferred_penalty,
                              std::abs(rho(j)) + std::abs(rho(j) - want)});
                }
            }
        }
        if (best.neg < 0 && best.pos < 0) {
            if (!reasons.empty()) {
                reasons += "; ";
            }
            reasons += std::string("no ") + (axis == 0 ? "x" : "y") +
                       " wall that looks like steel" +
                       (std::isfinite(want) && want > 0.0 ? "" : " (no size to fit)");
            continue;
        }
        // Fill in the two walls of this axis.
        auto set_seen = [&](Side s, int i) {
            FullHatchWall& w = fit.walls[Idx(s)];
            const LineCandidate& c = cycle.candidates[static_cast<std::size_t>(i)];
            w.source = c.accepted ? WallSource::kAccepted : WallSource::kPartial;
            w.observed = true;
            w.candidate = i;
            w.line = c.line;
            w.length_m = c.segment_length_m;
            w.shape = shapes[static_cast<std::size_t>(i)];
            w.note = std::string(SideName(s)) +
                     (c.accepted ? " observed (accepted line, " + Num1(c.segment_length_m) + " m)"
                                 : " observed in part (" + Num1(c.segment_length_m) +
                                       " m of line, too short for the pipeline alone; it "
                                       "pairs with the opposite wall at the size from " +
                                       size.source[axis] + ")");
            ++fit.walls_observed;
        };
        auto set_inferred = [&](Side s, int from) {
            FullHatchWall& w = fit.walls[Idx(s)];
            const LineCandidate& c = cycle.candidates[static_cast<std::size_t>(from)];
            const double sign = s == lo_side ? -1.0 : 1.0;
            w.source = WallSource::kInferred;
            w.observed = false;
            w.line = {c.line.rho_m + sign * want, c.line.theta_rad};
            w.note = std::string(SideName(s)) + " not seen: placed " + Num2(want) + " m from " +
                     SideName(s == lo_side ? hi_side : lo_side) + ", size from " +
                     size.source[axis];
        };
        if (best.neg >= 0) {
            set_seen(lo_side, best.neg);
        } else {
            set_inferred(lo_side, best.pos);
        }
        if (best.pos >= 0) {
            set_seen(hi_side, best.pos);
        } else {
            set_inferred(hi_side, best.neg);
        }
    }

    for (const Side s : kSides) {
        const FullHatchWall& w = fit.walls[Idx(s)];
        const Edge& e = cycle.edges[Idx(s)];
        if (w.source == WallSource::kInferred ||
            (w.observed &&
             (!e.valid || e.line.rho_m != w.line.rho_m || e.line.theta_rad != w.line.theta_rad))) {
            fit.differs_from_cycle = true;
        }
    }
    if (!reasons.empty()) {
        fit.reason = reasons;
        return fit;
    }
    std::array<Edge, 4> lines;
    for (const Side s : kSides) {
        lines[Idx(s)] = {true, fit.walls[Idx(s)].line, 0U, fit.walls[Idx(s)].length_m};
    }
    const auto corners = CornersFromEdges(lines);
    if (!corners) {
        fit.reason = "the fitted walls do not form a hatch outline around the origin";
        return fit;
    }
    fit.corners = *corners;
    // Size along x: the mean length of the two sides joining corners on the same y wall
    // (and along y likewise), as the pipeline measures it.
    fit.size_m.setZero();
    for (std::size_t i = 0; i < 4; ++i) {
        for (std::size_t j = i + 1; j < 4; ++j) {
            const Corner& p = fit.corners[i];
            const Corner& q = fit.corners[j];
            if (p.b == q.b) {
                fit.size_m.x() += 0.5 * (p.p_m - q.p_m).norm();
            } else if (p.a == q.a) {
                fit.size_m.y() += 0.5 * (p.p_m - q.p_m).norm();
            }
        }
    }
    fit.found = true;
    return fit;
}

EdgeObservations ObservationsFromFit(const FullHatchFit& fit, const CycleResult& cycle) {
    EdgeObservations out;
    for (const Side s : kSides) {
        const FullHatchWall& w = fit.walls[Idx(s)];
        if (!w.observed || w.candidate < 0 ||
            static_cast<std::size_t>(w.candidate) >= cycle.candidates.size()) {
            continue;
        }
        const LineCandidate& c = cycle.candidates[static_cast<std::size_t>(w.candidate)];
        EdgeObservation& o = out.edges[Idx(s)];
        o.present = true;
        o.line = w.line;
        o.length_m = w.length_m;
        o.has_midpoint = true;
        o.midpoint_m = 0.5 * (c.segment_start_m + c.segment_end_m);
    }
    return out;
}

}  // namespace hatch
