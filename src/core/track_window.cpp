#include "hatch/track_window.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>

namespace hatch {

std::optional<HoughWindow> WindowFromPrediction(const PredictedWalls& p,
                                                const TrackWindowConfig& config,
                                                double cell_size_m,
                                                double theta_step_rad,
                                                double min_visible_fraction) {
    if (!config.enabled || !(p.confidence >= config.min_confidence)) {
        return std::nullopt;
    }
    HoughWindow w;
    for (std::size_t i = 0; i < 4; ++i) {
        const Line& l = p.lines[i];
        // A wall is only known to about c / its length in θ from one scan's pixels (x walls are
        // as long as the hatch is wide); a short rail-car end needs more than the floor.
        const double length_m =
            (i < 2 ? p.size_m.y() : p.size_m.x()) * std::clamp(min_visible_fraction, 0.05, 1.0);
        const double resolution = length_m > 0.0 ? cell_size_m / length_m : 0.0;
        const double half_t = std::max({config.floor_theta_rad, resolution,
                                        config.sigma_factor * p.sigma_theta_rad[i]}) +
                              theta_step_rad;
        const double half_r =
            std::max(config.floor_rho_cells * cell_size_m, config.sigma_factor * p.sigma_rho_m[i]) +
            cell_size_m + std::abs(p.along_m[i]) * half_t;
        if (!(std::isfinite(l.rho_m) && std::isfinite(l.theta_rad) && std::isfinite(half_t) &&
              std::isfinite(half_r))) {
            return std::nullopt;
        }
        w.sides[i] = {l.theta_rad - half_t, l.theta_rad + half_t, l.rho_m - half_r,
                      l.rho_m + half_r};
    }
    return w;
}

namespace {

// One search: lines (inside the window when given), short walls accepted where expected, then
// Eq. (7) and the rest of the edge step. `explain` as HatchPipeline::EdgesFromLines.
CycleResult Search(const HatchPipeline& pipeline,
                   const HoughWindow* window,
                   const std::optional<PredictedWalls>& prediction,
                   const ExpectedAcceptance* acceptance,
                   WallTier tier,
                   bool explain = true) {
    std::vector<LineCandidate> lines = pipeline.FindLines(window, tier);
    // The paper's Eq. (7) lines (kNearest) stay the paper's rule: nothing is accepted beyond it.
    const bool extend = acceptance != nullptr && acceptance->config.enabled &&
                        pipeline.config().edge_method == EdgeMethod::kRefined;
    WallTops tops;
    if (extend) {
        const double c = pipeline.config().cell_size_m;
        if (prediction) {
            (void)AcceptExpected(lines, ExpectedFromPrediction(*prediction, acceptance->config),
                                 acceptance->config, c);
        }
        if (acceptance->known_size_m) {
            (void)AcceptExpected(lines,
                                 ExpectedFromKnownSize(lines, *acceptance->known_size_m,
                                                       acceptance->size_tolerance_m),
                                 acceptance->config, c);
        }
        tops = CheckWallTops(pipeline, lines, acceptance->config);
    }
    CycleResult r = pipeline.EdgesFromLines(std::move(lines), explain);
    r.acceptance_note = tops.note;
    if (!r.found && !tops.note.empty()) {
        r.reason += "; " + tops.note;
    }
    return r;
}

// The narrowed search, then the full one when needed, in one pair of images.
WindowedCycle FinishTier(const HatchPipeline& pipeline,
                         const std::optional<PredictedWalls>& prediction,
                         const ExpectedAcceptance* acceptance,
                         WallTier tier) {
    WindowedCycle out;
    const PipelineConfig& c = pipeline.config();
    if (prediction) {
        const double visible = acceptance != nullptr && acceptance->config.enabled
                                   ? acceptance->config.min_expected_fraction
                                   : 1.0;
        out.window = WindowFromPrediction(*prediction, c.track_window, c.cell_size_m,
                                          c.theta_step_rad, visible);
    }
    if (!out.window) {
        out.result = Search(pipeline, nullptr, prediction, acceptance, tier);
        return out;
    }
    out.result = Search(pipeline, &*out.window, prediction, acceptance, tier);
    const Eigen::Vector2d dsize = (out.result.size_m - prediction->size_m).cwiseAbs();
    if (out.result.found && dsize.maxCoeff() <= c.track_window.size_tolerance_m) {
        out.use = HoughWindowUse::kTrack;
        return out;
    }
    // Not a hatch of the track's size inside the boxes: the track may be wrong or the hatch has
    // moved past them. The full search decides; a short wall is still accepted only inside its
    // tight gate around the prediction, which a moved hatch does not meet.
    std::ostringstream os;
    os.precision(3);
    if (!out.result.found) {
        os << "narrowed search: " << out.result.reason;
    } else {
        os << "narrowed search: size " << out.result.size_m.x() << " x " << out.result.size_m.y()
           << " m, the track's " << prediction->size_m.x() << " x " << prediction->size_m.y()
           << " m";
    }
    out.fallback_reason = os.str();
    out.use = HoughWindowUse::kTrackFallback;
    out.result = Search(pipeline, nullptr, prediction, acceptance, tier);
    return out;
}

// The inside of a found outline as Hough boxes: each wall's lines parallel to it (within 1°),
// from two cells inside it to the PT's side (Eq. (7)'s walls lie on both sides of the origin).
HoughWindow InsideOf(const CycleResult& r, double cell_m) {
    HoughWindow w;
    constexpr double kTheta = 0.0175;  // 1°: the outline's walls are parallel (rectangle.hpp)
    for (std::size_t i = 0; i < 4; ++i) {
        const Line& l = r.edges[i].line;
        const double inset = 2.0 * cell_m;
        w.sides[i] =
            l.rho_m < 0.0
                ? LineWindow{l.theta_rad - kTheta, l.theta_rad + kTheta, l.rho_m + inset, 0.0}
                : LineWindow{l.theta_rad - kTheta, l.theta_rad + kTheta, 0.0, l.rho_m - inset};
    }
    return w;
}

}  // namespace

WindowedCycle FinishWithTrack(const HatchPipeline& pipeline,
                              const std::optional<PredictedWalls>& prediction,
                              const ExpectedAcceptance* acceptance) {
    WindowedCycle deep = FinishTier(pipeline, prediction, acceptance, WallTier::kDeep);
    // The shallow images hold cargo as well as walls: only the wall-top check (the coaming is
    // level, and the line must top out there) makes a wall of a line in them.
    const bool tops_checked = acceptance != nullptr && acceptance->config.enabled &&
                              acceptance->config.check_tops &&
                              pipeline.config().edge_method == EdgeMethod::kRefined;
    if (!pipeline.has_shallow_tier() || !tops_checked ||
        deep.result.reason_code == NotFound::kNoPoints) {
        return deep;
    }
    const double cell = pipeline.config().cell_size_m;
    // No hatch from walls reaching b_e: a wall's face may stand less than b_e above the cargo
    // (WallTier). The shallow pair holds every deep pixel too, so the walls that were found
    // are found again; each step (acceptance, wall tops, Eq. (7), the size bounds) is the same.
    // There the cargo stands within b_e of the coaming, and a heap's flank or a crater's rim
    // that tops out a little below it makes a line as a wall does: the coaming's own walls top
    // out within a cell of each other, so the wall-top check is held to two cells.
    ExpectedAcceptance tight = *acceptance;
    tight.config.top_tolerance_m = std::min(tight.config.top_tolerance_m, 2.0 * cell);
    if (deep.result.found) {
        // A hold filled to within b_e under a surround that stands above its coaming (hatch
        // covers, a quay: §4.1 scenarios 3 and 4): the deep images hold only the surround's
        // faces, a level frame of four long walls, and Eq. (7) takes it for the hatch. The
        // coaming is then a level frame inside it in the shallow images, topping out lower
        // than the surround by more than the wall-top tolerance. Only then is it the answer.
        const std::optional<double> outer_top = MedianWallTop(deep.result);
        const double tol = acceptance->config.top_tolerance_m;
        if (!outer_top) {
            return deep;
        }
        const HoughWindow inside = InsideOf(deep.result, cell);
        // Only a found inner outline is used: why one is not found is never said.
        CycleResult inner =
            Search(pipeline, &inside, prediction, &tight, WallTier::kShallow, false);
        const std::optional<double> inner_top = inner.found ? MedianWallTop(inner) : std::nullopt;
        if (!inner_top || !(*inner_top > *outer_top + tol)) {
            return deep;
        }
        std::ostringstream os;
        os.precision(4);
        os << "the deep images' outline (" << deep.result.size_m.x() << " x "
           << deep.result.size_m.y() << " m, topping out at " << *outer_top
           << " m) is a surround above the coaming: a level outline inside it in the walls down "
              "to "
           << pipeline.config().shallow_wall_depth_m << " m tops out at " << *inner_top << " m";
        WindowedCycle out;
        out.result = std::move(inner);
        out.use = deep.use;
        out.window = deep.window;
        out.fallback_reason = deep.fallback_reason;
        out.shallow_reason = os.str();
        return out;
    }
    WindowedCycle shallow = FinishTier(pipeline, prediction, &tight, WallTier::kShallow);
    std::ostringstream os;
    os.precision(3);
    if (!shallow.result.found) {
        os << "; walls down to " << pipeline.config().shallow_wall_depth_m
           << " m: " << shallow.result.reason;
        deep.result.reason += os.str();
        return deep;
    }
    os << "walls reaching b_e = " << pipeline.config().wall_depth_m << " m: " << deep.result.reason;
    shallow.shallow_reason = os.str();
    return shallow;
}

}  // namespace hatch
