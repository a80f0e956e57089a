// Loss tracking (stamps + encoder continuity) and the sensor→host clock estimator.
#include "hatch/m8/tracking.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

namespace hatch::m8 {
namespace {

constexpr double kPeriodNs = 50 * 1e9 / 53828.0;  // 928.9 µs

// Packet i of a steady 10 Hz stream (1.932 counts per firing) starting at stamp0.
DecodedPacket StreamPacket(int64_t i, int64_t stamp0_ns = 1'000'000'000'000LL) {
    DecodedPacket d;
    d.type = kTypeM8Full;
    d.stamp_ns = stamp0_ns + std::llround(static_cast<double>(i) * kPeriodNs);
    const double counts_per_firing = 10400.0 * 10.0 / 53828.0;
    for (int k = 0; k < 50; ++k) {
        const double pos = std::fmod(static_cast<double>(i * 50 + k) * counts_per_firing, 10400.0);
        d.firings[static_cast<std::size_t>(k)].position = static_cast<uint16_t>(pos);
    }
    return d;
}

TEST(M8Loss, SteadyStreamHasNoLoss) {
    LossTracker t;
    for (int i = 0; i < 500; ++i) {
        EXPECT_EQ(t.Observe(StreamPacket(i)), 0u);
    }
    EXPECT_EQ(t.stats().packets, 500u);
    EXPECT_EQ(t.stats().gaps, 0u);
    EXPECT_EQ(t.stats().missing_packets, 0u);
    EXPECT_EQ(t.stats().encoder_discontinuities, 0u);
    EXPECT_EQ(t.stats().time_jumps, 0u);
    EXPECT_DOUBLE_EQ(t.CycleCompleteness().Fraction(), 1.0);
}

TEST(M8Loss, DroppedPacketsCountedAndCompletenessPerCycle) {
    LossTracker t;
    t.BeginCycle();
    for (int i = 0; i < 100; ++i) {
        if (i >= 40 && i < 43)
            continue;  // 3 lost
        if (i == 70)
            continue;  // 1 lost
        const uint64_t m = t.Observe(StreamPacket(i));
        EXPECT_EQ(m, i == 43 ? 3u : i == 71 ? 1u : 0u) << i;
    }
    EXPECT_EQ(t.stats().gaps, 2u);
    EXPECT_EQ(t.stats().missing_packets, 4u);
    EXPECT_EQ(t.stats().encoder_discontinuities, 2u);
    EXPECT_EQ(t.CycleCompleteness().received, 96u);
    EXPECT_EQ(t.CycleCompleteness().missing, 4u);
    EXPECT_DOUBLE_EQ(t.CycleCompleteness().Fraction(), 0.96);
    t.BeginCycle();
    EXPECT_EQ(t.CycleCompleteness().received, 0u);
    EXPECT_DOUBLE_EQ(t.CycleCompleteness().Fraction(), 1.0);
}

TEST(M8Loss, ClockJumpIsNotLoss) {
    LossTracker t;
    for (int i = 0; i < 10; ++i)
        t.Observe(StreamPacket(i));
    // GPS lock: the time base moves by +3 h; then backwards by 1 s.
    t.Observe(StreamPacket(10, 1'000'000'000'000LL + 10'800'000'000'000LL));
    t.Observe(StreamPacket(11, 1'000'000'000'000LL + 10'799'000'000'000LL));
    EXPECT_EQ(t.stats().time_jumps, 2u);
    EXPECT_EQ(t.stats().missing_packets, 0u);
}

TEST(M8Loss, EncoderDeltaWraps) {
    EXPECT_EQ(EncoderDelta(10399, 0), 1);
    EXPECT_EQ(EncoderDelta(0, 10399), -1);
    EXPECT_EQ(EncoderDelta(100, 300), 200);
    EXPECT_EQ(EncoderDelta(0, 5200), 5200);
    EXPECT_EQ(EncoderDelta(5200, 0), 5200);
}

TEST(M8Loss, ConfigValidated) {
    LossConfig c;
    c.gap_factor = 1.0;
    EXPECT_THROW(LossTracker{c}, std::invalid_argument);
    c = {};
    c.packet_period_ns = -1;
    EXPECT_THROW(LossTracker{c}, std::invalid_argument);
}

// A sensor whose clock runs drift_ppm fast against the host, sending one packet a period, with
// network latency base + exponential jitter (seeded).
struct FakeLink {
    double drift_ppm = 30.0;
    int64_t sensor0_ns = 1'700'000'000'000'000'000LL;  // GPS epoch time
    int64_t host0_ns = 5'000'000'000LL;                // monotonic: 5 s after host boot
    double base_latency_ns = 80'000.0;
    std::mt19937 rng{1234};
    std::exponential_distribution<double> jitter{1.0 / 300'000.0};  // mean 300 µs

    // True host time at which the sensor stamp of packet i was taken.
    int64_t HostAtStamp(int64_t i) const {
        return host0_ns + std::llround(static_cast<double>(i) * kPeriodNs);
    }
    int64_t Sensor(int64_t i) const {
        const double host_elapsed = static_cast<double>(i) * kPeriodNs;
        return sensor0_ns + std::llround(host_elapsed * (1.0 + drift_ppm * 1e-6));
    }
    int64_t Rx(int64_t i) { return HostAtStamp(i) + std::llround(base_latency_ns + jitter(rng)); }
};

TEST(M8Clock, ConvergesToMinimumLatencyAndDrift) {
    FakeLink link;
    ClockEstimator clk;
    EXPECT_EQ(clk.Observe(link.Sensor(0), link.Rx(0)), ClockEstimator::Event::kFirst);
    const int n = 10'000;  // ≈ 9.3 s
    for (int i = 1; i < n; ++i) {
        ASSERT_EQ(clk.Observe(link.Sensor(i), link.Rx(i)), ClockEstimator::Event::kNone) << i;
    }
    // The estimate maps sensor time to "host time of the stamp + the least latency"; the
    // minimum of ~100 exponential samples per block is within a few µs of the base latency.
    const int64_t i = n - 1;
    const double err = static_cast<double>(clk.HostTimeNs(link.Sensor(i)) - link.HostAtStamp(i)) -
                       link.base_latency_ns;
    EXPECT_LT(std::abs(err), 20'000.0) << err;
    // host − sensor shrinks by 30 ppm of sensor time: d(offset)/d(sensor) ≈ −30 ppm.
    EXPECT_NEAR(clk.stats().drift_ppm, -30.0, 3.0);
    EXPECT_EQ(clk.stats().jumps, 0u);
    EXPECT_EQ(clk.stats().samples, static_cast<uint64_t>(n));
}

TEST(M8Clock, OneLatePacketIsNotAJump) {
    FakeLink link;
    ClockEstimator clk;
    for (int i = 0; i < 500; ++i)
        clk.Observe(link.Sensor(i), link.Rx(i));
    EXPECT_EQ(clk.Observe(link.Sensor(500), link.Rx(500) + 200'000'000),
              ClockEstimator::Event::kNone);
    for (int i = 501; i < 600; ++i)
        clk.Observe(link.Sensor(i), link.Rx(i));
    EXPECT_EQ(clk.stats().jumps, 0u);
}

TEST(M8Clock, JumpForwardDetectedAtOnceBackwardAfterConfirmation) {
    FakeLink link;
    ClockConfig cfg;
    cfg.jump_confirm_packets = 10;
    ClockEstimator clk(cfg);
    for (int i = 0; i < 500; ++i)
        clk.Observe(link.Sensor(i), link.Rx(i));
    // GPS lock moves the sensor time base forward by 3 s: host − sensor drops by 3 s.
    link.sensor0_ns += 3'000'000'000LL;
    EXPECT_EQ(clk.Observe(link.Sensor(500), link.Rx(500)), ClockEstimator::Event::kJump);
    for (int i = 501; i < 1500; ++i)
        clk.Observe(link.Sensor(i), link.Rx(i));
    EXPECT_EQ(clk.stats().jumps, 1u);
    EXPECT_LT(
        std::abs(static_cast<double>(clk.HostTimeNs(link.Sensor(1499)) - link.HostAtStamp(1499)) -
                 link.base_latency_ns),
        50'000.0);
    // A reboot sends the sensor back to "seconds since boot": a run of high offsets.
    link.sensor0_ns = 0;
    int jumps_at = -1;
    for (int i = 1500; i < 1600; ++i) {
        if (clk.Observe(link.Sensor(i) - link.Sensor(1500), link.Rx(i)) ==
            ClockEstimator::Event::kJump) {
            jumps_at = i;
            break;
        }
    }
    EXPECT_EQ(jumps_at, 1500 + 9);
    EXPECT_EQ(clk.stats().jumps, 2u);
}

TEST(M8Clock, StampGivesEveryFiringAHostTime) {
    ClockEstimator clk;
    DecodedPacket d;
    d.stamp_ns = 1'000'000'000;
    for (int k = 0; k < 50; ++k) {
        d.firings[static_cast<std::size_t>(k)].sensor_time_ns = d.stamp_ns - (49 - k) * 18578;
    }
    EXPECT_EQ(clk.Stamp(d, 7'000'000'000), ClockEstimator::Event::kFirst);
    EXPECT_EQ(d.firings[49].host_time_ns, 7'000'000'000);
    EXPECT_EQ(d.firings[0].host_time_ns, 7'000'000'000 - 49 * 18578);
    EXPECT_EQ(d.firings[0].sensor_time_ns, 1'000'000'000 - 49 * 18578);  // kept side by side
}

TEST(M8Clock, ConfigValidated) {
    ClockConfig c;
    c.window_blocks = 1;
    EXPECT_THROW(ClockEstimator{c}, std::invalid_argument);
    c = {};
    c.block_packets = 0;
    EXPECT_THROW(ClockEstimator{c}, std::invalid_argument);
}

}  // namespace
}  // namespace hatch::m8
