// `hatchd calibrate --mount`: the M8's mount angles (lidar.mount.rpy_deg) from a capture of sweeps
// over a level surface (an empty quay apron, the deck around a hatch, the yard around a rail car:
// anything level and wider than a few metres each way). The captures are replayed through the
// same graph as `hatchd replay`; every firing of a scan with its PT angle is kept as the M8
// measured it (L frame), and the core's fit (hatch/mount_fit.hpp) finds the rotation of the head
// that makes the surface level through the whole L→P chain.
//
// Why it is worth a capture: a mount error about the tilt axis moves every corner by depth ·
// angle, the same way in every scan, and no scan of a hatch shows it (a ship's list tilts the
// coaming just so). A level surface does. What it cannot do: tell a surface that is not level
// from a mount error (the surface's slope goes into the estimate one for one), or see a yaw of
// the head about the vertical beyond its small twist of the surface.
#pragma once

#include "config.hpp"
#include "hatch/mount_fit.hpp"

#include <nlohmann/json.hpp>

#include <cstddef>
#include <string>
#include <vector>

namespace hatch::daemon {

struct MountCalibrateOptions {
    MountFitConfig fit;
    /// Keep one firing in this many (a 12 s sweep has ~640,000): the fit needs far fewer points
    /// than the M8 gives, and each costs 20 bytes.
    std::size_t firing_stride = 4;
    /// At most this many returns are kept; later ones are counted and left out.
    std::size_t max_samples = 4'000'000;

    void Validate() const;  ///< throws std::invalid_argument naming the field
};

struct MountCalibrationResult {
    MountFitResult fit;
    Eigen::Vector3d config_rpy_deg = Eigen::Vector3d::Zero();  ///< what the config said
    std::size_t firings = 0;                                   ///< firings of scans with a PT angle
    std::size_t samples_dropped = 0;                           ///< over max_samples
    uint64_t cycles = 0;                                       ///< scans the replay cut
    /// What the config's corners were off by at the surface's depth, from the tilt about the
    /// tilt axis and across it (|δ_xy| · depth), metres: what correcting the mount is worth there.
    double corner_shift_at_depth_m = 0.0;
    /// A lidar.mount.sigma_deg the estimate supports: the larger σ of the two tilts, at least
    /// 0.01°. The yaw about the vertical is not in it when it was held (z_fitted false).
    double suggested_sigma_deg = 0.0;
};

/// Replays `files` with `config` and fits the mount. Never throws on the captures' contents.
/// @throw std::invalid_argument on bad options, ReplayInputError for a capture that cannot be read.
MountCalibrationResult CalibrateMount(const DaemonConfig& config,
                                      const std::vector<std::string>& files,
                                      const MountCalibrateOptions& options = {});

/// The result as one JSON object ("type": "mount_calibration").
nlohmann::json MountCalibrationToJson(const MountCalibrationResult& result);

/// `hatchd calibrate --mount --config F CAPTURE...`: a human summary on stderr, the JSON on stdout.
/// Returns 0 with an estimate, 2 without one.
int RunCalibrateMountCommand(const std::string& config_path,
                             const std::vector<std::string>& files,
                             const MountCalibrateOptions& options = {});

}  // namespace hatch::daemon
