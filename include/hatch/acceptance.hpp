// Acceptance relative to what is expected (beyond the paper, docs/beyond-paper.md). §5.3 keeps a
// line only when its segment reaches a fixed minimum edge length: the paper's guard against
// cargo ridges and stiffeners. A wall that cargo hides in part (a rail car's 3 m end with ore
// heaped over it, a ship's coaming seen over 4.9 m against 5 m) then fails, although the hatch
// is plain to see. Where a confident track, or the known size with the opposite wall, says where
// a wall must be and how long it is, a shorter segment is accepted there: at least a fraction of
// the wall's expected length, inside a gate around the expected line. The absolute minimum
// stays for the first cycle and for a lost track, where nothing is expected.
#pragma once

#include "hatch/pipeline.hpp"
#include "hatch/result.hpp"
#include "hatch/tracker.hpp"

#include <Eigen/Core>

#include <array>
#include <numbers>
#include <optional>
#include <span>
#include <string>

namespace hatch {

struct AcceptanceConfig {
    bool enabled = true;  ///< false: the absolute minimum only (the paper's §5.3)
    /// A segment at the expected place is accepted when it covers at least this fraction of the
    /// wall's expected length ...
    double min_expected_fraction = 0.2;
    /// ... and is at least this long (a few pixels are no wall).
    double min_segment_m = 0.6;
    /// The wall-top check's last wall: with the other three walls level at one depth, the
    /// fourth may be a line at that depth covering only this fraction of the span between the
    /// walls across it (cargo heaped against it). At most min_expected_fraction.
    double last_wall_fraction = 0.1;
    /// The track must be this confident (TrackedHatch::confidence) to expect anything.
    double min_confidence = 0.5;
    /// Gate: the segment's midpoint within max(gate_floor_m, gate_sigmas · σ) of the expected
    /// line, and its θ within max(gate_floor_theta_rad, gate_sigmas · σ_θ) + c / its length.
    double gate_sigmas = 4.0;
    double gate_floor_m = 0.10;
    double gate_floor_theta_rad = 0.5 * std::numbers::pi / 180.0;  ///< 0.5°
    /// The wall-top check (CheckWallTops): the chosen walls must top out within this of each
    /// other (a coaming, a rail car's top chord, is level).
    bool check_tops = true;
    double top_tolerance_m = 0.3;
    /// A line the wall-top check would take is refused when both walls across it run on past it
    /// by more than this: a coaming's walls end at its corners (wall thickness and a cell past
    /// the line), so the line lies inside the opening.
    double max_overrun_m = 1.0;

    /// Throws std::invalid_argument naming the first impossible field.
    void Validate() const;
};

/// Where one wall is expected, and from what.
struct ExpectedWall {
    bool known = false;
    Line line;             ///< Eq. (2) form, in the family's Hough window
    double sigma_m = 0.0;  ///< σ of its position across the line
    double sigma_theta_rad = 0.0;
    double length_m = 0.0;    ///< the whole wall's length (the other axis' size)
    const char* source = "";  ///< "track" or "known size"
};
using ExpectedWalls = std::array<ExpectedWall, 4>;  ///< indexed by Side

/// The walls a confident prediction expects (nothing when it is not confident enough).
ExpectedWalls ExpectedFromPrediction(const PredictedWalls& prediction,
                                     const AcceptanceConfig& config);

/// With the hatch size known (size_m along x, y; from the drawings) and exactly one wall of an
/// axis accepted (the nearest per Eq. (7)), the other wall of that axis is expected the size
/// away, parallel, within `tolerance_m`.
ExpectedWalls ExpectedFromKnownSize(std::span<const LineCandidate> candidates,
                                    const Eigen::Vector2d& size_m,
                                    double tolerance_m);

/// What CheckWallTops did.
struct WallTops {
    bool judged = false;       ///< three or more chosen walls had a measurable top
    double reference_m = 0.0;  ///< the depth most chosen walls top out at
    std::array<std::optional<double>, 4> top_m;  ///< of each side's chosen wall, after the check
    int refused = 0;                             ///< chosen walls refused for their top
    int accepted = 0;  ///< walls accepted from the other three (kOtherWalls)
    std::string note;  ///< what and why, for the cycle's reason
};

/// The wall-top check (beyond the paper). Eq. (7) takes the nearest long line on each side; but
/// with the coaming hidden in part by cargo, the nearest long line can be a surround's face
/// beyond it (hatch covers, a quay: scenarios 3 and 4 of §4.1, the surround above the coaming
/// top) or a ridge of cargo inside it. The coaming's walls all top out at one depth. So the
/// four walls Eq. (7) would choose are measured (HatchPipeline::WallTopDepth) and the depth most
/// of them share is the reference; a chosen wall topping out more than top_tolerance_m away from
/// it is refused, and on its side, as on a side without any wall, the nearest line that does top
/// out there, runs parallel to the opposite wall (within gate_floor_theta_rad + 2·b_b·c·(1/L₁ +
/// 1/L₂) for segments L₁, L₂: a short piece's Hough θ is that loose) and covers at least
/// min_expected_fraction of the span between the two walls across it is accepted
/// (Acceptance::kOtherWalls). Walls that
/// split into two groups of equal size are all refused: which is the coaming is not clear. A
/// line both walls across it run on past by more than max_overrun_m is never taken: it lies
/// inside the opening.
WallTops CheckWallTops(const HatchPipeline& pipeline,
                       std::span<LineCandidate> candidates,
                       const AcceptanceConfig& config);

/// For each side with no accepted candidate and a known expected wall: among the candidates on
/// that side (not duplicates), those inside the gate and long enough (see AcceptanceConfig);
/// the one nearest the expected line is accepted with Acceptance::kExpected. Returns how many
/// were accepted. Pure; never throws.
int AcceptExpected(std::span<LineCandidate> candidates,
                   const ExpectedWalls& expected,
                   const AcceptanceConfig& config,
                   double cell_size_m);

}  // namespace hatch
