// The M8's mount on the tilt platform (R_TL, config `lidar.mount.rpy_deg`) from a scan of a level
// surface. A mount error is a rotation δ of the head in T. About the tilt axis (T's y) it is a
// rigid rotation of the whole cloud, so it moves every corner by depth · δ and no scan of a hatch
// can see it: the hatch's own plane may lean (a ship's list). A surface known to be level can:
// the error tilts it in P. About T's x it tilts the surface across the sweep; about T's z it
// twists it with the tilt angle (a saddle z ≈ D + δ_z·x·y/D), which a wide surface shows too.
//
// The fit is Gauss–Newton on each point's depth through the whole L→P chain of docs/frames.md
// (p_P = Rz(α)·(Ry(β)·(R_TL·p_L + t_TL) + t_BT)), with R_TL' = exp([δ]×)·R_TL and one depth D
// for the plane (and, with MountFitConfig::fit_slope and sweeps from two pans, its slope). Pure:
// no I/O.
#pragma once

#include "hatch/transform.hpp"

#include <Eigen/Core>

#include <cstddef>
#include <optional>
#include <span>
#include <string>

namespace hatch {

/// One return, as the M8 measured it (L frame), with the PT angles of its firing.
struct MountSample {
    Eigen::Vector3f p_L = Eigen::Vector3f::Zero();
    float pan_rad = 0.0F;
    float tilt_rad = 0.0F;
};

struct MountFitConfig {
    /// Only points at depths in [min, max] (P, nominal mount) can be the reference; unset: all.
    std::optional<double> min_depth_m, max_depth_m;
    /// The reference is the most populated depth bin of this width (nominal mount)...
    double bin_m = 0.05;
    /// ... and the first pass takes the points within this of it. It must hold the surface as
    /// the error tilts it: 0.5° over 20 m is 0.17 m.
    double window_m = 0.5;
    /// Later passes keep a point while its residual is within this many robust σ (1.4826·MAD)
    /// of the plane, and never a tighter gate than min_gate_m.
    double gate_sigmas = 3.0;
    double min_gate_m = 0.05;
    int iterations = 8;
    /// Fewer inliers, or a surface narrower than min_extent_m in x or in y (5th to 95th
    /// percentile), cannot give the tilt both ways: no estimate.
    std::size_t min_points = 2000;
    double min_extent_m = 3.0;
    /// δ_z is held at 0 when its σ would exceed this (a surface too small for its twist).
    double max_sigma_z_deg = 0.05;
    /// The surface may slope (a quay's drainage): fit its slope (a, b) too. One pan cannot tell
    /// a slope from the head's tilt; the samples must include sweeps from pans 180° apart, where
    /// the head's tilt turns around with the pan and the surface's slope stays (the reversal).
    bool fit_slope = false;
    /// With fit_slope, no estimate when the tilts' σ would exceed this (one pan only).
    double max_sigma_tilt_deg = 0.05;
    /// Spatial blocks along x and along y for the jackknife σ (an uneven patch of the surface
    /// shows as scatter between blocks, which the formal σ of correlated points does not).
    int blocks = 4;

    void Validate() const;  ///< throws std::invalid_argument naming the field
};

struct MountFitResult {
    bool ok = false;
    std::string reason;  ///< why there is no estimate, when !ok
    /// The rotation that levels the surface, about T's axes (x: the spin axis of the swipe mount,
    /// y: the tilt axis, z), radians: R_TL(corrected) = exp([δ]×)·R_TL(config).
    Eigen::Vector3d delta_rad = Eigen::Vector3d::Zero();
    /// 1 σ of each: the larger of the formal and the block jackknife σ.
    Eigen::Vector3d sigma_rad = Eigen::Vector3d::Zero();
    bool z_fitted = false;      ///< false: δ_z not observable here, held at 0 (its σ unknown)
    bool slope_fitted = false;  ///< MountFitConfig::fit_slope
    /// The surface's slope (depth per metre along P's x and y): 0 unless slope_fitted.
    Eigen::Vector2d slope = Eigen::Vector2d::Zero();
    Eigen::Matrix3d R_TL = Eigen::Matrix3d::Identity();  ///< the corrected mount
    Eigen::Vector3d rpy_deg = Eigen::Vector3d::Zero();   ///< R_TL as config rpy, near the given
    double depth_m = 0.0;       ///< the surface's depth below the PT (P z), corrected mount
    double rms_before_m = 0.0;  ///< inliers' depth scatter about their mean, config mount
    double rms_after_m = 0.0;   ///< ... corrected mount
    std::size_t points = 0;     ///< samples given
    std::size_t inliers = 0;    ///< on the reference surface at the last pass
    double extent_x_m = 0.0, extent_y_m = 0.0;  ///< inliers' 5–95 % spans in P
    int iterations = 0;
};

/// Fits the mount rotation that makes the reference surface level. Never throws on the data:
/// too few points or too small a surface give ok = false with the reason.
/// @throw std::invalid_argument on a bad config.
MountFitResult FitMountToLevelSurface(std::span<const MountSample> samples,
                                      const PtMount& mount,
                                      const Eigen::Vector3d& mount_rpy_deg,
                                      const MountFitConfig& config = {});

/// Roll, pitch, yaw (degrees) of R = Rz(yaw)·Ry(pitch)·Rx(roll) (docs/frames.md). Each rotation
/// has two such triples (and a line of them at pitch ±90°); this gives the one nearest
/// `near_rpy_deg`, so a corrected mount reads like the configured one.
Eigen::Vector3d RpyFromRotation(const Eigen::Matrix3d& R, const Eigen::Vector3d& near_rpy_deg);

}  // namespace hatch
