// Traffic with known truth for the daemon tests: M8 packets from a small ray caster (a box
// hatch: four inner walls, a cargo floor, the deck around it) and PT samples of a tilt sweep.
#pragma once

#include "hatch/m8/encoder.hpp"
#include "scan_engine.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <numbers>
#include <vector>

namespace hatch::daemon::test {

constexpr double kDeg = std::numbers::pi / 180.0;

struct BoxScene {
    double x0 = -6.1, x1 = 5.9, y0 = -3.8, y1 = 4.2;  // inner top edge of the walls, P frame
    double top = 8.0;     // depth of the top edge (and of the deck around it)
    double floor = 10.5;  // cargo depth inside

    // Nearest hit along o + t·d (d unit), 0 when nothing within 100 m.
    double Cast(const Eigen::Vector3d& o, const Eigen::Vector3d& d) const {
        double best = 1e9;
        auto consider = [&](double t, bool ok) {
            if (ok && t > 1e-6 && t < best) {
                best = t;
            }
        };
        if (d.z() > 1e-9) {
            const double tf = (floor - o.z()) / d.z();
            const Eigen::Vector3d pf = o + tf * d;
            consider(tf, pf.x() > x0 && pf.x() < x1 && pf.y() > y0 && pf.y() < y1);
            const double tt = (top - o.z()) / d.z();
            const Eigen::Vector3d pt = o + tt * d;
            consider(tt, !(pt.x() > x0 && pt.x() < x1 && pt.y() > y0 && pt.y() < y1));
        }
        for (double xw : {x0, x1}) {
            if (std::abs(d.x()) > 1e-9) {
                const double t = (xw - o.x()) / d.x();
                const Eigen::Vector3d p = o + t * d;
                consider(t, p.y() >= y0 && p.y() <= y1 && p.z() >= top && p.z() <= floor);
            }
        }
        for (double yw : {y0, y1}) {
            if (std::abs(d.y()) > 1e-9) {
                const double t = (yw - o.y()) / d.y();
                const Eigen::Vector3d p = o + t * d;
                consider(t, p.x() >= x0 && p.x() <= x1 && p.z() >= top && p.z() <= floor);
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

inline ScanEngineConfig Config() {
    ScanEngineConfig c;
    c.hatch.geofence = {-10, 10, -8, 8, 5, 13};
    c.mount = PtMount::FromXyzRpy({0, 0, 0}, {0, 90, 0});
    c.track.pan_wrap = false;
    c.segmenter.min_sweep_deg = 20.0;
    return c;
}

// Tilt legs: still, sweep −40° → +40° at 20 deg/s, still, back, still. Sensor clock = host
// clock + 1000 s; packets arrive 1 ms after their stamp; PT samples at 50 Hz, exact.
inline std::vector<Event> MakeTraffic(const BoxScene& scene, double sweep_deg_s = 20.0) {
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

// The traffic into an engine in time order, as live and replay feed it (a tick after each
// event), then the end of the data. `intercept` may take an event over (true: not fed).
inline void FeedAll(ScanEngine& engine,
                    const std::vector<Event>& ev,
                    const std::function<bool(const Event&, ScanEngine&)>& intercept = {}) {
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
}

}  // namespace hatch::daemon::test
