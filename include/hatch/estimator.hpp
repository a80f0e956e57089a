// The estimator: what happens at a scan's end, as one sequence that reads like the paper and its
// extensions (docs/beyond-paper.md). The pipeline has folded the scan's points into its images
// and Hough votes (§5.1–§5.3); here
//   1. lines:     the Hough peaks, in the track's window when it is confident (track_window.hpp)
//   2. accept:    short walls where the track or the known size expects them (acceptance.hpp)
//   3. edges:     Eq. (7), each edge refined from its pixels (refine.hpp), the four as one
//                 rectangle (rectangle.hpp), corners and the size bounds
//   4. fallback:  the exactly full hatch, when the scan is not found or not of the known size
//                 (full_hatch.hpp)
//   5. track:     the walls gated against the track and the track updated (tracker.hpp)
//   6. answer:    one result for the PLC, with an honest `valid` (HatchResult)
// The scan's own measurement (steps 1–4) is kept beside the answer, unchanged by the track.
// Pure: no I/O, no clock; the same scans give the same answers.
#pragma once

#include "hatch/acceptance.hpp"
#include "hatch/enum_table.hpp"
#include "hatch/full_hatch.hpp"
#include "hatch/pipeline.hpp"
#include "hatch/result.hpp"
#include "hatch/track_window.hpp"
#include "hatch/tracker.hpp"

#include <Eigen/Core>

#include <array>
#include <cstdint>
#include <optional>
#include <string>

namespace hatch {

/// When the answer may be acted on.
struct ResultConfig {
    /// Any corner σ above this: not valid (the answer is not known well enough).
    double max_corner_sigma_m = 0.05;
    /// A wall not seen for more cycles than this: not valid (carried walls go stale).
    int max_carried_cycles = 3;
    /// Against a confident track, a new track whose size differs by more than this on either
    /// axis: not valid in that cycle (a jump in size is a wrong wall far more often than a new
    /// carrier; the next cycle confirms a real one).
    double max_size_jump_m = 0.3;
    /// A wall never seen, placed from the configured size (hatch.known_*): true lets it count
    /// as seen for `valid`. Only with a size from the drawings that is right.
    bool allow_inferred = false;
    /// How well the commissioning knows the geometry behind every point, as standard
    /// uncertainties: the LiDAR's mount angles (each of roll, pitch, yaw) and the scan axis's
    /// angle at a firing (the PT latency's σ times the sweep speed). Their errors move every
    /// scan alike, so no track averages them out and no scan shows them: they are added to each
    /// corner's σ in the answer (CalibrationSigma), never to the filter. 0: known exactly.
    double mount_sigma_rad = 0.0;
    double scan_angle_sigma_rad = 0.0;

    /// Throws std::invalid_argument naming the first impossible field.
    void Validate() const;
};

/// σ of a corner's position from the calibration alone (ResultConfig): a tilt of δ about a
/// horizontal axis through the PT moves a point at depth D by D·δ across that axis; a yaw of δ
/// moves a point at horizontal distance r by r·δ. With the mount's three angles independent and
/// the scan angle beside the mount's tilt: √(D²·(2σ_m² + σ_s²) + r²·σ_m²).
double CalibrationSigma(const ResultConfig& config,
                        const Eigen::Vector2d& corner_m,
                        double depth_m);

struct EstimatorConfig {
    bool track_cycles = true;  ///< false: every scan on its own (the paper's method)
    TrackerConfig tracker;
    FullHatchConfig full_hatch;
    AcceptanceConfig acceptance;
    ResultConfig result;

