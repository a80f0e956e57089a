// EngineConfigFrom: the one place where the daemon's config becomes the scan engine's, for live
// and replay alike. Each mapping here is checked against the value put into the daemon's config.
#include "engine_config.hpp"

#include <gtest/gtest.h>

namespace hatch::daemon {
namespace {

TEST(EngineConfig, TheTrackIsBoundedByThePipelinesOwnSizeLimits) {
    DaemonConfig c;
    c.hatch.min_length_x_m = 6.0;
    c.hatch.min_width_y_m = 0.0;  // "no lower bound" still leaves a track a size above zero
    c.hatch.max_length_x_m = 30.0;
    c.hatch.max_width_y_m = 18.0;
    const ScanEngineConfig e = EngineConfigFrom(c);
    EXPECT_DOUBLE_EQ(e.estimator.tracker.min_size_m.x(), 6.0);
    EXPECT_DOUBLE_EQ(e.estimator.tracker.min_size_m.y(), 0.1);
    EXPECT_DOUBLE_EQ(e.estimator.tracker.max_size_m.x(), 30.0);
    EXPECT_DOUBLE_EQ(e.estimator.tracker.max_size_m.y(), 18.0);
}

TEST(EngineConfig, TheClockConfirmsAJumpOverAQuarterSecondOfPackets) {
    const ScanEngineConfig e = EngineConfigFrom(DaemonConfig{});
    EXPECT_EQ(e.clock.jump_confirm_packets, kJumpConfirmPackets);
    // About 0.25 s at the M8's nominal rate: 53,828 packets in 50 s, as hatch-sim's live test
    // expects of its stream.
    EXPECT_NEAR(kJumpConfirmPackets / (53828.0 / 50.0), 0.25, 0.01);
}

TEST(EngineConfig, APlatformTrackOnlyWhenThePlatformComesOverModbus) {
    DaemonConfig c;
    EXPECT_FALSE(EngineConfigFrom(c).platform_modbus.has_value());
    c.world.platform_source = PlatformSource::kModbus;
    const ScanEngineConfig e = EngineConfigFrom(c);
    ASSERT_TRUE(e.platform_modbus.has_value());
    EXPECT_STREQ(e.platform_source, PlatformSourceName(PlatformSource::kModbus));
}

// The calibration's doubt reaches the answer as angles: the mount's σ, and the latency's σ at
// the sweep's speed (8 deg/s × 2.5 ms = 0.02°).
TEST(EngineConfig, TheCalibrationsSigmasBecomeAnglesForTheAnswer) {
    DaemonConfig c;
    EXPECT_EQ(EngineConfigFrom(c).estimator.result.mount_sigma_rad, 0.0);
    EXPECT_EQ(EngineConfigFrom(c).estimator.result.scan_angle_sigma_rad, 0.0);
    c.lidar.mount_sigma_deg = 0.1;
    c.pt.latency_sigma_ms = 2.5;
    c.scan.speed_deg_s = 8.0;
    const ScanEngineConfig e = EngineConfigFrom(c);
    EXPECT_NEAR(e.estimator.result.mount_sigma_rad, 0.1 * 0.0174532925, 1e-9);
    EXPECT_NEAR(e.estimator.result.scan_angle_sigma_rad, 0.02 * 0.0174532925, 1e-9);
}

// One poll into the engine: the platform's position (kept only with a modbus source, z the
// config's when the poll has none) before the PT sample; what it gave is said either way.
TEST(EngineConfig, APollGivesTheEngineItsPlatformPositionAndThenItsSample) {
    DaemonConfig c;
    c.world.platform_source = PlatformSource::kModbus;
    c.world.platform_xyz_m = {0.0, 0.0, 7.5};
    ScanEngine engine(EngineConfigFrom(c), [](const CycleResult&, const CycleContext&) {});
    pt::PtReading reading;
    reading.present = pt::kHasPan | pt::kHasTilt | pt::kHasPlatformX | pt::kHasPlatformY;
    reading.platform_m = {12.0, -3.0, 0.0};
    reading.platform_t_ns = 1'700'000'000'000'000'000;
    pt::PtSample sample;
    sample.t_ns = reading.platform_t_ns + 1'000;
    const PollFed fed = FeedPoll(engine, c, reading, sample);
    EXPECT_TRUE(fed.platform);
    EXPECT_TRUE(fed.sample);
    const PlatformTrack* track = engine.platform_track();
    ASSERT_NE(track, nullptr);
    ASSERT_TRUE(track->has_reading());
    EXPECT_EQ(track->last_t_ns(), reading.platform_t_ns);
    EXPECT_EQ(track->last_xyz_m(), Eigen::Vector3d(12.0, -3.0, 7.5));
    EXPECT_EQ(engine.status().track.accepted(), 1U);

    // A poll without its sample still gives the position; one without either gives nothing.
    reading.platform_t_ns += 20'000'000;
    EXPECT_TRUE(FeedPoll(engine, c, reading, std::nullopt).platform);
    EXPECT_EQ(track->last_t_ns(), reading.platform_t_ns);
    EXPECT_EQ(engine.status().track.accepted(), 1U);
    const PollFed none = FeedPoll(engine, c, pt::PtReading{}, std::nullopt);
    EXPECT_FALSE(none.platform || none.sample);

    // A static platform: the engine keeps no track, the poll still says what it held.
    DaemonConfig fixed;
    ScanEngine other(EngineConfigFrom(fixed), [](const CycleResult&, const CycleContext&) {});
    EXPECT_TRUE(FeedPoll(other, fixed, reading, std::nullopt).platform);
    EXPECT_EQ(other.platform_track(), nullptr);
}

}  // namespace
}  // namespace hatch::daemon
