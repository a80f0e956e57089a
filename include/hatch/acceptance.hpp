// Acceptance relative to what is expected (beyond the paper, docs/beyond-paper.md). §5.3 keeps a
// line only when its segment reaches a fixed minimum edge length: the paper's guard against
// cargo ridges and stiffeners. A wall that cargo hides in part (a rail car's 3 m end with ore
// heaped over it, a ship's coaming seen over 4.9 m against 5 m) then fails, although the hatch
// is plain to see. Where a confident track, or the known size with the opposite wall, says where
// a wall must be and how long it is, a shorter segment is accepted there: at least a fraction of
// the wall's expected length, inside a gate around the expected line. The absolute minimum
// stays for the first cycle and for a lost track, where nothing is expected.
#pragma once

#include "hatch/result.hpp"
#include "hatch/tracker.hpp"

#include <Eigen/Core>

#include <array>
#include <span>
#include <string>

namespace hatch {

struct AcceptanceConfig {
    bool enabled = true;  ///< false: the absolute minimum only (the paper's §5.3)
    /// A segment at the expected place is accepted when it covers at least this fraction of the
    /// wall's expected length ...
    double min_expected_fraction = 0.25;
    /// ... and is at least this long (a few pixels are no wall).
    double min_segment_m = 0.6;
    /// The track must be this confident (TrackedHatch::confidence) to expect anything.
    double min_confidence = 0.5;
    /// Gate: the segment's midpoint within max(gate_floor_m, gate_sigmas · σ) of the expected
    /// line, and its θ within max(gate_floor_theta_rad, gate_sigmas · σ_θ) + c / its length.
    double gate_sigmas = 4.0;
    double gate_floor_m = 0.10;
    double gate_floor_theta_rad = 0.01;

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

/// For each side with no accepted candidate and a known expected wall: among the candidates on
/// that side (not duplicates), those inside the gate and long enough (see AcceptanceConfig);
/// the one nearest the expected line is accepted with Acceptance::kExpected. Returns how many
/// were accepted. Pure; never throws.
int AcceptExpected(std::span<LineCandidate> candidates,
                   const ExpectedWalls& expected,
                   const AcceptanceConfig& config,
                   double cell_size_m);

}  // namespace hatch
