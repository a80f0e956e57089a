// The four walls of a cycle as one rectangle (beyond the paper, docs/beyond-paper.md "The walls
// as one rectangle"). Eq. (7) and the sub-cell refinement (refine.hpp) give each wall its own
// θ, fixed only as well as its own pixels fix it: a wall seen over a short segment (cargo over
// part of it, a rail car's 3 m end) can be off by a few tenths of a degree, which moves the far
// corners by centimetres. A hatch opening is a rectangle, so the walls share one orientation ψ:
//   x_min, x_max: θ = ψ;   y_min, y_max: θ = ψ + π/2.
// ψ is the weighted mean of the walls' own orientations, each weighed by 1/σ_θ² (its pixels and
// its length), and each wall keeps its own position at its evidence's centroid, where position
// and direction errors of a least-squares line are uncorrelated: the line is turned to ψ about
// that point. A short wall then no longer sets its own θ against three long ones.
#pragma once

#include "hatch/result.hpp"

#include <Eigen/Core>

#include <array>

namespace hatch {

/// One wall's own evidence, as the refinement gives it.
struct WallEvidence {
    bool present = false;
    Line line;                                             ///< its own fitted line
    Eigen::Vector2d centroid_m = Eigen::Vector2d::Zero();  ///< on `line`
    double sigma_offset_m = 0.0;                           ///< σ across the line there
    double sigma_theta_rad = 0.0;                          ///< σ of its direction, > 0
};

struct RectangleFit {
    bool ok = false;  ///< four walls present with finite, positive σ's
    double yaw_rad = 0.0;
    double sigma_yaw_rad = 0.0;
    std::array<Line, 4> lines;            ///< indexed by Side, each through its centroid
    std::array<double, 4> sigma_rho_m{};  ///< σ of each line's ρ (at the origin)
    /// Each wall's weight in ψ, in [0, 1], summing to one (how much it set the orientation).
    std::array<double, 4> yaw_weight{};
};

/// Fits the shared orientation (see the file comment). Pure; never throws.
RectangleFit FitRectangle(const std::array<WallEvidence, 4>& walls);

/// σ of a corner (√ trace of its 2 × 2 covariance) where walls a and b meet under the shared
/// orientation `yaw_rad`, from their offsets' σ and σ_ψ (the three are independent). 0 when
/// the lines do not meet.
double CornerSigma(
    const std::array<WallEvidence, 4>& walls, double yaw_rad, double sigma_yaw_rad, Side a, Side b);

}  // namespace hatch
