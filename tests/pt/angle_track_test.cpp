// Angle track: interpolation against an analytic trajectory, wrap, gap refusal, extrapolation
// horizon, Wait/Ok/Never, physics rejections (docs/frames.md "Time"; drivers/pt/README.md
// "Timestamps and sample checks").
#include "hatch/pt/angle_track.hpp"

#include "../core/enum_table_check.hpp"

#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <limits>
#include <numbers>
#include <random>
#include <set>
#include <stdexcept>

namespace hatch::pt {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;
constexpr std::int64_t kMs = 1'000'000;
constexpr std::int64_t kNever = std::numeric_limits<std::int64_t>::max();

// Analytic truth: pan 8 deg/s from 350 deg (wrapping through 360), tilt a sine.
double TruePan(double t_s) {
    return std::fmod(350.0 + 8.0 * t_s, 360.0) * kDeg;
}
double TrueTilt(double t_s) {
    return 20.0 * std::sin(0.4 * t_s) * kDeg;
}

TEST(SampleFromReading, CaptureResponseBecomesASample) {
    // The capture path: a Modbus/TCP response block with its request's start address.
    const RegisterMap map(DefaultRegisterMapConfig());
    const std::array<std::uint16_t, 5> regs = {0x0000, 9000, 0xFFFF, 0xFA24, 0x0003};
    PtReading r;
    ASSERT_EQ(map.Decode(Table::kHolding, 0, regs, r), DecodeStatus::kOk);
    const auto s = SampleFromReading(r, 123 * kMs, 40'000);
    ASSERT_TRUE(s.has_value());
    EXPECT_EQ(s->t_ns, 123 * kMs);
    EXPECT_EQ(s->uncertainty_ns, 40'000);
    EXPECT_NEAR(s->pan_rad, 90.0 * kDeg, 1e-12);
    EXPECT_NEAR(s->tilt_rad, -15.0 * kDeg, 1e-12);
    EXPECT_EQ(s->flags, kFlagMoving | kFlagInPosition);
    // Tilt only: no sample.
    PtReading partial;
    map.Decode(Table::kHolding, 2, std::span(regs).subspan(2), partial);
    EXPECT_FALSE(SampleFromReading(partial, 0, 0).has_value());
}

TEST(AngleTrack, InsertStatusNamesAreDistinctSnakeCase) {
    EXPECT_EQ(InsertStatusName(InsertStatus::kAccepted), "accepted");
    EXPECT_EQ(InsertStatusName(InsertStatus::kTooFast), "too_fast");
    EXPECT_EQ(InsertStatusName(InsertStatus::kFrozen), "frozen");
    std::set<std::string_view> names;
    for (std::size_t i = 0; i < kInsertStatusCount; ++i) {
        const std::string_view n = InsertStatusName(static_cast<InsertStatus>(i));
        EXPECT_NE(n, "?");
        EXPECT_EQ(n.find_first_not_of("abcdefghijklmnopqrstuvwxyz_"), std::string_view::npos) << n;
        names.insert(n);
    }
    EXPECT_EQ(names.size(), kInsertStatusCount);
}

TEST(AngleTrack, EmptyAnswersWaitThenNever) {
    const AngleTrack track;
    EXPECT_EQ(track.Query(1000 * kMs, 1000 * kMs).status, QueryStatus::kWait);
    const AngleQuery q = track.Query(1000 * kMs, 1200 * kMs);
    EXPECT_EQ(q.status, QueryStatus::kNever);
    EXPECT_EQ(q.reason, NeverReason::kNoData);
    EXPECT_TRUE(track.IsStale(0));
}

TEST(AngleTrack, InterpolatesAnalyticTrajectoryWithLatencyAndWrap) {
    AngleTrackConfig cfg;
    cfg.latency_ns = 15 * kMs;
    AngleTrack track(cfg);
    // Samples every 20 ms; the reported angle is the truth at (t − L).
    const std::int64_t t0 = 5'000 * kMs;
    for (int i = 0; i <= 250; ++i) {
        const std::int64_t t = t0 + i * 20 * kMs;
        const double tv = static_cast<double>(t - cfg.latency_ns - t0) * 1e-9;
        ASSERT_EQ(track.Insert({t, TruePan(tv), TrueTilt(tv), 50'000, kFlagMoving}),
                  InsertStatus::kAccepted);
    }
    std::mt19937 rng(7);
    std::uniform_int_distribution<std::int64_t> when(t0 - cfg.latency_ns,
                                                     t0 + 5'000 * kMs - cfg.latency_ns);
    for (int i = 0; i < 2000; ++i) {
        const std::int64_t t = when(rng);
        const AngleQuery q = track.Query(t, kNever);
        ASSERT_EQ(q.status, QueryStatus::kOk) << t;
        const double tv = static_cast<double>(t - t0) * 1e-9;
        // Pan is linear: exact but for the wrap; tilt: chord error ≤ ω²A·h²/8 ≈ 1.1e-5 rad.
        const double pan_err = std::remainder(q.pan_rad - TruePan(tv), 2.0 * std::numbers::pi);
        EXPECT_NEAR(pan_err, 0.0, 1e-9);
        EXPECT_GE(q.pan_rad, 0.0);
        EXPECT_LT(q.pan_rad, 2.0 * std::numbers::pi);
        EXPECT_NEAR(q.tilt_rad, TrueTilt(tv), 2e-5);
        EXPECT_EQ(q.flags & kFlagMoving, kFlagMoving);
        EXPECT_EQ(q.uncertainty_ns, 50'000);
    }
    // The sample pair around the wrap (350 + 8·1.25 = 360) was interpolated the short way.
    const std::int64_t across = t0 + 1'255 * kMs;
    const AngleQuery q = track.Query(across, kNever);
    ASSERT_EQ(q.status, QueryStatus::kOk);
    EXPECT_NEAR(q.pan_rad, 0.04 * kDeg, 1e-9);
}

TEST(AngleTrack, WaitOkNeverAroundTheEnds) {
    AngleTrackConfig cfg;
    cfg.latency_ns = 10 * kMs;
    cfg.stale_after_ns = 50 * kMs;
    cfg.max_extrapolation_ns = 30 * kMs;
    AngleTrack track(cfg);
    for (int i = 0; i < 5; ++i) {
        const double deg = static_cast<double>(i);  // 1 deg per 20 ms = 50 deg/s
        ASSERT_EQ(track.Insert({i * 20 * kMs + 100 * kMs, deg * kDeg, 0.0, 0, 0}),
                  InsertStatus::kAccepted);
    }
    // Valid times: 90, 110, ..., 170 ms.
    EXPECT_EQ(track.Query(80 * kMs, 200 * kMs).reason, NeverReason::kTooOld);
    EXPECT_EQ(track.Query(170 * kMs, 180 * kMs).status, QueryStatus::kOk);
    // After the newest: Wait until (t + L + stale_after) has passed.
    EXPECT_EQ(track.Query(180 * kMs, 200 * kMs).status, QueryStatus::kWait);
    const AngleQuery ex = track.Query(180 * kMs, 241 * kMs);
    ASSERT_EQ(ex.status, QueryStatus::kOk);
    EXPECT_NE(ex.flags & kFlagExtrapolated, 0u);
    EXPECT_NEAR(ex.pan_rad, 4.5 * kDeg, 1e-9);
    // Beyond the horizon (170 + 30 ms): Never, stale.
    const AngleQuery st = track.Query(201 * kMs, 262 * kMs);
    EXPECT_EQ(st.status, QueryStatus::kNever);
    EXPECT_EQ(st.reason, NeverReason::kStale);
    EXPECT_FALSE(track.IsStale(180 * kMs + 50 * kMs));
    EXPECT_TRUE(track.IsStale(180 * kMs + 51 * kMs));
}

TEST(AngleTrack, RefusesToInterpolateAcrossGap) {
    AngleTrackConfig cfg;
    cfg.max_gap_ns = 60 * kMs;
    AngleTrack track(cfg);
    ASSERT_EQ(track.Insert({0, 0.0, 0.0, 0, 0}), InsertStatus::kAccepted);
    ASSERT_EQ(track.Insert({20 * kMs, 0.001, 0.0, 0, 0}), InsertStatus::kAccepted);
    ASSERT_EQ(track.Insert({120 * kMs, 0.006, 0.0, 0, 0}), InsertStatus::kAccepted);  // 100 ms gap
    EXPECT_EQ(track.Query(10 * kMs, kNever).status, QueryStatus::kOk);
    const AngleQuery q = track.Query(70 * kMs, kNever);
    EXPECT_EQ(q.status, QueryStatus::kNever);
    EXPECT_EQ(q.reason, NeverReason::kGap);
    // Exactly on a sample after the gap is fine.
    EXPECT_EQ(track.Query(120 * kMs, kNever).status, QueryStatus::kOk);
}

TEST(AngleTrack, RejectsImpossibleSamplesAndCounts) {
    AngleTrackConfig cfg;
    cfg.tilt_min_rad = -45 * kDeg;
    cfg.tilt_max_rad = 45 * kDeg;
    cfg.pan_max_speed_rad_s = 30 * kDeg;
    cfg.resync_after_rejects = 3;
    AngleTrack track(cfg);
    ASSERT_EQ(track.Insert({0, 10 * kDeg, 0.0, 0, 0}), InsertStatus::kAccepted);
    EXPECT_EQ(track.Insert({20 * kMs, 10 * kDeg, 50 * kDeg, 0, 0}), InsertStatus::kOutOfRange);
    EXPECT_EQ(track.Insert({20 * kMs, std::nan(""), 0.0, 0, 0}), InsertStatus::kNonFinite);
    EXPECT_EQ(track.Insert({0, 10 * kDeg, 0.0, 0, 0}), InsertStatus::kNotIncreasing);
    EXPECT_EQ(track.Insert({20 * kMs, 10 * kDeg, 0.0, 0, kFlagFrozen}), InsertStatus::kFrozen);
    // 30 deg/s over 20 ms allows 0.6 deg (+0.2 tolerance); a 5 deg jump is impossible.
    EXPECT_EQ(track.Insert({20 * kMs, 15 * kDeg, 0.0, 0, 0}), InsertStatus::kTooFast);
    EXPECT_EQ(track.Insert({40 * kMs, 10.7 * kDeg, 0.0, 0, 0}), InsertStatus::kAccepted);
    // Wrap: 359.9 → 0.1 deg is a 0.2 deg step, not 359.8.
    AngleTrack wrap(cfg);
    ASSERT_EQ(wrap.Insert({0, 359.9 * kDeg, 0.0, 0, 0}), InsertStatus::kAccepted);
    EXPECT_EQ(wrap.Insert({20 * kMs, 0.1 * kDeg, 0.0, 0, 0}), InsertStatus::kAccepted);
    // A persistent new level: rejected twice, then accepted as a resync with a break before it.
    EXPECT_EQ(track.Insert({60 * kMs, 90 * kDeg, 0.0, 0, 0}), InsertStatus::kTooFast);
    EXPECT_EQ(track.Insert({80 * kMs, 90 * kDeg, 0.0, 0, 0}), InsertStatus::kTooFast);
    EXPECT_EQ(track.Insert({100 * kMs, 90 * kDeg, 0.0, 0, 0}), InsertStatus::kAcceptedResync);
    EXPECT_EQ(track.Query(70 * kMs, kNever).reason, NeverReason::kGap);
    EXPECT_EQ(track.Insert({120 * kMs, 90.1 * kDeg, 0.0, 0, 0}), InsertStatus::kAccepted);
    EXPECT_EQ(track.Query(110 * kMs, kNever).status, QueryStatus::kOk);
    const auto& st = track.stats().inserts;
    EXPECT_EQ(st[static_cast<std::size_t>(InsertStatus::kTooFast)], 3u);
    EXPECT_EQ(st[static_cast<std::size_t>(InsertStatus::kOutOfRange)], 1u);
    EXPECT_EQ(st[static_cast<std::size_t>(InsertStatus::kFrozen)], 1u);
    EXPECT_EQ(track.stats().accepted(), 4u);
}

TEST(AngleTrack, RingOverwritesOldest) {
    AngleTrackConfig cfg;
    cfg.capacity = 4;
    AngleTrack track(cfg);
    for (int i = 0; i < 10; ++i) {
        ASSERT_EQ(track.Insert({i * 10 * kMs, 0.0, 0.0, 0, 0}), InsertStatus::kAccepted);
    }
    EXPECT_EQ(track.size(), 4u);
    EXPECT_EQ(track.Query(55 * kMs, kNever).reason, NeverReason::kTooOld);
    EXPECT_EQ(track.Query(65 * kMs, kNever).status, QueryStatus::kOk);
    track.Clear();
    EXPECT_EQ(track.size(), 0u);
}

TEST(AngleTrack, ExtremeTimesNeverOverflow) {
    AngleTrack track;
    ASSERT_EQ(track.Insert({-1'000 * kMs, 0.1, 0.0, 0, 0}), InsertStatus::kAccepted);
    ASSERT_EQ(track.Insert({-980 * kMs, 0.1, 0.0, 0, 0}), InsertStatus::kAccepted);
    constexpr std::int64_t kMin = std::numeric_limits<std::int64_t>::min();
    EXPECT_EQ(track.Query(kNever, kNever).status, QueryStatus::kWait);  // now == t
    EXPECT_EQ(track.Query(kNever / 2, kNever).reason, NeverReason::kStale);
    EXPECT_EQ(track.Query(kMin, kNever).reason, NeverReason::kTooOld);
    EXPECT_EQ(track.Query(kNever, kMin).status, QueryStatus::kWait);
    EXPECT_FALSE(track.IsStale(kMin));
    EXPECT_TRUE(track.IsStale(kNever));
    EXPECT_EQ(track.Insert({kNever, 0.1, 0.0, 0, 0}), InsertStatus::kNonFinite);
    EXPECT_EQ(track.Insert({0, 0.1, 0.0, kNever, 0}), InsertStatus::kNonFinite);
}

TEST(AngleTrack, ConfigErrorsNameTheField) {
    AngleTrackConfig cfg;
    cfg.capacity = 1;
    EXPECT_THROW(AngleTrack{cfg}, std::invalid_argument);
    cfg = {};
    cfg.max_gap_ns = 0;
    EXPECT_THROW(AngleTrack{cfg}, std::invalid_argument);
    cfg = {};
    cfg.pan_wrap_period_rad = 0.0;
    try {
        AngleTrack t(cfg);
        FAIL();
    } catch (const std::invalid_argument& e) {
        EXPECT_NE(std::string(e.what()).find("pan_wrap_period_rad"), std::string::npos);
    }
}

TEST(AngleTrack, NameTablesAreComplete) {
    test::ExpectCompleteTable(kInsertStatusNames, kInsertStatusCount);
    test::ExpectCompleteTable(kNeverReasonNames, 5);  // kNone..kStale, by hand
    EXPECT_EQ(InsertStatusName(InsertStatus::kAcceptedResync), "accepted_resync");
}

}  // namespace
}  // namespace hatch::pt