    /// Throws std::invalid_argument naming the first impossible field (of any part).
    void Validate() const;
};

/// What the source of the scan knows about it, beyond its points.
struct ScanEvidence {
    double time_s = 0.0;  ///< the scan's end, on the engine's clock (s)
    /// False when the data of the scan cannot be trusted (loss over the limits, the platform
    /// moved): its walls are no evidence, and the answer is not valid.
    bool evaluated = true;
    std::string not_evaluated_reason;
};

enum class ResultSource : uint8_t {
    kNone = 0,     ///< no answer at all
    kTrack,        ///< the tracked hatch, updated with this scan
    kMeasurement,  ///< this scan alone (tracking off)
};
inline constexpr auto kResultSourceNames = std::to_array<EnumName<ResultSource>>({
    {ResultSource::kNone, "none"},
    {ResultSource::kTrack, "track"},
    {ResultSource::kMeasurement, "measurement"},
});
constexpr const char* ResultSourceName(ResultSource s) {
    return NameOf(kResultSourceNames, s);
}

enum class WallState : uint8_t {
    kSeen = 0,  ///< measured in this scan and used
    kCarried,   ///< not seen in this scan: held from the track, where it was seen before
    kInferred,  ///< never seen in this track: placed from the opposite wall and the size
};
inline constexpr auto kWallStateNames = std::to_array<EnumName<WallState>>({
    {WallState::kSeen, "seen"},
    {WallState::kCarried, "carried"},
    {WallState::kInferred, "inferred"},
});
constexpr const char* WallStateName(WallState s) {
    return NameOf(kWallStateNames, s);
}

struct ResultWall {
    WallState state = WallState::kInferred;
    uint32_t cycles_since_seen = 0;
    Line line;
    double sigma_m = 0.0;  ///< σ of its position (ρ)
};

/// The one answer of a cycle for the PLC (docs/cycle-object.md "result").
struct HatchResult {
    bool valid = false;
    std::string reason;  ///< why not valid: every failed check, "; "-separated
    ResultSource source = ResultSource::kNone;
    bool has_corners = false;
    std::array<Corner, 4> corners;           ///< c0..c3 (docs/frames.md "Corners")
    std::array<double, 4> corner_sigma_m{};  ///< with the calibration's part (below)
    /// The part of each corner's σ the calibration alone gives (CalibrationSigma), at `depth_m`.
    std::array<double, 4> calibration_sigma_m{};
    double depth_m = 0.0;  ///< the coaming's depth used for it (the walls' tops, m below the PT)
    bool safe_valid = false;
    std::array<Corner, 4> corners_safe;  ///< same edge pair at each index as `corners`
    Eigen::Vector2d size_m = Eigen::Vector2d::Zero();
    Eigen::Vector2d size_sigma_m = Eigen::Vector2d::Zero();
    double yaw_rad = 0.0;
    std::array<ResultWall, 4> walls;  ///< indexed by Side
    uint32_t walls_seen = 0;
    double age_s = 0.0;  ///< the oldest evidence in the answer, before this scan's end
    uint32_t age_cycles = 0;
    uint64_t track_id = 0;
};

/// Everything the estimator says about one scan.
struct HatchEstimate {
    CycleResult measurement;  ///< this scan alone; `found` only when the scan was evaluated
    HoughWindowUse hough_window = HoughWindowUse::kFull;
    std::string hough_window_fallback;
    std::string shallow_reason;  ///< measurement.wall_tier == kShallow: why not the deep pair
    std::optional<TrackedHatch> tracked;     ///< with track_cycles
    std::optional<FullHatchFit> full_hatch;  ///< when the known-size fit ran
    bool full_hatch_used = false;            ///< its walls went to the track
    HatchResult result;
};

class HatchEstimator {
  public:
    /// Validates both configs (throws std::invalid_argument naming the field).
    HatchEstimator(const EstimatorConfig& config, const PipelineConfig& pipeline_config);

    /// One scan's end (see the file comment). The pipeline is only read.
    HatchEstimate Estimate(const HatchPipeline& pipeline, const ScanEvidence& evidence);

    const HatchTracker& tracker() const { return tracker_; }
    const EstimatorConfig& config() const { return config_; }

  private:
    std::optional<Eigen::Vector2d> DrawingsSize() const;
    void FindEdges(const HatchPipeline& pipeline,
                   const std::optional<PredictedWalls>& prediction,
                   HatchEstimate& out) const;
    EdgeObservations FallBack(const HatchPipeline& pipeline,
                              const ScanEvidence& evidence,
                              HatchEstimate& out) const;
    HatchResult AnswerFromTrack(const TrackedHatch& tracked,
                                const std::optional<PredictedWalls>& prior,
                                const ScanEvidence& evidence,
                                const CycleResult& measurement) const;
    HatchResult AnswerFromMeasurement(const CycleResult& measurement,
                                      const ScanEvidence& evidence) const;
    void CheckAnswer(HatchResult& r, std::string reasons) const;
    double CoamingDepth(const CycleResult& measurement) const;
    void AddCalibration(HatchResult& r, std::array<double, 4>& wall_sigmas) const;

    EstimatorConfig config_;
    PipelineConfig pipeline_config_;
    HatchTracker tracker_;
};

}  // namespace hatch
