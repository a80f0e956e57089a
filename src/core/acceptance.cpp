#include "hatch/acceptance.hpp"

#include "hatch/edges.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <stdexcept>
#include <string>

namespace hatch {

namespace {

Family FamilyOf(std::size_t side) {
    return side < 2 ? Family::kAlongY : Family::kAlongX;  // x_min, x_max lie along y
}
bool Negative(std::size_t side) {
    return side == 0 || side == 2;
}
bool Finite(const LineCandidate& c) {
    return std::isfinite(c.line.rho_m) && std::isfinite(c.line.theta_rad) &&
           std::isfinite(c.segment_length_m) && c.segment_start_m.allFinite() &&
           c.segment_end_m.allFinite();
}

std::size_t SideOf(const LineCandidate& c) {
    const bool negative = c.line.rho_m < 0.0;
    return c.family == Family::kAlongY ? (negative ? 0U : 1U) : (negative ? 2U : 3U);
}

// How far the segment of `across` runs on past the line ρ = n·p of normal n, away from the
// origin (m).
double RunsOnPast(const Eigen::Vector2d& n, double rho_m, const LineCandidate& across) {
    const double outward = rho_m < 0.0 ? -1.0 : 1.0;
    return std::max(outward * (n.dot(across.segment_start_m) - rho_m),
                    outward * (n.dot(across.segment_end_m) - rho_m));
}

// A coaming's walls end at its corners. When both walls across a line run on past it for more
// than max_overrun_m, the line lies inside the opening: a ridge or a heap's edge of cargo that
// tops out at the coaming's level, which Eq. (7)'s nearest-line rule would take for the wall
// and so make the hatch metres too short.
bool InsideAcross(const LineCandidate& w,
                  const LineCandidate& a0,
                  const LineCandidate& a1,
                  const AcceptanceConfig& cfg) {
    const Eigen::Vector2d n(std::cos(w.line.theta_rad), std::sin(w.line.theta_rad));
    return RunsOnPast(n, w.line.rho_m, a0) > cfg.max_overrun_m &&
           RunsOnPast(n, w.line.rho_m, a1) > cfg.max_overrun_m;
}

// Whether two Hough lines of one frame run parallel, as opposite walls of a coaming do. A
// peak's θ is known only to about 2·b_b·c / the length of its segment: Eq. (6)'s blur leaves a
// wall's pixels in a band 1 + 2·b_b cells wide, and every line that turns less than that over
// the segment crosses all of the band and ties for the peak. A short piece of a heaped wall
// leaves peaks over several degrees (seed 12's 1.2-1.8 m ends: up to 10° apart). The doubts of
// both lines add; the floor is what a real coaming departs from a rectangle.
bool Parallel(const LineCandidate& a,
              const LineCandidate& b,
              const PipelineConfig& pc,
              const AcceptanceConfig& cfg) {
    const double band_cells = std::max(1, 2 * pc.blur_cells);
    const double gate =
        cfg.gate_floor_theta_rad +
        band_cells * pc.cell_size_m * (1.0 / a.segment_length_m + 1.0 / b.segment_length_m);
    return std::abs(std::remainder(a.line.theta_rad - b.line.theta_rad, 2.0 * std::numbers::pi)) <=
           gate;
}

// A level frame: on each side the innermost line that tops out at one depth.
struct Frame {
    std::array<int, 4> wall{-1, -1, -1, -1};
    int sides = 0;  ///< sides with a wall
    double depth_m = 0.0;
    double area_m2 = 0.0;
    bool complete = false;  ///< four walls making an outline within the size bounds
};

// `a` lies inside `b`: on every side both have (two at least), a's wall is nearer the origin.
bool Inside(const Frame& a, const Frame& b, std::span<const LineCandidate> c) {
    int common = 0;
    for (std::size_t s = 0; s < 4; ++s) {
        if (a.wall[s] < 0 || b.wall[s] < 0) {
            continue;
        }
        ++common;
        if (!(std::abs(c[static_cast<std::size_t>(a.wall[s])].line.rho_m) <
              std::abs(c[static_cast<std::size_t>(b.wall[s])].line.rho_m) - 0.2)) {
            return false;
        }
    }
    return common >= 2;
}

// The frame at `depth_m` among `pool` (candidates whose top is known): per side the innermost
// line topping out within the tolerance of it, parallel to the opposite side's, lying between
// the two sides across it and covering min_expected_fraction of their span. Three passes, as
// each side's span depends on the sides across it.
Frame BuildFrame(const HatchPipeline& pipeline,
                 std::span<LineCandidate> c,
                 const std::vector<std::size_t>& pool,
                 double depth_m,
                 const AcceptanceConfig& cfg) {
    Frame f;
    f.depth_m = depth_m;
    std::array<std::vector<std::size_t>, 4> members;
    for (const std::size_t i : pool) {
        if (std::abs(*c[i].top_depth_m - depth_m) <= cfg.top_tolerance_m) {
            members[SideOf(c[i])].push_back(i);
        }
    }
    for (auto& m : members) {
        std::sort(m.begin(), m.end(), [&](std::size_t a, std::size_t b) {
            return std::abs(c[a].line.rho_m) < std::abs(c[b].line.rho_m);
        });
    }
    for (std::size_t s = 0; s < 4; ++s) {
        f.wall[s] = members[s].empty() ? -1 : static_cast<int>(members[s].front());
    }
    // The fraction of the span each side's wall must cover: min_expected_fraction, or
    // last_wall_fraction for a side chosen as the frame's last (below).
    std::array<double, 4> fraction;
    fraction.fill(cfg.min_expected_fraction);
    // Within the gate of the opposite side's direction (Eq. (7)'s walls are parallel).
    auto parallel = [&](std::size_t s, const LineCandidate& w) {
        const int opp = f.wall[s ^ 1U];
        return opp < 0 || Parallel(w, c[static_cast<std::size_t>(opp)], pipeline.config(), cfg);
    };
    auto choose = [&](std::size_t s, bool last) {
        const std::size_t a0 = s < 2 ? 2 : 0, a1 = a0 + 1;
        const bool spanned = f.wall[a0] >= 0 && f.wall[a1] >= 0;
        double need = cfg.min_segment_m, lo = -1e300, hi = 1e300;
        const LineCandidate* across0 = spanned ? &c[static_cast<std::size_t>(f.wall[a0])] : nullptr;
        const LineCandidate* across1 = spanned ? &c[static_cast<std::size_t>(f.wall[a1])] : nullptr;
        if (spanned) {
            const double r0 = c[static_cast<std::size_t>(f.wall[a0])].line.rho_m;
            const double r1 = c[static_cast<std::size_t>(f.wall[a1])].line.rho_m;
            need = std::max(need, fraction[s] * std::abs(r1 - r0));
            lo = std::min(r0, r1) - 0.5;
            hi = std::max(r0, r1) + 0.5;
        }
        // The innermost line that qualifies, and then the longest of those within half a
        // metre of it: a long wall leaves Hough peaks at neighbouring θ that cross it in a
        // few metres of segment, a little inside; the wall's own line is the long one.
        f.wall[s] = -1;
        double first_rho = 0.0;
        for (const std::size_t i : members[s]) {
            const LineCandidate& w = c[i];
            if (f.wall[s] >= 0 && std::abs(w.line.rho_m) > first_rho + 0.5) {
                break;
            }
            if (w.segment_length_m < need) {
                continue;
            }
            const Eigen::Vector2d mid = 0.5 * (w.segment_start_m + w.segment_end_m);
            const double along = w.family == Family::kAlongY ? mid.y() : mid.x();
            if (along < lo || along > hi || (spanned && InsideAcross(w, *across0, *across1, cfg))) {
                continue;
            }
            // Parallel to the opposite side is checked once the frame stands (below): two
            // neighbouring peaks can be parallel to each other and not to the walls. The last
            // wall's opposite stands already: a short piece leaves peaks over a few θ bins,
            // all as long, and the one parallel to it is the piece's direction.
            if (f.wall[s] < 0) {
                f.wall[s] = static_cast<int>(i);
                first_rho = std::abs(w.line.rho_m);
                continue;
            }
            const LineCandidate& held = c[static_cast<std::size_t>(f.wall[s])];
            if (last && parallel(s, held) != parallel(s, w)) {
                if (parallel(s, w)) {
                    f.wall[s] = static_cast<int>(i);
                }
            } else if (w.segment_length_m > held.segment_length_m) {
                f.wall[s] = static_cast<int>(i);
            }
        }
    };
    for (int pass = 0; pass < 3; ++pass) {
        for (std::size_t s = 0; s < 4; ++s) {
            choose(s, false);
        }
    }
    // Three sides stand and the fourth has no line of the usual length at their level: cargo
    // heaped against that wall leaves a piece of its top in view. Three level walls fix the
    // depth and the span, and the piece must top out there, lie between the walls across it
    // and run parallel to its opposite wall (checked below), so a shorter piece is taken.
    const bool three =
        (f.wall[0] >= 0) + (f.wall[1] >= 0) + (f.wall[2] >= 0) + (f.wall[3] >= 0) == 3;
    if (three && cfg.last_wall_fraction < cfg.min_expected_fraction) {
        for (std::size_t s = 0; s < 4; ++s) {
            if (f.wall[s] < 0) {
                fraction[s] = cfg.last_wall_fraction;
                choose(s, true);
                if (f.wall[s] < 0) {
                    fraction[s] = cfg.min_expected_fraction;
                }
            }
        }
    }
    // The last pass chose each side against the others' choices of that pass or the one
    // before: check every wall against the frame as it stands, and drop what no longer fits.
    for (std::size_t s = 0; s < 4; ++s) {
        if (f.wall[s] < 0) {
            continue;
        }
        const LineCandidate& w = c[static_cast<std::size_t>(f.wall[s])];
        const std::size_t a0 = s < 2 ? 2 : 0, a1 = a0 + 1;
        bool fits = true;
        if (f.wall[a0] >= 0 && f.wall[a1] >= 0) {
            const double r0 = c[static_cast<std::size_t>(f.wall[a0])].line.rho_m;
            const double r1 = c[static_cast<std::size_t>(f.wall[a1])].line.rho_m;
            const Eigen::Vector2d mid = 0.5 * (w.segment_start_m + w.segment_end_m);
            const double along = w.family == Family::kAlongY ? mid.y() : mid.x();
            fits = w.segment_length_m >=
                       std::max(cfg.min_segment_m, fraction[s] * std::abs(r1 - r0)) &&
                   along >= std::min(r0, r1) - 0.5 && along <= std::max(r0, r1) + 0.5 &&
                   !InsideAcross(w, c[static_cast<std::size_t>(f.wall[a0])],
                                 c[static_cast<std::size_t>(f.wall[a1])], cfg);
        }
        fits = fits && parallel(s, w);
        if (!fits) {
            f.wall[s] = -1;
        }
    }
    for (std::size_t s = 0; s < 4; ++s) {
        f.sides += f.wall[s] >= 0 ? 1 : 0;
    }
    std::array<Edge, 4> edges;
    for (std::size_t s = 0; s < 4; ++s) {
        if (f.wall[s] < 0) {
            return f;
        }
        edges[s] = {true, c[static_cast<std::size_t>(f.wall[s])].line, 0U, 0.0};
    }
    const auto corners = CornersFromEdges(edges);
    if (!corners) {
        return f;
    }
    // The size bounds as OutlineFromEdges applies them (the box around the corners of a car
    // turned 3.4° is 1 m wider than the car: seed 12's scene 16 lost its only frame to that).
    const Eigen::Vector2d size = OutlineSize(*corners);
    const PipelineConfig& pc = pipeline.config();
    f.complete = size.x() >= pc.min_length_x_m && size.y() >= pc.min_width_y_m &&
                 size.x() <= pc.max_length_x_m && size.y() <= pc.max_width_y_m;
    f.area_m2 = size.x() * size.y();
    return f;
}

// A line the wall-top check refuses: no longer accepted, and marked for its top.
void Refuse(LineCandidate& c, WallTops& out) {
    c.accepted = false;
    c.acceptance = Acceptance::kNone;
    c.top_mismatch = true;
    ++out.refused;
}

// Every accepted line refused: nothing of this scan is known to be the coaming.
void RefuseEveryWall(std::span<LineCandidate> candidates, WallTops& out) {
    for (LineCandidate& c : candidates) {
        if (c.accepted) {
            Refuse(c, out);
        }
    }
}

void AddNote(WallTops& out, const char* text) {
    out.note += (out.note.empty() ? "" : "; ") + std::string(text);
}

// Eq. (7)'s choice on each side, indexed by Side.
using Picks = std::array<std::optional<std::size_t>, 4>;

struct LevelFrames {
    std::vector<Frame> full;     ///< three sides or more
    std::vector<Frame> partial;  ///< two sides
};

// The level frames: one per group of the depths the longest lines of each side top out at,
// the depths of a group within the tolerance of the next.
LevelFrames FramesByDepth(const HatchPipeline& pipeline,
                          std::span<LineCandidate> candidates,
                          const AcceptanceConfig& config) {
    // The longest lines of each side: a wall is among them, and measuring every cargo ripple's
    // top would cost more than the rest of the scan's end.
    constexpr std::size_t kPerSide = 12;
    std::array<std::vector<std::size_t>, 4> by_side;
    for (std::size_t i = 0; i < candidates.size(); ++i) {
        const LineCandidate& c = candidates[i];
        if (!c.duplicate && Finite(c) && c.line.rho_m != 0.0 &&
            c.segment_length_m >= config.min_segment_m) {
            by_side[SideOf(c)].push_back(i);
        }
    }
    std::vector<std::size_t> pool;
    std::vector<double> depths;
    for (std::vector<std::size_t>& side : by_side) {
        std::sort(side.begin(), side.end(), [&](std::size_t a, std::size_t b) {
            return candidates[a].segment_length_m > candidates[b].segment_length_m;
        });
        side.resize(std::min(side.size(), kPerSide));
        for (const std::size_t i : side) {
            if (pipeline.MeasuredTop(candidates[i])) {
                pool.push_back(i);
                depths.push_back(*candidates[i].top_depth_m);
            }
        }
    }
    std::sort(depths.begin(), depths.end());
    LevelFrames out;
    for (std::size_t lo = 0; lo < depths.size();) {
        std::size_t hi = lo;
        while (hi + 1 < depths.size() && depths[hi + 1] - depths[hi] <= config.top_tolerance_m) {
            ++hi;
        }
        Frame f = BuildFrame(pipeline, candidates, pool, 0.5 * (depths[lo] + depths[hi]), config);
        if (f.sides >= 3) {
            out.full.push_back(f);
        } else if (f.sides == 2) {
            out.partial.push_back(f);
        }
        lo = hi + 1;
    }
    return out;
}

// The innermost frame, when one is: no other lies inside it. More than one (frames that cross)
// is ambiguous unless one has more sides.
const Frame* Innermost(const std::vector<Frame>& frames, std::span<const LineCandidate> c) {
    std::vector<const Frame*> inner;
    for (const Frame& f : frames) {
        bool has_inside = false;
        for (const Frame& g : frames) {
            has_inside = has_inside || (&g != &f && Inside(g, f, c));
        }
        if (!has_inside) {
            inner.push_back(&f);
        }
    }
    std::sort(inner.begin(), inner.end(),
              [](const Frame* a, const Frame* b) { return a->sides > b->sides; });
    const bool chosen = !inner.empty() && (inner.size() == 1 || inner[0]->sides > inner[1]->sides);
    return chosen ? inner[0] : nullptr;
}

// Two sides of another level inside the frame, a few metres in: the coaming, hidden on the rest
// of its sides, within a frame that is then a surround's.
const Frame* CoamingInside(const Frame& best,
                           const std::vector<Frame>& partial,
                           std::span<const LineCandidate> candidates,
                           double tol) {
    for (const Frame& p : partial) {
        if (!(std::abs(p.depth_m - best.depth_m) > tol && Inside(p, best, candidates))) {
            continue;
        }
        bool near = true;
        for (std::size_t s = 0; s < 4; ++s) {
            if (p.wall[s] >= 0 && best.wall[s] >= 0) {
                near =
                    near &&
                    std::abs(candidates[static_cast<std::size_t>(best.wall[s])].line.rho_m) -
                            std::abs(candidates[static_cast<std::size_t>(p.wall[s])].line.rho_m) <=
                        5.0;
            }
        }
        if (near) {
            return &p;
        }
    }
    return nullptr;
}

// The walls of the innermost level frame are the coaming's: on each side its wall is accepted
// and what else is accepted nearer the origin is refused; a side without a wall of it has none.
void TakeFrame(const Frame& best,
               std::span<LineCandidate> candidates,
               const Picks& pick,
               WallTops& out) {
    char buf[200];
    out.judged = true;
    out.reference_m = best.depth_m;
    for (std::size_t s = 0; s < 4; ++s) {
        if (best.wall[s] < 0) {
            // No wall of the coaming's frame here: whatever else is accepted on this side tops
            // out elsewhere.
            for (LineCandidate& c : candidates) {
                if (c.accepted && SideOf(c) == s) {
                    Refuse(c, out);
                }
            }
            std::snprintf(buf, sizeof buf,
                          "%s: no line tops out at the coaming's %.2f m (the innermost level "
                          "frame)",
                          SideName(static_cast<Side>(s)), best.depth_m);
            AddNote(out, buf);
            out.top_m[s].reset();
            continue;
        }
        const auto w = static_cast<std::size_t>(best.wall[s]);
        // Accepted lines nearer the origin than the frame's wall are not the coaming.
        for (std::size_t i = 0; i < candidates.size(); ++i) {
            LineCandidate& c = candidates[i];
            if (i != w && c.accepted && SideOf(c) == s &&
                std::abs(c.line.rho_m) < std::abs(candidates[w].line.rho_m)) {
                Refuse(c, out);
            }
        }
        if (!candidates[w].accepted) {
            candidates[w].accepted = true;
            candidates[w].acceptance = Acceptance::kOtherWalls;
            ++out.accepted;
        }
        if (pick[s] && *pick[s] != w) {
            std::snprintf(buf, sizeof buf,
                          "%s: the line at rho %.2f m (topping out at %.2f m) is not the "
                          "innermost level frame's; its wall at rho %.2f m is",
                          SideName(static_cast<Side>(s)), candidates[*pick[s]].line.rho_m,
                          out.top_m[s] ? *out.top_m[s] : 0.0, candidates[w].line.rho_m);
            AddNote(out, buf);
        }
        out.top_m[s] = candidates[w].top_depth_m;
    }
}

// The level frames decide when one stands out (CheckWallTops): returns false when they do not,
// and the check goes on by the depth the chosen walls share.
bool DecideByFrames(const HatchPipeline& pipeline,
                    std::span<LineCandidate> candidates,
                    const AcceptanceConfig& config,
                    const Picks& pick,
                    WallTops& out) {
    const LevelFrames frames = FramesByDepth(pipeline, candidates, config);
    const Frame* best = Innermost(frames.full, candidates);
    if (best == nullptr || !(frames.full.size() > 1 || best->complete)) {
        return false;
    }
    if (const Frame* p = CoamingInside(*best, frames.partial, candidates, config.top_tolerance_m)) {
        // Nothing of this scan can be trusted to be the opening.
        RefuseEveryWall(candidates, out);
        out.judged = true;
        char buf[200];
        std::snprintf(buf, sizeof buf,
                      "two walls topping out at %.2f m lie a few metres inside the frame at "
                      "%.2f m: that may be a surround around a coaming hidden in part, so no "
                      "wall of this scan is taken",
                      p->depth_m, best->depth_m);
        out.note = buf;
        out.top_m = {};
        return true;
    }
    TakeFrame(*best, candidates, pick, out);
    return true;
}

// The depth most of Eq. (7)'s walls share: the mean of the largest group of their tops (each
// within the tolerance of the next); `tied` when another group is as large.
struct CommonTop {
    double depth_m = 0.0;
    bool tied = false;
    double shallowest_m = 0.0, deepest_m = 0.0;  ///< of all the tops
};

CommonTop LargestGroup(std::vector<double> tops, double tol) {
    std::sort(tops.begin(), tops.end());
    std::size_t best_lo = 0, best_n = 0, second_n = 0;
    for (std::size_t lo = 0; lo < tops.size();) {
        std::size_t hi = lo;
        while (hi + 1 < tops.size() && tops[hi + 1] - tops[hi] <= tol) {
            ++hi;
        }
        const std::size_t n = hi - lo + 1;
        if (n > best_n) {
            second_n = best_n;
            best_n = n;
            best_lo = lo;
        } else if (n > second_n) {
            second_n = n;
        }
        lo = hi + 1;
    }
    CommonTop out;
    double sum = 0.0;
    for (std::size_t i = best_lo; i < best_lo + best_n; ++i) {
        sum += tops[i];
    }
    out.depth_m = sum / static_cast<double>(best_n);
    out.tied = best_n == second_n;
    out.shallowest_m = tops.front();
    out.deepest_m = tops.back();
    return out;
}

// Eq. (7)'s choice on each side when it tops out at the common depth, else nothing.
Picks LevelPicks(const Picks& pick, const WallTops& out, double tol) {
    Picks level;
    for (std::size_t s = 0; s < 4; ++s) {
        if (pick[s] && out.top_m[s] && std::abs(*out.top_m[s] - out.reference_m) <= tol) {
            level[s] = pick[s];
        }
    }
    return level;
}

struct LevelLine {
    std::size_t index = 0;
    double top_m = 0.0;
};

// On side s, the nearest line (Eq. (7)) that the level walls across it and opposite it say can
// be its wall: at least `fraction` of the span between the walls across it (and
// min_segment_m), lying between them without both running on past it, parallel to the opposite
// wall when that is level, and topping out at the common depth. Not Eq. (7)'s own choice.
std::optional<LevelLine> NearestLevelLine(const HatchPipeline& pipeline,
                                          std::span<LineCandidate> candidates,
                                          const AcceptanceConfig& config,
                                          const Picks& pick,
                                          const Picks& level,
                                          std::size_t s,
                                          double reference_m,
                                          double fraction) {
    const Family fam = FamilyOf(s);
    const bool negative = Negative(s);
    const std::size_t across0 = s < 2 ? 2 : 0, across1 = across0 + 1;
    const LineCandidate& a0 = candidates[*level[across0]];
    const LineCandidate& a1 = candidates[*level[across1]];
    const std::optional<std::size_t> opposite = level[s ^ 1U];
    const double need =
        std::max(config.min_segment_m, fraction * std::abs(a1.line.rho_m - a0.line.rho_m));
    // Along this side's line, the span runs between the walls across it (their ρ is the along
    // coordinate for near-axis-aligned walls, within the Hough window's δ).
    const double lo = std::min(a0.line.rho_m, a1.line.rho_m);
    const double hi = std::max(a0.line.rho_m, a1.line.rho_m);
    std::optional<LevelLine> best;
    for (std::size_t i = 0; i < candidates.size(); ++i) {
        LineCandidate& c = candidates[i];
        if (c.family != fam || (c.line.rho_m < 0.0) != negative || c.line.rho_m == 0.0 ||
            c.duplicate || !Finite(c) || c.segment_length_m < need || (pick[s] && i == *pick[s])) {
            continue;
        }
        const Eigen::Vector2d mid = 0.5 * (c.segment_start_m + c.segment_end_m);
        const double along = fam == Family::kAlongY ? mid.y() : mid.x();
        if (along < lo - 0.5 || along > hi + 0.5 || InsideAcross(c, a0, a1, config)) {
            continue;
        }
        if (opposite && !Parallel(c, candidates[*opposite], pipeline.config(), config)) {
            continue;
        }
        if (best && std::abs(c.line.rho_m) >= std::abs(candidates[best->index].line.rho_m)) {
            continue;  // Eq. (7): the nearest of those that qualify
        }
        const std::optional<double> top = pipeline.MeasuredTop(c);
        if (!top || std::abs(*top - reference_m) > config.top_tolerance_m) {
            continue;
        }
        best = LevelLine{i, *top};
    }
    return best;
}

// Side s's choice does not top out at the common depth (or it has none): with both walls across
// it level, that choice and every other accepted line of the side are refused, and the nearest
// line at the common depth that the other walls allow is taken instead.
void ReplaceByLevelLine(const HatchPipeline& pipeline,
                        std::span<LineCandidate> candidates,
                        const AcceptanceConfig& config,
                        const Picks& pick,
                        const Picks& level,
                        std::size_t s,
                        WallTops& out) {
    const std::size_t across0 = s < 2 ? 2 : 0, across1 = across0 + 1;
    // Without both walls across it level there is no span to look for the side's wall in; its
    // choice is still refused, for it does not top out at the coaming's depth: kept, a surround's
    // face metres beyond the coaming would be the answer.
    const bool can_replace = level[across0] && level[across1];
    std::optional<LevelLine> found;
    if (can_replace) {
        found = NearestLevelLine(pipeline, candidates, config, pick, level, s, out.reference_m,
                                 config.min_expected_fraction);
    }
    if (can_replace && !found && level[s ^ 1U] &&
        config.last_wall_fraction < config.min_expected_fraction) {
        // The other three walls are level and agree: as in a level frame (BuildFrame), the
        // last wall may be a shorter piece at their level, parallel to its opposite wall.
        found = NearestLevelLine(pipeline, candidates, config, pick, level, s, out.reference_m,
                                 config.last_wall_fraction);
    }
    if (pick[s] && out.top_m[s]) {
        LineCandidate& refused = candidates[*pick[s]];
        // Every long line of this side goes with it: the next one out would be Eq. (7)'s choice
        // otherwise, and it did not top out at the coaming's depth either (the search above
        // would have taken it).
        for (std::size_t i = 0; i < candidates.size(); ++i) {
            LineCandidate& c = candidates[i];
            if (c.accepted && SideOf(c) == s && i != *pick[s]) {
                Refuse(c, out);
            }
        }
        Refuse(refused, out);
        char buf[200];
        std::snprintf(buf, sizeof buf,
                      "%s: the nearest long line (rho %.2f m) tops out at %.2f m, %.2f m from "
                      "the other walls' %.2f m: not the coaming",
                      SideName(static_cast<Side>(s)), refused.line.rho_m, *out.top_m[s],
                      *out.top_m[s] - out.reference_m, out.reference_m);
        AddNote(out, buf);
    }
    if (found) {
        LineCandidate& c = candidates[found->index];
        c.accepted = true;
        c.acceptance = Acceptance::kOtherWalls;
        out.top_m[s] = found->top_m;
        ++out.accepted;
    } else if (pick[s]) {
        out.top_m[s].reset();
    }
}

}  // namespace

void AcceptanceConfig::Validate() const {
    auto in = [](double v, double lo, double hi, const char* name) {
        if (!(std::isfinite(v) && v >= lo && v <= hi)) {
            throw std::invalid_argument(std::string("hatch.acceptance.") + name + " must be in [" +
                                        std::to_string(lo) + ", " + std::to_string(hi) + "]");
        }
    };
    in(min_expected_fraction, 0.05, 1.0, "min_expected_fraction");
    in(last_wall_fraction, 0.05, 1.0, "last_wall_fraction");
    if (last_wall_fraction > min_expected_fraction) {
        throw std::invalid_argument(
            "hatch.acceptance.last_wall_fraction must be at most min_expected_fraction");
    }
    in(min_segment_m, 0.1, 100.0, "min_segment_m");
    in(min_confidence, 0.0, 1.0, "min_confidence");
    in(gate_sigmas, 0.5, 100.0, "gate_sigmas");
    in(gate_floor_m, 0.01, 10.0, "gate_floor_m");
    in(gate_floor_theta_rad, 0.0001, 0.5, "gate_floor_theta_rad");
    in(top_tolerance_m, 0.05, 10.0, "top_tolerance_m");
    in(max_overrun_m, 0.1, 100.0, "max_overrun_m");
}

ExpectedWalls ExpectedFromPrediction(const PredictedWalls& p, const AcceptanceConfig& config) {
    ExpectedWalls out;
    if (!config.enabled || !(p.confidence >= config.min_confidence)) {
        return out;
    }
    for (std::size_t s = 0; s < 4; ++s) {
        ExpectedWall& e = out[s];
        e.line = p.lines[s];
        e.sigma_m = p.sigma_rho_m[s];
        e.sigma_theta_rad = p.sigma_theta_rad[s];
        e.length_m = s < 2 ? p.size_m.y() : p.size_m.x();
        e.source = "track";
        e.known = std::isfinite(e.line.rho_m) && std::isfinite(e.line.theta_rad) &&
                  std::isfinite(e.sigma_m) && std::isfinite(e.sigma_theta_rad) && e.length_m > 0.0;
    }
    return out;
}

ExpectedWalls ExpectedFromKnownSize(std::span<const LineCandidate> candidates,
                                    const Eigen::Vector2d& size_m,
                                    double tolerance_m) {
    ExpectedWalls out;
    for (std::size_t axis = 0; axis < 2; ++axis) {
        const Family fam = axis == 0 ? Family::kAlongY : Family::kAlongX;
        const NearestPair pair = SelectNearest(candidates, fam);
        if (pair.negative.has_value() == pair.positive.has_value()) {
            continue;  // both seen (nothing to expect) or neither (nothing to expect it from)
        }
        const double size = size_m(static_cast<Eigen::Index>(axis));
        const double other = size_m(static_cast<Eigen::Index>(1 - axis));
        if (!(size > 0.0 && other > 0.0)) {
            continue;
        }
        const bool have_negative = pair.negative.has_value();
        const LineCandidate& seen = candidates[have_negative ? *pair.negative : *pair.positive];
        const std::size_t missing = axis * 2 + (have_negative ? 1U : 0U);
        ExpectedWall& e = out[missing];
        e.line = {seen.line.rho_m + (have_negative ? size : -size), seen.line.theta_rad};
        e.sigma_m = tolerance_m;
        e.sigma_theta_rad = 0.0;  // parallel to the wall seen; the gate's floor and c / length
        e.length_m = other;
        e.source = "known size";
        // The expected wall must stay on its own side of the origin (Assumption 2).
        e.known = Negative(missing) ? e.line.rho_m < 0.0 : e.line.rho_m > 0.0;
    }
    return out;
}

int AcceptExpected(std::span<LineCandidate> candidates,
                   const ExpectedWalls& expected,
                   const AcceptanceConfig& config,
                   double cell_size_m) {
    if (!config.enabled) {
        return 0;
    }
    int accepted = 0;
    for (std::size_t s = 0; s < 4; ++s) {
        const ExpectedWall& e = expected[s];
        if (!e.known) {
            continue;
        }
        const Family fam = FamilyOf(s);
        const bool negative = Negative(s);
        auto on_side = [&](const LineCandidate& c) {
            return c.family == fam && (c.line.rho_m < 0.0) == negative && c.line.rho_m != 0.0;
        };
        if (std::any_of(candidates.begin(), candidates.end(),
                        [&](const LineCandidate& c) { return on_side(c) && c.accepted; })) {
            continue;  // the side has a wall by the absolute rule: Eq. (7) decides there
        }
        const double need =
            std::max(config.min_segment_m, config.min_expected_fraction * e.length_m);
        const double gate_m = std::max(config.gate_floor_m, config.gate_sigmas * e.sigma_m);
        const double cos_e = std::cos(e.line.theta_rad), sin_e = std::sin(e.line.theta_rad);
        int best = -1;
        double best_offset = 0.0;
        for (std::size_t i = 0; i < candidates.size(); ++i) {
            const LineCandidate& c = candidates[i];
            if (!on_side(c) || c.duplicate || !Finite(c) || c.segment_length_m < need) {
                continue;
            }
            // Where the segment lies against the expected line, and how far it turns from it
            // (a short segment's own θ is only known to about c / its length).
            const Eigen::Vector2d mid = 0.5 * (c.segment_start_m + c.segment_end_m);
            const double offset = std::abs(mid.x() * cos_e + mid.y() * sin_e - e.line.rho_m);
            const double gate_t =
                std::max(config.gate_floor_theta_rad, config.gate_sigmas * e.sigma_theta_rad) +
                cell_size_m / c.segment_length_m;
            const double dtheta = std::abs(
                std::remainder(c.line.theta_rad - e.line.theta_rad, 2.0 * std::numbers::pi));
            if (offset > gate_m || dtheta > gate_t) {
                continue;
            }
            const bool better =
                best < 0 || offset < best_offset - 1e-9 ||
                (std::abs(offset - best_offset) <= 1e-9 &&
                 c.segment_length_m > candidates[static_cast<std::size_t>(best)].segment_length_m);
            if (better) {
                best = static_cast<int>(i);
                best_offset = offset;
            }
        }
        if (best >= 0) {
            LineCandidate& c = candidates[static_cast<std::size_t>(best)];
            c.accepted = true;
            c.acceptance = Acceptance::kExpected;
            ++accepted;
        }
    }
    return accepted;
}

WallTops CheckWallTops(const HatchPipeline& pipeline,
                       std::span<LineCandidate> candidates,
                       const AcceptanceConfig& config) {
    WallTops out;
    if (!config.enabled || !config.check_tops) {
        return out;
    }
    const NearestPair py = SelectNearest(candidates, Family::kAlongY);
    const NearestPair px = SelectNearest(candidates, Family::kAlongX);
    const Picks pick = {py.negative, py.positive, px.negative, px.positive};
    std::vector<double> tops;
    for (std::size_t s = 0; s < 4; ++s) {
        if (pick[s]) {
            out.top_m[s] = pipeline.MeasuredTop(candidates[*pick[s]]);
            if (out.top_m[s]) {
                tops.push_back(*out.top_m[s]);
            }
        }
    }
    // The level frames: Eq. (7)'s nearest-line rule for the whole frame. Where cargo hides the
    // coaming in part, the nearest long line on a side may be a surround's face beyond it (the
    // surround above the coaming: §4.1 scenarios 3 and 4), or all four sides may be. But the
    // coaming's own lines, short or broken, still top out at one depth of their own, inside.
    // So the lines are grouped by the depth they top out at, each group makes a frame, and the
    // innermost frame with three sides or more is the coaming's. A side it has no wall on is
    // not found: a line there at another depth belongs to another frame.
    if (DecideByFrames(pipeline, candidates, config, pick, out)) {
        return out;
    }
    if (tops.size() < 3) {
        return out;  // too few walls to say which depth is the coaming's
    }
    // Otherwise the depth most of Eq. (7)'s walls share is the coaming's.
    const CommonTop common = LargestGroup(tops, config.top_tolerance_m);
    out.judged = true;
    out.reference_m = common.depth_m;
    if (common.tied) {
        // Nothing here is known to be the coaming: no line of this scan counts as a wall (the
        // next ones out would be taken by Eq. (7) otherwise, and go to the track).
        RefuseEveryWall(candidates, out);
        char buf[200];
        std::snprintf(buf, sizeof buf,
                      "the walls top out at two depths (%.2f and %.2f m below the PT), two "
                      "walls each: which is the coaming is not clear",
                      common.shallowest_m, common.deepest_m);
        out.note = buf;
        return out;
    }
    // Side by side, each judged with the tops as the sides before it left them.
    for (std::size_t s = 0; s < 4; ++s) {
        const Picks level = LevelPicks(pick, out, config.top_tolerance_m);
        if (!level[s]) {
            ReplaceByLevelLine(pipeline, candidates, config, pick, level, s, out);
        }
    }
    return out;
}

}  // namespace hatch
