#include "sweep_segmenter.hpp"

#include <gtest/gtest.h>

#include <vector>

namespace hatch::daemon {
namespace {

constexpr int64_t kMs = 1'000'000;

// A piecewise-linear tilt trajectory sampled at 50 Hz: (duration s, speed deg/s) legs.
struct Leg {
    double duration_s;
    double speed_deg_s;
};

std::vector<SweepSegmenter::Event> Feed(SweepSegmenter& seg,
                                        double start_deg,
                                        const std::vector<Leg>& legs,
                                        int64_t period_ns = 20 * kMs) {
    std::vector<SweepSegmenter::Event> out;
    int64_t t = 1'000'000'000;
    double a = start_deg;
    for (const Leg& leg : legs) {
        const auto n = static_cast<int>(leg.duration_s * 1e9 / static_cast<double>(period_ns));
        for (int i = 0; i < n; ++i) {
            t += period_ns;
            a += leg.speed_deg_s * static_cast<double>(period_ns) * 1e-9;
            for (const auto& e : seg.OnSample(t, 0.0, a)) {
                out.push_back(e);
            }
        }
    }
    return out;
}

TEST(SweepSegmenter, ForwardAndBackwardSweepsAreTwoScans) {
    SweepSegmenter seg({});
    // 1 s still at −10°, 5 s at +8 deg/s to +30°, 1 s still, 5 s back, 1 s still.
    const auto ev = Feed(seg, -10.0, {{1, 0}, {5, 8}, {1, 0}, {5, -8}, {1, 0}});
    ASSERT_EQ(ev.size(), 4U);
    EXPECT_EQ(ev[0].kind, SweepSegmenter::Event::Kind::kOpened);
    EXPECT_EQ(ev[1].kind, SweepSegmenter::Event::Kind::kClosed);
    const ScanInterval& a = ev[1].scan;
    EXPECT_TRUE(a.accepted) << a.reason;
    EXPECT_EQ(a.direction, 1);
    // Motion starts at t = 2 s (1 s offset + 1 s still); confirmed by its second sample.
    EXPECT_EQ(a.start_ns, 2'000'000'000 + 2 * 20 * kMs);
    // It stops at 7 s; the second still sample confirms.
    EXPECT_EQ(a.end_ns, 7'000'000'000 + 2 * 20 * kMs);
    EXPECT_NEAR(a.from_deg, -10.0 + 2 * 0.16, 1e-9);
    EXPECT_NEAR(a.to_deg, 30.0, 1e-9);
    const ScanInterval& b = ev[3].scan;
    EXPECT_TRUE(b.accepted);
    EXPECT_EQ(b.direction, -1);
    EXPECT_EQ(b.id, 2U);
    EXPECT_EQ(seg.counters().scans_accepted, 2U);

    // Firing membership by time alone.
    EXPECT_FALSE(seg.ScanAt(a.start_ns - 1));
    EXPECT_EQ(seg.ScanAt(a.start_ns)->id, 1U);
    EXPECT_EQ(seg.ScanAt(a.end_ns)->id, 1U);
    EXPECT_FALSE(seg.ScanAt(a.end_ns + 1));
    EXPECT_EQ(seg.ScanAt((b.start_ns + b.end_ns) / 2)->id, 2U);
}

TEST(SweepSegmenter, ShortJiggleIsRejectedWithReason) {
    SweepSegmenter seg({});
    const auto ev = Feed(seg, 0.0, {{1, 0}, {0.5, 6}, {1, 0}});  // 3°
    ASSERT_EQ(ev.size(), 2U);
    EXPECT_FALSE(ev[1].scan.accepted);
    EXPECT_NE(ev[1].scan.reason.find("min_sweep_deg"), std::string::npos) << ev[1].scan.reason;
    EXPECT_EQ(seg.counters().scans_rejected, 1U);
}

TEST(SweepSegmenter, ReversalWithoutStopClosesAndOpens) {
    SweepSegmenter seg({});
    const auto ev = Feed(seg, 0.0, {{1, 0}, {3, 8}, {3, -8}, {1, 0}});
    ASSERT_EQ(ev.size(), 4U);
    EXPECT_EQ(ev[1].kind, SweepSegmenter::Event::Kind::kClosed);
    EXPECT_EQ(ev[2].kind, SweepSegmenter::Event::Kind::kOpened);
    EXPECT_EQ(ev[1].scan.end_ns, ev[2].scan.start_ns);
    EXPECT_EQ(ev[2].scan.direction, -1);
    EXPECT_TRUE(ev[3].scan.accepted);
}

TEST(SweepSegmenter, SilenceClosesAnOpenScanAndOldSamplesAreIgnored) {
    SweepSegmenter seg({});
    (void)Feed(seg, 0.0, {{1, 0}, {3, 8}});
    ASSERT_TRUE(seg.open_scan());
    const int64_t last = seg.horizon_ns();
    EXPECT_TRUE(seg.OnSample(last - kMs, 0, 0).empty());
    EXPECT_EQ(seg.counters().out_of_order, 1U);
    const auto ev = seg.OnSample(last + 2'000 * kMs, 0.0, 24.0);
    ASSERT_FALSE(ev.empty());
    EXPECT_EQ(ev[0].kind, SweepSegmenter::Event::Kind::kClosed);
    EXPECT_FALSE(ev[0].scan.accepted);
    EXPECT_EQ(ev[0].scan.end_ns, last);
}

TEST(SweepSegmenter, PanAxisUnwrapsAcrossTheWrap) {
    SweepSegmenterConfig c;
    c.axis = ScanAxis::kPan;
    SweepSegmenter seg(c);
    int64_t t = 0;
    double pan = 170.0;
    std::vector<SweepSegmenter::Event> ev;
    for (int i = 0; i < 400; ++i) {  // 8 s at 15 deg/s through ±180°, then still
        t += 20 * kMs;
        if (i < 300) {
            pan += 0.3;
        }
        const double wrapped = pan > 180.0 ? pan - 360.0 : pan;
        for (const auto& e : seg.OnSample(t, wrapped, 0.0)) {
            ev.push_back(e);
        }
    }
    ASSERT_EQ(ev.size(), 2U);
    EXPECT_TRUE(ev[1].scan.accepted) << ev[1].scan.reason;
    EXPECT_EQ(ev[1].scan.direction, 1);
}

TEST(SweepSegmenterConfig, ImpossibleValuesNameTheField) {
    SweepSegmenterConfig c;
    c.stop_speed_deg_s = 2.0;  // above the start speed
    EXPECT_THROW({ SweepSegmenter s(c); }, std::invalid_argument);
    try {
        c.Validate();
    } catch (const std::invalid_argument& e) {
        EXPECT_NE(std::string(e.what()).find("scan.stop_speed_deg_s"), std::string::npos);
    }
}

TEST(SweepSegmenter, AFastReturnIsTravelNotAScan) {
    SweepSegmenterConfig c;
    c.expected_speed_deg_s = 8.0;
    SweepSegmenter seg(c);
    // The scan at 8 deg/s, then the return at 20 deg/s.
    const auto ev = Feed(seg, -10.0, {{1, 0}, {5, 8}, {1, 0}, {2, -20}, {1, 0}});
    ASSERT_EQ(ev.size(), 4U);
    EXPECT_TRUE(ev[1].scan.accepted) << ev[1].scan.reason;
    EXPECT_FALSE(ev[3].scan.accepted);
    EXPECT_NE(ev[3].scan.reason.find("travel"), std::string::npos) << ev[3].scan.reason;
}

TEST(SweepSegmenter, NoSamplesNoScans) {
    const SweepSegmenter seg({});
    EXPECT_FALSE(seg.ScanAt(0));
    EXPECT_FALSE(seg.open_scan());
}

}  // namespace
}  // namespace hatch::daemon
