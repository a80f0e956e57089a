// The shared data path on a scene with known truth: M8 packets from a small ray caster (a box
// hatch: four inner walls, a cargo floor, the deck around it) and PT samples of a tilt sweep,
// fed to the engine in time order as live and replay would.
#include "scan_engine.hpp"

#include "box_traffic.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>
#include <vector>

namespace hatch::daemon {
namespace {

using test::BoxScene;
using test::Config;
using test::Event;
using test::MakeTraffic;

struct Collected {
    std::vector<CycleResult> results;
    std::vector<CycleContext> contexts;
    std::array<uint64_t, 3> hough_window{};  ///< status: cycles by HoughWindowUse
};

Collected Feed(const std::vector<Event>& ev,
               const std::function<bool(const Event&, ScanEngine&)>& intercept = {},
               const ScanEngineConfig& config = Config()) {
    Collected out;
    ScanEngine engine(config, [&](const CycleResult& r, const CycleContext& c) {
        out.results.push_back(r);
        out.contexts.push_back(c);
    });
    test::FeedAll(engine, ev, intercept);
    out.hough_window = engine.status().hough_window;
    return out;
}

void ExpectCornersOf(const CycleResult& r, const BoxScene& s, double tol) {
    ASSERT_TRUE(r.found) << r.reason;
    for (const Corner& c : r.corners) {
        const double x = c.a == Side::kXMin ? s.x0 : s.x1;
        const double y = c.b == Side::kYMin ? s.y0 : s.y1;
        ::testing::Test::RecordProperty(
            std::string(SideName(c.a)) + "_" + SideName(c.b) + "_err_mm",
            static_cast<int>(1000 * (c.p_m - Eigen::Vector2d(x, y)).norm()));
        EXPECT_LT((c.p_m - Eigen::Vector2d(x, y)).norm(), tol)
            << SideName(c.a) << "/" << SideName(c.b) << " " << c.p_m.transpose();
    }
}

class ScanEngineTest : public ::testing::Test {
  protected:
    static void SetUpTestSuite() { traffic_ = new std::vector<Event>(MakeTraffic(BoxScene{})); }
    static void TearDownTestSuite() { delete traffic_; }
    static std::vector<Event>* traffic_;
};
std::vector<Event>* ScanEngineTest::traffic_ = nullptr;

TEST_F(ScanEngineTest, TwoSweepsGiveTwoCyclesWithTheCornersOfTheScene) {
    const Collected c = Feed(*traffic_);
    ASSERT_EQ(c.results.size(), 2U);
    for (std::size_t i = 0; i < 2; ++i) {
        ExpectCornersOf(c.results[i], BoxScene{}, 0.15);
        EXPECT_TRUE(c.contexts[i].complete) << c.contexts[i].incomplete_reason;
        EXPECT_EQ(c.contexts[i].seq, i + 1);
        EXPECT_GT(c.contexts[i].points_in_geofence, 100000U);
    }
    EXPECT_EQ(c.contexts[0].scan_direction, 1);
    EXPECT_EQ(c.contexts[1].scan_direction, -1);
    // Both sweeps span close to 80° in 4 s.
    EXPECT_NEAR(c.contexts[0].scan_end_unix_s - c.contexts[0].scan_start_unix_s, 4.0, 0.1);
}

TEST_F(ScanEngineTest, TheSameTrafficInAnotherInterleavingGivesTheSameCycles) {
    // Live interleaving differs from replay's: here every PT sample arrives 30 ms late.
    std::vector<Event> late = *traffic_;
    for (Event& e : late) {
        if (!e.is_packet) {
            e.t_ns += 30'000'000;
        }
    }
    std::stable_sort(late.begin(), late.end(),
                     [](const Event& a, const Event& b) { return a.t_ns < b.t_ns; });
    // The samples keep their own times; only their arrival moves.
    for (Event& e : late) {
        if (!e.is_packet) {
            e.t_ns -= 30'000'000;
        }
    }
    const Collected a = Feed(*traffic_);
    const Collected b = Feed(late);
    ASSERT_EQ(a.results.size(), b.results.size());
    for (std::size_t i = 0; i < a.results.size(); ++i) {
        for (std::size_t k = 0; k < 4; ++k) {
            EXPECT_EQ(a.results[i].corners[k].p_m, b.results[i].corners[k].p_m);
        }
        EXPECT_EQ(a.results[i].counters.voxels_set, b.results[i].counters.voxels_set);
    }
}

// The largest distance between a cycle's corners and the same corners (by edge pair) of
// another run of the same scan.
double CornerShift(const CycleResult& a, const CycleResult& b) {
    double worst = 0.0;
    for (const Corner& ca : a.corners) {
        for (const Corner& cb : b.corners) {
            if (ca.a == cb.a && ca.b == cb.b) {
                worst = std::max(worst, (ca.p_m - cb.p_m).norm());
            }
        }
    }
    return worst;
}

// The loss policy: lost data costs only the firings that were lost.
TEST_F(ScanEngineTest, AStreamGapCostsOnlyItsFiringsAndIsReported) {
    int packets = 0;
    const Collected clean = Feed(*traffic_);
    const Collected c = Feed(*traffic_, [&](const Event& e, ScanEngine& engine) {
        if (e.is_packet && ++packets >= 2000 && packets < 2010) {  // ~1.9 s in: mid-sweep
            if (packets == 2000) {
                engine.OnStreamGap(10 * 6632, e.t_ns);
            }
            return true;
        }
        return false;
    });
    ASSERT_EQ(c.results.size(), 2U);
    const ScanLoss& l = c.contexts[0].loss;
    EXPECT_TRUE(l.evaluated) << l.reason;
    // The stamps say ten packets of 50 firings went missing, and why.
    EXPECT_EQ(l.firings_lost, 500U);
    EXPECT_EQ(l.lost_by_cause[static_cast<std::size_t>(LossCause::kStreamGap)], 500U);
    EXPECT_EQ(l.stream_gaps, 1U);
    EXPECT_EQ(l.gap_bytes, 10U * 6632U);
    EXPECT_EQ(l.largest_hole.cause, LossCause::kStreamGap);
    // Ten packets are 500 firings: the hole between the firings around them is 501 firing
    // periods, 9.3 ms; at 20 deg/s, 0.19 deg of the sweep.
    EXPECT_NEAR(l.largest_hole.s, 501 / 53828.0, 1e-5);
    EXPECT_NEAR(l.largest_hole.deg, 20.0 * 501 / 53828.0, 0.005);
    EXPECT_FALSE(c.contexts[0].complete);  // something was lost, and the scan still counts
    ExpectCornersOf(c.results[0], BoxScene{}, 0.15);
    EXPECT_LT(CornerShift(c.results[0], clean.results[0]), 0.01);
    ASSERT_TRUE(c.contexts[0].result.has_value());
    EXPECT_TRUE(c.contexts[0].result->valid) << c.contexts[0].result->reason;
    EXPECT_TRUE(c.contexts[1].complete);
    EXPECT_EQ(c.contexts[1].loss.firings_lost, 0U);
    ExpectCornersOf(c.results[1], BoxScene{}, 0.15);
}

TEST_F(ScanEngineTest, OnePercentRandomPacketLossMovesNoCornerByACentimetre) {
    // UDP-like loss: datagrams vanish without the transport saying so; the stamps tell.
    const Collected clean = Feed(*traffic_);
    uint64_t dropped_in_first = 0;
    uint32_t state = 12345;
    const int64_t first_end_ns =
        static_cast<int64_t>(clean.contexts[0].scan_end_unix_s * 1e9);  // box traffic: t = UNIX
    const Collected c = Feed(*traffic_, [&](const Event& e, ScanEngine&) {
        if (!e.is_packet) {
            return false;
        }
        state = state * 1664525U + 1013904223U;
        const bool drop = (state >> 8) % 100U == 0U;
        dropped_in_first += (drop && e.t_ns < first_end_ns) ? 1U : 0U;
        return drop;
    });
    ASSERT_EQ(c.results.size(), 2U);
    for (std::size_t i = 0; i < 2; ++i) {
        const ScanLoss& l = c.contexts[i].loss;
        EXPECT_TRUE(l.evaluated) << l.reason;
        EXPECT_GT(l.fraction, 0.005) << i;
        EXPECT_LT(l.fraction, 0.02) << i;
        EXPECT_EQ(l.lost_by_cause[static_cast<std::size_t>(LossCause::kPacketLoss)],
                  l.firings_lost);
        ASSERT_TRUE(c.results[i].found) << c.results[i].reason;
        EXPECT_LT(CornerShift(c.results[i], clean.results[i]), 0.01) << i;
        EXPECT_TRUE(c.contexts[i].result->valid) << c.contexts[i].result->reason;
    }
    EXPECT_GT(dropped_in_first, 0U);
}

TEST_F(ScanEngineTest, AHoleWiderThanTheLimitMakesThatCycleNotFoundWithItsFigures) {
    int packets = 0;
    const Collected c = Feed(*traffic_, [&](const Event& e, ScanEngine&) {
        // 300 packets (0.28 s, 5.6 deg at 20 deg/s) lost mid-sweep, silently.
        return e.is_packet && ++packets >= 2000 && packets < 2300;
    });
    ASSERT_EQ(c.results.size(), 2U);
    const ScanLoss& l = c.contexts[0].loss;
    EXPECT_FALSE(l.evaluated);
    EXPECT_NEAR(l.largest_hole.deg, 20.0 * (300 * 50 + 1) / 53828.0, 0.05);
    EXPECT_EQ(l.largest_hole.cause, LossCause::kPacketLoss);
    EXPECT_NE(l.reason.find("hole"), std::string::npos) << l.reason;
    EXPECT_FALSE(c.results[0].found);
    EXPECT_NE(c.results[0].reason.find("not evaluated"), std::string::npos) << c.results[0].reason;
    ASSERT_TRUE(c.contexts[0].result.has_value());
    EXPECT_FALSE(c.contexts[0].result->valid);
    EXPECT_NE(c.contexts[0].result->reason.find("hole"), std::string::npos);
    // The next sweep is whole again, and the track's answer valid.
    ExpectCornersOf(c.results[1], BoxScene{}, 0.15);
    EXPECT_TRUE(c.contexts[1].loss.evaluated);
}

TEST_F(ScanEngineTest, ALossLongerThanTheStampsJumpThresholdIsStillCounted) {
    // 1,300 packets (1.21 s): the stamps' step passes for a clock jump (> 1 s), not a count.
    // The hole still says how many firings should have come.
    int packets = 0;
    const Collected c = Feed(*traffic_, [&](const Event& e, ScanEngine&) {
        return e.is_packet && ++packets >= 1500 && packets < 2800;
    });
    ASSERT_GE(c.results.size(), 1U);
    const ScanLoss& l = c.contexts[0].loss;
    EXPECT_FALSE(l.evaluated);
    EXPECT_NEAR(static_cast<double>(l.firings_lost), 1300.0 * 50.0, 2.0);
    EXPECT_NEAR(l.largest_hole.s, (1300 * 50 + 1) / 53828.0, 1e-4);
    EXPECT_GT(l.fraction, 0.25);
}

TEST_F(ScanEngineTest, MissingPtSamplesAreLostFiringsAndAWideHoleIsNotEvaluated) {
    const Collected c = Feed(*traffic_, [&](const Event& e, ScanEngine&) {
        // 0.5 s without PT samples in the middle of the first sweep.
        return !e.is_packet && e.t_ns > 7'000'000'000 && e.t_ns < 7'500'000'000;
    });
    ASSERT_GE(c.results.size(), 1U);
    const ScanLoss& l = c.contexts[0].loss;
    EXPECT_FALSE(l.evaluated);
    EXPECT_GT(l.lost_by_cause[static_cast<std::size_t>(LossCause::kNoPtAngle)], 10000U);
    EXPECT_EQ(l.largest_hole.cause, LossCause::kNoPtAngle);
    EXPECT_GT(l.largest_hole.deg, 5.0);
    EXPECT_FALSE(c.results[0].found);
}

TEST_F(ScanEngineTest, DataEndingMidScanFlushesAnIncompleteCycle) {
    std::vector<Event> cut(traffic_->begin(),
                           traffic_->begin() + static_cast<std::ptrdiff_t>(traffic_->size() / 3));
    const Collected c = Feed(cut);
    ASSERT_EQ(c.results.size(), 1U);
    EXPECT_FALSE(c.contexts[0].complete);
    EXPECT_NE(c.contexts[0].incomplete_reason.find("ended"), std::string::npos);
}

// world.platform.source modbus: the platform position read with the PT's polls gives corners_w,
// a move during a scan makes that cycle not found, a stale position leaves corners_w null.
Collected FeedWithPlatform(const std::vector<Event>& ev,
                           const std::function<std::optional<Eigen::Vector3d>(int64_t)>& at) {
    ScanEngineConfig cfg = Config();
    cfg.platform_modbus = PlatformTrackConfig{};  // max age 1 s, max motion 0.05 m
    cfg.platform_source = "modbus";
    // With each PT sample, the platform position read in the same poll.
    return Feed(
        ev,
        [&](const Event& e, ScanEngine& engine) {
            if (!e.is_packet) {
                if (const std::optional<Eigen::Vector3d> p = at(e.t_ns)) {
                    engine.OnPlatformSample(e.t_ns, *p);
                }
            }
            return false;
        },
        cfg);
}

TEST_F(ScanEngineTest, ModbusPlatformPositionMovesCornersWAndAMoveDuringAScanIsNotFound) {
    // Sweeps 5.5–9.5 s and 10–14 s. Still at (20, −5, 1.5) until 11.5 s, then 0.3 m along x at
    // 0.3 m/s: inside the second sweep.
    const Collected c = FeedWithPlatform(*traffic_, [](int64_t t) {
        const double s = static_cast<double>(t) * 1e-9;
        const double x = 20.0 + 0.3 * std::clamp(s - 11.5, 0.0, 1.0);
        return std::optional<Eigen::Vector3d>(Eigen::Vector3d(x, -5.0, 1.5));
    });
    ASSERT_EQ(c.results.size(), 2U);
    ExpectCornersOf(c.results[0], BoxScene{}, 0.15);
    ASSERT_TRUE(c.contexts[0].platform);
    EXPECT_TRUE(c.contexts[0].platform->known);
    EXPECT_EQ(c.contexts[0].T_W_P.t_WP_m, Eigen::Vector3d(20.0, -5.0, 1.5));
    const nlohmann::json j = CycleToJson(c.results[0], c.contexts[0]);
    for (std::size_t k = 0; k < 4; ++k) {
        EXPECT_NEAR(j["corners_w"][k][0].get<double>(), c.results[0].corners[k].p_m.x() + 20.0,
                    1e-9);
        EXPECT_NEAR(j["corners_w"][k][1].get<double>(), c.results[0].corners[k].p_m.y() - 5.0,
                    1e-9);
    }
    EXPECT_EQ(j["platform"]["source"], "modbus");
    EXPECT_EQ(j["platform"]["known"], true);
    // The second scan saw the platform travel 0.3 m (more than 0.05 m): not found, and why.
    EXPECT_FALSE(c.contexts[1].complete);
    EXPECT_NE(c.contexts[1].incomplete_reason.find("platform moved 0.3"), std::string::npos)
        << c.contexts[1].incomplete_reason;
    const nlohmann::json j1 = CycleToJson(c.results[1], c.contexts[1]);
    EXPECT_EQ(j1["found"], false);
    EXPECT_NEAR(j1["platform"]["motion_m"].get<double>(), 0.3, 1e-9);
}

TEST_F(ScanEngineTest, StaleModbusPlatformPositionLeavesCornersWNull) {
    // Readings stop at 6 s; the first scan ends at 9.5 s, 3.5 s later (max age 1 s).
    const Collected c = FeedWithPlatform(*traffic_, [](int64_t t) {
        return t < 6'000'000'000 ? std::optional<Eigen::Vector3d>(Eigen::Vector3d(3, 4, 0))
                                 : std::nullopt;
    });
    ASSERT_EQ(c.results.size(), 2U);
    for (std::size_t i = 0; i < 2; ++i) {
        ExpectCornersOf(c.results[i], BoxScene{}, 0.15);  // the hatch in P is still right
        const nlohmann::json j = CycleToJson(c.results[i], c.contexts[i]);
        EXPECT_EQ(j["found"], true);
        EXPECT_TRUE(j["corners_p"].is_array());
        EXPECT_TRUE(j["corners_w"].is_null());
        EXPECT_TRUE(j["corners_safe_w"].is_null());
        EXPECT_EQ(j["platform"]["known"], false);
        EXPECT_NE(j["platform"]["reason"].get<std::string>().find("s old"), std::string::npos)
            << j["platform"].dump();
    }
}

TEST(ScanEngine, NoDataNoCycles) {
    Collected out;
    ScanEngine engine(Config(),
                      [&](const CycleResult& r, const CycleContext&) { out.results.push_back(r); });
    engine.OnTick(1'000'000'000);
    engine.Flush();
    EXPECT_TRUE(out.results.empty());
    // Garbage is rejected by the decoder and counted, never a crash.
    const std::vector<uint8_t> junk(100, 0xAB);
    engine.OnPacket(junk, 1);
    EXPECT_EQ(engine.status().packets, 0U);
}

// The first cycle has no track and searches everything; the second searches near the
// walls the first one's track predicts, and finds the same corners bit for bit as the full
// search does with hatch.track_window off (nothing spurious in the box scene).
TEST_F(ScanEngineTest, TheSecondCycleSearchesNearTheTrackAndFindsTheSameHatch) {
    ScanEngineConfig cfg = Config();
    // A track one cycle old is not confident (σ of a single cycle's walls); two sweeps are all
    // this scene has, so any confidence will do here.
    cfg.hatch.track_window.min_confidence = 0.0;
    const Collected on = Feed(*traffic_, {}, cfg);
    cfg.hatch.track_window.enabled = false;
    const Collected off = Feed(*traffic_, {}, cfg);
    ASSERT_EQ(on.results.size(), 2U);
    ASSERT_EQ(off.results.size(), 2U);
    EXPECT_EQ(on.contexts[0].hough_window, HoughWindowUse::kFull);
    EXPECT_EQ(on.contexts[1].hough_window, HoughWindowUse::kTrack)
        << on.contexts[1].hough_window_fallback;
    EXPECT_EQ(off.contexts[1].hough_window, HoughWindowUse::kFull);
    EXPECT_EQ(on.hough_window, (std::array<uint64_t, 3>{1, 1, 0}));
    EXPECT_EQ(off.hough_window, (std::array<uint64_t, 3>{2, 0, 0}));
    ExpectCornersOf(on.results[1], BoxScene{}, 0.15);
    for (std::size_t k = 0; k < 4; ++k) {
        EXPECT_EQ(on.results[1].corners[k].p_m, off.results[1].corners[k].p_m) << k;
    }
    EXPECT_LE(on.results[1].candidates.size(), off.results[1].candidates.size());
}

// The exactly-full-hatch fit with the size from the drawings, run beside every cycle
// for evaluation: reported with "used" false, its walls all seen on this scene (no cargo over a
// wall), its corners those of the scene; the cycle and the track are those of a run without it.
TEST_F(ScanEngineTest, TheFullHatchFitBesideEveryCycleIsReportedNotUsed) {
    const BoxScene scene;
    ScanEngineConfig cfg = Config();
    cfg.hatch.known_length_x_m = scene.x1 - scene.x0;
    cfg.hatch.known_width_y_m = scene.y1 - scene.y0;
    cfg.hatch.full_hatch_every_cycle = true;
    const Collected with = Feed(*traffic_, {}, cfg);
    const Collected without = Feed(*traffic_);
    ASSERT_EQ(with.results.size(), 2U);
    ASSERT_EQ(without.results.size(), 2U);
    for (std::size_t i = 0; i < 2; ++i) {
        const CycleContext& c = with.contexts[i];
        ASSERT_TRUE(c.full_hatch.has_value()) << i;
        EXPECT_FALSE(c.full_hatch_used);
        ASSERT_TRUE(c.full_hatch->found) << c.full_hatch->reason;
        EXPECT_EQ(c.full_hatch->walls_observed, 4U);
        for (const Corner& k : c.full_hatch->corners) {
            const double x = k.a == Side::kXMin ? scene.x0 : scene.x1;
            const double y = k.b == Side::kYMin ? scene.y0 : scene.y1;
            EXPECT_LT((k.p_m - Eigen::Vector2d(x, y)).norm(), 0.15);
        }
        EXPECT_FALSE(without.contexts[i].full_hatch.has_value());
        ASSERT_TRUE(c.tracked && without.contexts[i].tracked);
        EXPECT_EQ(c.tracked->centre_m, without.contexts[i].tracked->centre_m);
        EXPECT_EQ(CycleToJson(with.results[i], c)["full_hatch"]["used"], false);
    }
}

// The engine's M8 chain is m8::DecodeStream with the config's decoder, loss and clock settings,
// the chain `hatchd decode` runs: fed the same packets (five lost in a row, one garbled), the
// two count the same, and the loss is what was dropped.
TEST_F(ScanEngineTest, TheEngineRunsTheM8ChainThatDecodeRuns) {
    ScanEngineConfig cfg = Config();
    cfg.clock.block_packets = 50;  // not the defaults: the chain must get these
    cfg.loss.gap_factor = 1.8;
    const m8::StreamConfig sc = cfg.Stream();
    EXPECT_EQ(sc.clock.block_packets, 50);
    EXPECT_EQ(sc.loss.gap_factor, 1.8);
    EXPECT_EQ(sc.decoder.return_selection, cfg.decoder.return_selection);
    m8::DecodeStream chain(sc);
    ScanEngine engine(cfg, [](const CycleResult&, const CycleContext&) {});
    uint64_t chain_packets = 0;
    const auto feed = [&](std::span<const uint8_t> bytes, int64_t t) {
        engine.OnPacket(bytes, t);
        chain.FeedPacket(bytes, t, [&](const m8::DecodedPacket&) { ++chain_packets; });
    };
    const std::vector<uint8_t> junk(m8::kType00Bytes, 0xAB);
    std::size_t packet = 0;
    for (const Event& e : *traffic_) {
        if (!e.is_packet || (++packet >= 1000 && packet < 1005)) {
            continue;  // PT samples are not the chain's; packets 1000-1004 are lost
        }
        if (packet == 2000) {
            feed(junk, e.t_ns);
        }
        feed(e.bytes, e.t_ns);
    }
    const ScanEngineStatus& st = engine.status();
    const m8::StreamStats cs = chain.stats();
    EXPECT_EQ(st.loss.missing_packets, 5U);
    EXPECT_EQ(st.loss.gaps, 1U);
    EXPECT_EQ(cs.loss.missing_packets, st.loss.missing_packets);
    EXPECT_EQ(cs.loss.gaps, st.loss.gaps);
    EXPECT_EQ(cs.loss.packets, st.loss.packets);
    EXPECT_EQ(st.packets, chain_packets);
    EXPECT_EQ(cs.decode.by_reason, st.decode_rejects.by_reason);
    EXPECT_EQ(cs.decode.TotalRejected(), 1U);
    EXPECT_EQ(cs.clock.samples, st.clock.samples);
    EXPECT_EQ(cs.clock.offset_ns, st.clock.offset_ns);
    EXPECT_EQ(cs.clock.drift_ppm, st.clock.drift_ppm);
}

}  // namespace
}  // namespace hatch::daemon
