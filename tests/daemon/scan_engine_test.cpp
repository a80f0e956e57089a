// The shared data path on a scene with known truth: M8 packets from a small ray caster (a box
// hatch: four inner walls, a cargo floor, the deck around it) and PT samples of a tilt sweep,
// fed to the engine in time order as live and replay would.
#include "scan_engine.hpp"

#include "hatch/m8/encoder.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <vector>

namespace hatch::daemon {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

struct BoxScene {
    double x0 = -6.1, x1 = 5.9, y0 = -3.8, y1 = 4.2;  // inner top edge of the walls, P frame
    double top = 8.0;     // depth of the top edge (and of the deck around it)
    double floor = 10.5;  // cargo depth inside

    // Nearest hit along o + t·d (d unit), 0 when nothing within 100 m.
    double Cast(const Eigen::Vector3d& o, const Eigen::Vector3d& d) const {
        double best = 1e9;
        auto consider = [&](double t, const Eigen::Vector3d& p, bool ok) {
            if (ok && t > 1e-6 && t < best) {
                best = t;
            }
            (void)p;
        };
        if (d.z() > 1e-9) {
            const double tf = (floor - o.z()) / d.z();
            const Eigen::Vector3d pf = o + tf * d;
            consider(tf, pf, pf.x() > x0 && pf.x() < x1 && pf.y() > y0 && pf.y() < y1);
            const double tt = (top - o.z()) / d.z();
            const Eigen::Vector3d pt = o + tt * d;
            consider(tt, pt, !(pt.x() > x0 && pt.x() < x1 && pt.y() > y0 && pt.y() < y1));
        }
        for (double xw : {x0, x1}) {
            if (std::abs(d.x()) > 1e-9) {
                const double t = (xw - o.x()) / d.x();
                const Eigen::Vector3d p = o + t * d;
                consider(t, p, p.y() >= y0 && p.y() <= y1 && p.z() >= top && p.z() <= floor);
            }
        }
        for (double yw : {y0, y1}) {
            if (std::abs(d.y()) > 1e-9) {
                const double t = (yw - o.y()) / d.y();
                const Eigen::Vector3d p = o + t * d;
                consider(t, p, p.x() >= x0 && p.x() <= x1 && p.z() >= top && p.z() <= floor);
            }
        }
        return best < 100.0 ? best : 0.0;
    }
};

struct Event {
    int64_t t_ns;
    bool is_packet;
    std::vector<uint8_t> bytes;
    pt::PtSample sample;
};

ScanEngineConfig Config() {
    ScanEngineConfig c;
    c.hatch.geofence = {-10, 10, -8, 8, 5, 13};
    c.mount = PtMount::FromXyzRpy({0, 0, 0}, {0, 90, 0});
    c.track.pan_wrap = false;
    c.segmenter.min_sweep_deg = 20.0;
    return c;
}

// Tilt legs: still, sweep −40° → +40° at 20 deg/s, still, back, still. Sensor clock = host
// clock + 1000 s; packets arrive 1 ms after their stamp; PT samples at 50 Hz, exact.
std::vector<Event> MakeTraffic(const BoxScene& scene, double sweep_deg_s = 20.0) {
    const ScanEngineConfig cfg = Config();
    std::vector<Event> ev;
    const int64_t t0 = 5'000'000'000;
    const double still = 0.5, sweep = 80.0 / sweep_deg_s;
    const double total = 3 * still + 2 * sweep;
    auto tilt_at = [&](double s) {
        if (s < still)
            return -40.0;
        if (s < still + sweep)
            return -40.0 + sweep_deg_s * (s - still);
        if (s < 2 * still + sweep)
            return 40.0;
        if (s < 2 * still + 2 * sweep)
            return 40.0 - sweep_deg_s * (s - 2 * still - sweep);
        return -40.0;
    };
    for (int64_t t = t0; t < t0 + static_cast<int64_t>(total * 1e9); t += 20'000'000) {
        Event e{t, false, {}, {}};
        e.sample.t_ns = t;
        e.sample.tilt_rad = tilt_at(static_cast<double>(t - t0) * 1e-9) * kDeg;
        ev.push_back(e);
    }
    const double period_ns = 1e9 / m8::kFiringRateHz;
    const auto firings = static_cast<int64_t>(total * m8::kFiringRateHz) / 50 * 50;
    m8::PacketSpec spec;
    for (int64_t k = 0; k < firings; ++k) {
        const double t_s = static_cast<double>(k) * period_ns * 1e-9;
        const TransformPL T = TransformPL::At(cfg.mount, 0.0, tilt_at(t_s) * kDeg);
        const auto pos = static_cast<uint16_t>(
            static_cast<int64_t>(t_s * 10.0 * m8::kEncoderCounts) % m8::kEncoderCounts);
        const double h = 2 * std::numbers::pi * ((pos + 5200) % 10400) / 10400.0 - std::numbers::pi;
        m8::FiringSpec& f = spec.firings[static_cast<std::size_t>(k % 50)];
        f.position = pos;
        for (std::size_t l = 0; l < m8::kLasers; ++l) {
            const double v = m8::kDefaultVerticalAnglesRad[l];
            const Eigen::Vector3d dir_L(std::cos(v) * std::cos(h), std::cos(v) * std::sin(h),
                                        std::sin(v));
            const Eigen::Vector3d dir_P = T.R_PL().cast<double>() * dir_L;
            const double d = scene.Cast(T.t_PL().cast<double>(), dir_P);
            const auto raw = static_cast<uint32_t>(std::lround(d / 1e-5));
            for (std::size_t r = 0; r < 3; ++r) {
                f.distance_raw[r][l] = raw;
                f.intensity[r][l] = 100;
            }
        }
        if (k % 50 == 49) {
            const auto stamp_ns = t0 + static_cast<int64_t>(static_cast<double>(k) * period_ns);
            const int64_t sensor_ns = stamp_ns + 1000'000'000'000;
            spec.stamp_seconds = static_cast<uint32_t>(sensor_ns / 1'000'000'000);
            spec.stamp_nanoseconds = static_cast<uint32_t>(sensor_ns % 1'000'000'000);
            Event e{stamp_ns + 1'000'000, true, std::vector<uint8_t>(6632), {}};
            EXPECT_EQ(m8::EncodePacket(spec, e.bytes), 6632U);
            ev.push_back(std::move(e));
        }
    }
    std::stable_sort(ev.begin(), ev.end(),
                     [](const Event& a, const Event& b) { return a.t_ns < b.t_ns; });
    return ev;
}

struct Collected {
    std::vector<CycleResult> results;
    std::vector<CycleContext> contexts;
};

Collected Feed(const std::vector<Event>& ev,
               const std::function<bool(const Event&, ScanEngine&)>& intercept = {}) {
    Collected out;
    ScanEngine engine(Config(), [&](const CycleResult& r, const CycleContext& c) {
        out.results.push_back(r);
        out.contexts.push_back(c);
    });
    for (const Event& e : ev) {
        if (intercept && intercept(e, engine)) {
            continue;
        }
        if (e.is_packet) {
            engine.OnPacket(e.bytes, e.t_ns);
        } else {
            engine.OnPtSample(e.sample);
        }
        engine.OnTick(e.t_ns);
    }
    engine.Flush();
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

TEST_F(ScanEngineTest, AStreamGapMakesThatCycleNotFoundAndTheNextOneIsGood) {
    int packets = 0;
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
    EXPECT_FALSE(c.contexts[0].complete);
    EXPECT_NE(c.contexts[0].incomplete_reason.find("gap"), std::string::npos)
        << c.contexts[0].incomplete_reason;
    EXPECT_TRUE(c.contexts[1].complete);
    ExpectCornersOf(c.results[1], BoxScene{}, 0.15);
}

TEST_F(ScanEngineTest, MissingPtSamplesMakeTheCycleIncomplete) {
    const Collected c = Feed(*traffic_, [&](const Event& e, ScanEngine&) {
        // 0.5 s without PT samples in the middle of the first sweep.
        return !e.is_packet && e.t_ns > 7'000'000'000 && e.t_ns < 7'500'000'000;
    });
    ASSERT_GE(c.results.size(), 1U);
    EXPECT_FALSE(c.contexts[0].complete);
    EXPECT_NE(c.contexts[0].incomplete_reason.find("PT"), std::string::npos)
        << c.contexts[0].incomplete_reason;
}

TEST_F(ScanEngineTest, DataEndingMidScanFlushesAnIncompleteCycle) {
    std::vector<Event> cut(traffic_->begin(),
                           traffic_->begin() + static_cast<std::ptrdiff_t>(traffic_->size() / 3));
    const Collected c = Feed(cut);
    ASSERT_EQ(c.results.size(), 1U);
    EXPECT_FALSE(c.contexts[0].complete);
    EXPECT_NE(c.contexts[0].incomplete_reason.find("ended"), std::string::npos);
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

}  // namespace
}  // namespace hatch::daemon
