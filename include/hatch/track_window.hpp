// Narrowing a scan's line search with the track ("Tracking across cycles": "use the
// track to narrow the next scan's Hough window"). With a confident track each wall is looked for
// only in a box of (θ, ρ) around the wall the track predicts for this scan, sized from the
// track's covariance with a floor in cells, so a stronger or nearer line from a cargo heap, the
// grab or the deck outside the box cannot be chosen (Eq. (7) picks among the box's lines only),
// and Finish() traces fewer peaks. It must never make a cycle worse: when the narrowed search
// does not give a hatch of the track's size (a wall hidden, a rigid move larger than the box:
// the ship moving on its moorings, a rail car creeping), the full search runs in the same cycle
// and its result is the cycle's, marked "track_fallback".
#pragma once

#include "hatch/acceptance.hpp"
#include "hatch/enum_table.hpp"
#include "hatch/pipeline.hpp"
#include "hatch/result.hpp"
#include "hatch/tracker.hpp"

#include <cstdint>
#include <optional>
#include <string>

namespace hatch {

enum class HoughWindowUse : uint8_t {
    kFull = 0,       ///< no confident track (or track_window off): the whole accumulator
    kTrack,          ///< the narrowed search gave the cycle's result
    kTrackFallback,  ///< the narrowed search did not agree with the track: the full search's
};
inline constexpr auto kHoughWindowUseNames = std::to_array<EnumName<HoughWindowUse>>({
    {HoughWindowUse::kFull, "full"},
    {HoughWindowUse::kTrack, "track"},
    {HoughWindowUse::kTrackFallback, "track_fallback"},
});
constexpr const char* HoughWindowUseName(HoughWindowUse u) {
    return NameOf(kHoughWindowUseNames, u);
}

/// The boxes for a prediction, or nullopt when the track is not confident enough (or the
/// prediction is not finite). Half-widths: θ: max(floor_theta_rad, c / wall length, k·σ_θ) + one θ
/// step (a wall's θ is only known to about c / length); ρ: max(floor_rho_cells·c, k·σ_ρ) + one cell
/// + |∂ρ/∂θ|·(θ half-width), so a peak at the box's θ edge still has its ρ inside.
/// `min_visible_fraction`: the box must also hold the peak of a wall seen over only this
/// fraction of its length (its θ is known to c / that length), so that a wall partly hidden by
/// cargo can still be accepted where it is expected (acceptance.hpp); 1 sizes the box for whole
/// walls.
std::optional<HoughWindow> WindowFromPrediction(const PredictedWalls& prediction,
                                                const TrackWindowConfig& config,
                                                double cell_size_m,
                                                double theta_step_rad,
                                                double min_visible_fraction = 1.0);

struct WindowedCycle {
    CycleResult result;
    HoughWindowUse use = HoughWindowUse::kFull;
    std::optional<HoughWindow> window;  ///< the boxes searched first, when narrowed
    std::string fallback_reason;        ///< kTrackFallback: why the narrowed result was not kept
    /// result.wall_tier == kShallow: why the deep pair gave no hatch.
    std::string shallow_reason;
};

/// What lets a short wall count where it is expected (acceptance.hpp), for FinishWithTrack.
struct ExpectedAcceptance {
    AcceptanceConfig config;
    /// The hatch size to expect a wall opposite a seen one by (drawings, or the track's), and
    /// how close to it the wall must be.
    std::optional<Eigen::Vector2d> known_size_m;
    double size_tolerance_m = 0.15;
};

/// Scan end with the track: the narrowed search when the prediction allows one, the full search
/// when it does not or when the narrowed result is not found or not of the track's size (within
/// TrackWindowConfig::size_tolerance_m). Both in the deep pair of images, then, when they give no
/// hatch and the pipeline keeps a shallow pair, both again in that (WallTier); and a deep hatch
/// is searched inside in the shallow pair for a lower level outline (a surround above the
/// coaming of a full hold). The shallow pair is used only with `acceptance`'s wall-top check. With
/// `acceptance`, each search also accepts short walls where the prediction or the known size
/// expects them (AcceptExpected) before Eq. (7) chooses. Never throws; the pipeline's structures
/// are only read.
WindowedCycle FinishWithTrack(const HatchPipeline& pipeline,
                              const std::optional<PredictedWalls>& prediction,
                              const ExpectedAcceptance* acceptance = nullptr);

}  // namespace hatch
