// The platform position from Modbus (platform_track.hpp): readings refused by reason, and per
// scan where the platform was, how old that was and whether it moved, against hand-made
// histories.
#include "platform_track.hpp"

#include <gtest/gtest.h>

#include <stdexcept>

namespace hatch::daemon {
namespace {

constexpr int64_t kMs = 1'000'000;
constexpr int64_t kS = 1'000'000'000;

PlatformTrackConfig Config() {
    PlatformTrackConfig c;
    c.max_age_ns = 500 * kMs;
    c.max_motion_m = 0.05;
    c.max_speed_m_s = 4.0;
    return c;
}

uint64_t Count(const PlatformTrack& t, PlatformInsert s) {
    return t.stats().inserts[static_cast<std::size_t>(s)];
}

TEST(PlatformTrack, RefusesNonFiniteBackwardsAndTooFastReadings) {
    PlatformTrack t(Config());
    EXPECT_EQ(t.Insert(10 * kS, {1.0, 2.0, 0.0}), PlatformInsert::kAccepted);
    EXPECT_EQ(t.Insert(11 * kS, {NAN, 2.0, 0.0}), PlatformInsert::kNonFinite);
    EXPECT_EQ(t.Insert(10 * kS, {1.0, 2.0, 0.0}), PlatformInsert::kNotIncreasing);
    // 0.5 m in 100 ms is 5 m/s, over the 4 m/s bound; 0.3 m in 100 ms (3 m/s) is a crane.
    EXPECT_EQ(t.Insert(10 * kS + 100 * kMs, {1.5, 2.0, 0.0}), PlatformInsert::kTooFast);
    EXPECT_EQ(t.Insert(10 * kS + 100 * kMs, {1.3, 2.0, 0.0}), PlatformInsert::kAccepted);
    // A step after a long silence is accepted: 2 m in 1 s is within the bound.
    EXPECT_EQ(t.Insert(11 * kS + 100 * kMs, {3.3, 2.0, 0.0}), PlatformInsert::kAccepted);
    EXPECT_EQ(Count(t, PlatformInsert::kAccepted), 3u);
    EXPECT_EQ(Count(t, PlatformInsert::kNonFinite), 1u);
    EXPECT_EQ(Count(t, PlatformInsert::kNotIncreasing), 1u);
    EXPECT_EQ(Count(t, PlatformInsert::kTooFast), 1u);
    EXPECT_EQ(t.last_xyz_m(), Eigen::Vector3d(3.3, 2.0, 0.0));
}

TEST(PlatformTrack, StillPlatformIsKnownWithTheLastReadingBeforeTheEnd) {
    PlatformTrack t(Config());
    for (int i = 0; i <= 60; ++i) {  // 20 Hz over 3 s, 1 mm of jitter
        t.Insert(100 * kS + i * 50 * kMs, {12.0 + 0.001 * (i % 2), -4.0, 0.5});
    }
    // Scan from 100.2 s to 102.02 s: the last reading at or before the end is at 102.0 s.
    const PlatformAtScan a = t.AtScan(100 * kS + 200 * kMs, 102 * kS + 20 * kMs);
    EXPECT_TRUE(a.known);
    EXPECT_FALSE(a.moved);
    EXPECT_NEAR(a.age_s, 0.020, 1e-12);
    EXPECT_NEAR(a.motion_m, 0.001, 1e-12);
    EXPECT_EQ(a.xyz_m, Eigen::Vector3d(12.0, -4.0, 0.5));  // i = 40 is even
    EXPECT_TRUE(a.reason.empty());
    EXPECT_EQ(t.stats().scans_stale, 0u);
    EXPECT_EQ(t.stats().scans_moving, 0u);
}

TEST(PlatformTrack, NoReadingOrAStaleOneLeavesThePositionUnknown) {
    PlatformTrack t(Config());
    PlatformAtScan a = t.AtScan(0, kS);
    EXPECT_FALSE(a.known);
    EXPECT_EQ(a.age_s, -1.0);
    EXPECT_NE(a.reason.find("no platform position read yet"), std::string::npos);

    t.Insert(10 * kS, {1.0, 1.0, 0.0});
    a = t.AtScan(5 * kS, 9 * kS);  // the only reading came after the scan
    EXPECT_FALSE(a.known);
    EXPECT_NE(a.reason.find("before the scan ended"), std::string::npos);

    a = t.AtScan(10 * kS, 10 * kS + 600 * kMs);  // 0.6 s old at the end, max 0.5 s
    EXPECT_FALSE(a.known);
    EXPECT_NEAR(a.age_s, 0.6, 1e-12);
    EXPECT_NE(a.reason.find("0.6 s old"), std::string::npos) << a.reason;
    EXPECT_EQ(t.stats().scans_stale, 3u);
}

TEST(PlatformTrack, TravelDuringTheScanCountsTheReadingInForceAtItsStart) {
    PlatformTrack t(Config());
    t.Insert(10 * kS, {5.0, 0.0, 0.0});               // in force when the scan starts at 10.4 s
    t.Insert(10 * kS + 800 * kMs, {5.08, 0.0, 0.0});  // 8 cm later, inside the scan
    t.Insert(11 * kS + 200 * kMs, {5.08, 0.0, 0.0});
    const PlatformAtScan a = t.AtScan(10 * kS + 400 * kMs, 11 * kS + 300 * kMs);
    EXPECT_TRUE(a.known);
    EXPECT_TRUE(a.moved);
    EXPECT_NEAR(a.motion_m, 0.08, 1e-12);
    EXPECT_NE(a.reason.find("moved 0.08 m"), std::string::npos) << a.reason;
    EXPECT_EQ(t.stats().scans_moving, 1u);
    // The same history seen by a scan after the move: still.
    const PlatformAtScan b = t.AtScan(10 * kS + 900 * kMs, 11 * kS + 300 * kMs);
    EXPECT_FALSE(b.moved);
    EXPECT_NEAR(b.motion_m, 0.0, 1e-12);
}

TEST(PlatformTrack, HistoryIsBounded) {
    PlatformTrackConfig c = Config();
    c.max_readings = 100;
    PlatformTrack t(c);
    for (int i = 0; i < 1000; ++i) {
        t.Insert(i * 20 * kMs, {0.0, 0.0, 0.0});
    }
    // Readings older than the last 100 are gone: a scan over the early ones sees none before.
    const PlatformAtScan a = t.AtScan(0, 100 * kMs);
    EXPECT_FALSE(a.known);
    EXPECT_TRUE(t.AtScan(19 * kS, 19 * kS + 900 * kMs).known);
}

TEST(PlatformTrack, ConfigIsChecked) {
    PlatformTrackConfig c = Config();
    c.max_motion_m = 0.0;
    EXPECT_THROW(PlatformTrack{c}, std::invalid_argument);
    c = Config();
    c.max_age_ns = 0;
    EXPECT_THROW(PlatformTrack{c}, std::invalid_argument);
    c = Config();
    c.max_speed_m_s = NAN;
    EXPECT_THROW(PlatformTrack{c}, std::invalid_argument);
}

TEST(PlatformFromReading, NeedsXAndYAndTakesZFromTheReadingOrTheDefault) {
    pt::PtReading r;
    r.platform_m = {3.0, 4.0, 5.0};
    r.present = pt::kHasPlatformX;
    EXPECT_FALSE(PlatformFromReading(r, 9.0));
    r.present |= pt::kHasPlatformY;
    EXPECT_EQ(*PlatformFromReading(r, 9.0), Eigen::Vector3d(3.0, 4.0, 9.0));
    r.present |= pt::kHasPlatformZ;
    EXPECT_EQ(*PlatformFromReading(r, 9.0), Eigen::Vector3d(3.0, 4.0, 5.0));
}

}  // namespace
}  // namespace hatch::daemon
