#include "engine_config.hpp"

#include "platform_track.hpp"

#include <algorithm>
#include <numbers>

namespace hatch::daemon {

ScanEngineConfig EngineConfigFrom(const DaemonConfig& c) {
    ScanEngineConfig e;
    e.hatch = c.hatch;
    e.mount = c.Mount();
    e.decoder = c.lidar.decoder;
    e.points = c.lidar.points;
    e.clock.jump_confirm_packets = kJumpConfirmPackets;
    e.track = c.pt.track;
    e.segmenter = c.scan.segmenter;
    e.T_W_P = c.PlatformTransform();
    e.platform_source = PlatformSourceName(c.world.platform_source);
    if (c.world.platform_source == PlatformSource::kModbus) {
        e.platform_modbus = c.world.platform_track;
    }
    e.estimator = c.estimator;
    // The calibration's doubt, as angles (ResultConfig): the mount's, and the scan axis's from
    // the latency's σ at the sweep speed.
    constexpr double kDegToRad = std::numbers::pi / 180.0;
    e.estimator.result.mount_sigma_rad = c.lidar.mount_sigma_deg * kDegToRad;
    e.estimator.result.scan_angle_sigma_rad =
        c.scan.speed_deg_s * c.pt.latency_sigma_ms * 1e-3 * kDegToRad;
    e.loss_policy = c.scan.loss;
    // A track outside the pipeline's own size bounds is no hatch either.
    e.estimator.tracker.max_size_m = Eigen::Vector2d(c.hatch.max_length_x_m, c.hatch.max_width_y_m);
    e.estimator.tracker.min_size_m = Eigen::Vector2d(std::max(c.hatch.min_length_x_m, 0.1),
                                                     std::max(c.hatch.min_width_y_m, 0.1));
    return e;
}

PollFed FeedPoll(ScanEngine& engine,
                 const DaemonConfig& config,
                 const pt::PtReading& reading,
                 const std::optional<pt::PtSample>& sample) {
    PollFed fed;
    if (const std::optional<Eigen::Vector3d> platform =
            PlatformFromReading(reading, config.world.platform_xyz_m.z())) {
        engine.OnPlatformSample(reading.platform_t_ns, *platform);
        fed.platform = true;
    }
    if (sample) {
        engine.OnPtSample(*sample);
        fed.sample = true;
    }
    return fed;
}

}  // namespace hatch::daemon
