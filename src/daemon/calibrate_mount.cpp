#include "calibrate_mount.hpp"

#include "engine_config.hpp"
#include "hatch/m8/points.hpp"
#include "replay.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <stdexcept>

namespace hatch::daemon {

namespace {
constexpr double kRadToDeg = 180.0 / std::numbers::pi;
}  // namespace

void MountCalibrateOptions::Validate() const {
    fit.Validate();
    if (firing_stride < 1) {
        throw std::invalid_argument("calibrate --mount: firing_stride must be at least 1");
    }
    if (max_samples < fit.min_points) {
        throw std::invalid_argument(
            "calibrate --mount: max_samples must be at least the fit's min_points");
    }
}

MountCalibrationResult CalibrateMount(const DaemonConfig& config,
                                      const std::vector<std::string>& files,
                                      const MountCalibrateOptions& options) {
    options.Validate();
    const ScanEngineConfig engine = EngineConfigFrom(config);
    const m8::PointProjector projector(engine.points);
    MountCalibrationResult result;
    result.config_rpy_deg = config.lidar.mount_rpy_deg;
    std::vector<MountSample> samples;
    std::array<m8::LPoint, m8::PointProjector::kMaxPointsPerFiring> points{};
    m8::PointCounters counters;
    ReplayOptions replay;
    replay.on_firing = [&](const m8::DecodedPacket& packet, const m8::Firing& firing,
                           const pt::AngleQuery& angles) {
        if (result.firings++ % options.firing_stride != 0) {
            return;
        }
        const std::size_t n = projector.FiringToL(packet, firing, points, counters);
        for (std::size_t i = 0; i < n; ++i) {
            if (samples.size() >= options.max_samples) {
                ++result.samples_dropped;
                continue;
            }
            MountSample s;
            s.p_L = Eigen::Vector3f(static_cast<float>(points[i].x_m),
                                    static_cast<float>(points[i].y_m),
                                    static_cast<float>(points[i].z_m));
            s.pan_rad = static_cast<float>(angles.pan_rad);
            s.tilt_rad = static_cast<float>(angles.tilt_rad);
            samples.push_back(s);
        }
    };
    const ReplayReport report = Replay(config, files, replay, [](const nlohmann::json&) {});
    result.cycles = report.cycles;
    result.fit =
        FitMountToLevelSurface(samples, engine.mount, config.lidar.mount_rpy_deg, options.fit);
    if (result.fit.ok) {
        result.corner_shift_at_depth_m =
            result.fit.delta_rad.head<2>().norm() * std::abs(result.fit.depth_m);
        result.suggested_sigma_deg =
            std::max(0.01, result.fit.sigma_rad.head<2>().maxCoeff() * kRadToDeg);
    }
    return result;
}

nlohmann::json MountCalibrationToJson(const MountCalibrationResult& r) {
    const MountFitResult& f = r.fit;
    const auto deg = [](const Eigen::Vector3d& v) {
        return nlohmann::json::array({v.x() * kRadToDeg, v.y() * kRadToDeg, v.z() * kRadToDeg});
    };
    const auto vec = [](const Eigen::Vector3d& v) {
        return nlohmann::json::array({v.x(), v.y(), v.z()});
    };
    nlohmann::json j = {{"type", "mount_calibration"},
                        {"ok", f.ok},
                        {"config_rpy_deg", vec(r.config_rpy_deg)},
                        {"cycles", r.cycles},
                        {"firings", r.firings},
                        {"points", f.points},
                        {"points_dropped", r.samples_dropped},
                        {"inliers", f.inliers},
                        {"iterations", f.iterations}};
    if (!f.ok) {
        j["reason"] = f.reason;
        return j;
    }
    j["rpy_deg"] = vec(f.rpy_deg);
    j["delta_T_deg"] = deg(f.delta_rad);
    nlohmann::json sigma = deg(f.sigma_rad);
    if (!f.z_fitted) {
        sigma[2] = nullptr;
    }
    j["sigma_T_deg"] = sigma;
    j["yaw_fitted"] = f.z_fitted;
    j["surface_depth_m"] = f.depth_m;
    j["slope_fitted"] = f.slope_fitted;
    j["surface_slope"] = nlohmann::json::array({f.slope.x(), f.slope.y()});
    j["surface_extent_m"] = nlohmann::json::array({f.extent_x_m, f.extent_y_m});
    j["rms_before_m"] = f.rms_before_m;
    j["rms_after_m"] = f.rms_after_m;
    j["corner_shift_at_depth_m"] = r.corner_shift_at_depth_m;
    j["suggested_sigma_deg"] = r.suggested_sigma_deg;
    return j;
}

int RunCalibrateMountCommand(const std::string& config_path,
                             const std::vector<std::string>& files,
                             const MountCalibrateOptions& options) {
    const DaemonConfig config = LoadConfig(config_path);
    const MountCalibrationResult r = CalibrateMount(config, files, options);
    const MountFitResult& f = r.fit;
    if (f.ok) {
        std::fprintf(stderr,
                     "calibrate --mount: a level surface %.2f m down, %.1f × %.1f m (x × y), "
                     "%zu of %zu returns; its depth scatter %.3f m with the config's mount, "
                     "%.3f m with the estimate\n",
                     f.depth_m, f.extent_x_m, f.extent_y_m, f.inliers, f.points, f.rms_before_m,
                     f.rms_after_m);
        std::fprintf(stderr,
                     "calibrate --mount: the head is turned %.3f ± %.3f° about T's x, %.3f ± "
                     "%.3f° about the tilt axis (T's y)",
                     f.delta_rad.x() * kRadToDeg, f.sigma_rad.x() * kRadToDeg,
                     f.delta_rad.y() * kRadToDeg, f.sigma_rad.y() * kRadToDeg);
        if (f.z_fitted) {
            std::fprintf(stderr, " and %.3f ± %.3f° about T's z", f.delta_rad.z() * kRadToDeg,
                         f.sigma_rad.z() * kRadToDeg);
        } else {
            std::fprintf(stderr,
                         "; about T's z it is not measured here (the surface is too small "
                         "for its twist) and kept as configured");
        }
        std::fprintf(stderr, " from what the config says: %.3f m at the surface's depth\n",
                     r.corner_shift_at_depth_m);
        if (f.slope_fitted) {
            std::fprintf(stderr,
                         "calibrate --mount: the surface slopes %.2f %% along x and %.2f %% along "
                         "y (the sweeps from both pans tell it from the head's tilt)\n",
                         100.0 * f.slope.x(), 100.0 * f.slope.y());
        }
        std::fprintf(stderr,
                     "calibrate --mount: set lidar.mount.rpy_deg: [%.4f, %.4f, %.4f] and "
                     "lidar.mount.sigma_deg: %.2f%s\n",
                     f.rpy_deg.x(), f.rpy_deg.y(), f.rpy_deg.z(), r.suggested_sigma_deg,
                     f.slope_fitted ? ""
                                    : " (if the surface is level: seen from one pan, a slope is "
                                      "in these angles)");
    } else {
        std::fprintf(stderr, "calibrate --mount: no estimate: %s\n", f.reason.c_str());
    }
    std::printf("%s\n", MountCalibrationToJson(r).dump().c_str());
    std::fflush(stdout);
    return f.ok ? 0 : 2;
}

}  // namespace hatch::daemon
