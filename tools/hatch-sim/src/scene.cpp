// Scene validation: every range and cross-field rule in one place, so a scene built in code (tests,
// benchmarks) is held to the same rules as one read from YAML.
#include <algorithm>
#include <cmath>
#include <sstream>
#include <string>

#include "hatch/sim/scene.hpp"
#include "hatch/sim/world.hpp"
#include "scene_error.hpp"

namespace hatch::sim {

namespace {

std::string Num(double v) {
    std::ostringstream s;
    s << v;
    return s.str();
}

void Range(const std::string& field, double v, double lo, double hi) {
    if (!std::isfinite(v) || v < lo || v > hi) {
        throw SceneFieldError(field,
                              "must be in [" + Num(lo) + ", " + Num(hi) + "], got " + Num(v));
    }
}

void Above(const std::string& field, double v, double lo, double hi) {
    if (!std::isfinite(v) || v <= lo || v > hi) {
        throw SceneFieldError(field,
                              "must be in (" + Num(lo) + ", " + Num(hi) + "], got " + Num(v));
    }
}

void Require(bool ok, const std::string& field, const std::string& why) {
    if (!ok) {
        throw SceneFieldError(field, why);
    }
}

void ValidateHatch(const Scene& s) {
    const HatchConfig& h = s.hatch;
    Above("hatch.length_m", h.length_m, 0.5, 200.0);
    Above("hatch.width_m", h.width_m, 0.5, 200.0);
    Range("hatch.centre_xy_m", h.centre_xy_m.x(), -100.0, 100.0);
    Range("hatch.centre_xy_m", h.centre_xy_m.y(), -100.0, 100.0);
    Range("hatch.yaw_deg", h.yaw_deg, -5.0, 5.0);
    Above("hatch.depth_m", h.depth_m, 0.5, 200.0);
    Above("hatch.wall_thickness_m", h.wall_thickness_m, 0.001, 5.0);
    Above("hatch.wall_depth_m", h.wall_depth_m, 0.0, 200.0);
    Above("hatch.floor_depth_m", h.floor_depth_m, h.depth_m, 400.0);
    Range("hatch.deck_depth_m", h.deck_depth_m, h.depth_m, 400.0);

    const SurroundConfig& o = s.surround;
    Above("surround.depth_m", o.depth_m, 0.5, 400.0);
    Range("surround.gap_m", o.gap_m, 0.0, 100.0);
    Range("surround.depth_slope_xy[0]", o.depth_slope_xy.x(), -0.05, 0.05);
    Range("surround.depth_slope_xy[1]", o.depth_slope_xy.y(), -0.05, 0.05);
    // §4.1 allows h_o above or below h_e, but an outer surface that adjoins the coaming and lies
    // above its top would bury the edge the crane must clear.
    Require(o.gap_m > 0.0 || o.depth_m >= h.depth_m, "surround.gap_m",
            "must be > 0 when surround.depth_m is shallower than hatch.depth_m");
    // The plates must reach what they stand on, or rays would pass through a slot under them.
    const double base_m = o.gap_m > 0.0 ? h.deck_depth_m : o.depth_m;
    Require(
        h.depth_m + h.wall_depth_m >= base_m, "hatch.wall_depth_m",
        "must reach down to the deck (or the outer surface when surround.gap_m is 0): need >= " +
            Num(base_m - h.depth_m));
}

void ValidateCargo(const Scene& s) {
    const CargoConfig& c = s.cargo;
    Range("cargo.cell_m", c.cell_m, 0.01, 2.0);
    Above("cargo.level_depth_m", c.level_depth_m, 0.5, 400.0);
    const double nodes = (std::ceil(s.hatch.length_m / c.cell_m) + 1.0) *
                         (std::ceil(s.hatch.width_m / c.cell_m) + 1.0);
    Require(nodes <= static_cast<double>(HeightField::kMaxNodes), "cargo.cell_m",
            "too fine for the hatch: " + Num(nodes) + " height-field nodes");
    for (std::size_t i = 0; i < c.piles.size(); ++i) {
        const std::string p = "cargo.piles[" + std::to_string(i) + "].";
        Range(p + "centre_xy_m", c.piles[i].centre_xy_m.x(), -200.0, 200.0);
        Range(p + "centre_xy_m", c.piles[i].centre_xy_m.y(), -200.0, 200.0);
        Above(p + "peak_depth_m", c.piles[i].peak_depth_m, 0.5, 400.0);
        Above(p + "repose_deg", c.piles[i].repose_deg, 0.0, 80.0);
    }
    for (std::size_t i = 0; i < c.craters.size(); ++i) {
        const std::string p = "cargo.craters[" + std::to_string(i) + "].";
        Range(p + "centre_xy_m", c.craters[i].centre_xy_m.x(), -200.0, 200.0);
        Range(p + "centre_xy_m", c.craters[i].centre_xy_m.y(), -200.0, 200.0);
        Above(p + "radius_m", c.craters[i].radius_m, 0.0, 100.0);
        Range(p + "depth_m", c.craters[i].depth_m, 0.0, 100.0);
    }
    Require(c.piles.size() <= 1000 && c.craters.size() <= 1000, "cargo",
            "at most 1000 piles and 1000 craters");
}

void ValidateSensor(const Scene& s) {
    const SensorConfig& m = s.sensor;
    for (double v : m.vertical_angles_deg) {
        Range("sensor.vertical_angles_deg", v, -90.0, 90.0);
    }
    Range("sensor.firing_rate_hz", m.firing_rate_hz, 1000.0, 200000.0);
    Range("sensor.spin_rate_hz", m.spin_rate_hz, 1.0, 30.0);
    Range("sensor.start_position", m.start_position, 0, kEncoderCounts - 1);
    Require(m.packet_type == 0x00 || m.packet_type == 0x04, "sensor.packet_type",
            "must be 0 (0x00, 3 returns) or 4 (0x04, one return)");
    Range("sensor.body_version", m.body_version, 0, 65535);
    Range("sensor.return_id", m.return_id, 0, 2);
    Range("sensor.range_noise_m", m.range_noise_m, 0.0, 1.0);
    Range("sensor.dropout_probability", m.dropout_probability, 0.0, 1.0);
    Range("sensor.dust_probability", m.dust_probability, 0.0, 1.0);
    Above("sensor.dust_range_m", m.dust_range_m.x(), 0.0, 1000.0);
    Range("sensor.dust_range_m", m.dust_range_m.y(), m.dust_range_m.x(), 1000.0);
    Range("sensor.dust_intensity", m.dust_intensity, 0, 255);
    Range("sensor.min_range_m", m.min_range_m, 0.0, 100.0);
    Above("sensor.max_range_m", m.max_range_m, m.min_range_m, 1000.0);
    Range("sensor.uptime_at_start_s", m.uptime_at_start_s, 0.0, 1e9);
    Range("sensor.drift_ppm", m.drift_ppm, -1000.0, 1000.0);
}

void ValidatePt(const Scene& s) {
    const PtConfig& p = s.pt;
    for (int k = 0; k < 3; ++k) {
        Range("pt.mount.xyz_m", p.mount_xyz_m[k], -5.0, 5.0);
        Range("pt.mount.rpy_deg", p.mount_rpy_deg[k], -360.0, 360.0);
        Range("pt.tilt_axis_offset_m", p.tilt_axis_offset_m[k], -5.0, 5.0);
    }
    if (p.pattern == ScanPattern::kSwipe) {
        Range("pt.sweep_from_deg", p.sweep_from_deg, -90.0, 90.0);
        Range("pt.sweep_to_deg", p.sweep_to_deg, -90.0, 90.0);
        Range("pt.fixed_deg", p.fixed_deg, -360.0, 360.0);
    } else {
        Range("pt.sweep_from_deg", p.sweep_from_deg, -360.0, 360.0);
        Range("pt.sweep_to_deg", p.sweep_to_deg, p.sweep_from_deg - 360.0,
              p.sweep_from_deg + 360.0);
        Range("pt.fixed_deg", p.fixed_deg, -90.0, 90.0);
    }
    Require(p.sweep_to_deg != p.sweep_from_deg, "pt.sweep_to_deg",
            "must differ from sweep_from_deg");
    Above("pt.speed_deg_s", p.speed_deg_s, 0.0, 180.0);
    Above("pt.return_speed_deg_s", p.return_speed_deg_s, 0.0, 360.0);
    Range("pt.accel_deg_s2", p.accel_deg_s2, 0.0, 10000.0);
    Range("pt.poll_rate_hz", p.poll_rate_hz, 1.0, 1000.0);
    Range("pt.latency_s", p.latency_s, 0.0, 1.0);
    // The poller has one request outstanding at a time: a reply must come before the next poll.
    const double poll_period_ms = 1e3 / p.poll_rate_hz;
    Range("pt.reply_delay_ms", p.reply_delay_ms.x(), 0.0, 100.0);
    Range("pt.reply_delay_ms", p.reply_delay_ms.y(), p.reply_delay_ms.x(), 100.0);
    Require(p.reply_delay_ms.y() < poll_period_ms, "pt.reply_delay_ms",
            "must stay below the poll period (" + Num(poll_period_ms) + " ms at pt.poll_rate_hz)");

    // The sensor must stay above every surface in every pose, or rays would start inside steel.
    const double reach_m = p.mount_xyz_m.norm() + p.tilt_axis_offset_m.norm();
    double shallowest_m = std::min({s.hatch.depth_m, s.surround.depth_m, s.cargo.level_depth_m});
    for (const PileConfig& pile : s.cargo.piles) {
        shallowest_m = std::min(shallowest_m, pile.peak_depth_m);
    }
    Require(shallowest_m > reach_m + 0.1, "pt.mount.xyz_m",
            "puts the sensor within 0.1 m of the shallowest surface (" + Num(shallowest_m) + " m)");
}

void ValidateCaptureAndConfig(const Scene& s) {
    // Half the data lost is already far beyond anything a capture should be evaluated on.
    const CaptureLossConfig& c = s.capture;
    Range("capture.tcp_segment_loss_probability", c.tcp_segment_loss_probability, 0.0, 0.5);
    Range("capture.udp_datagram_loss_probability", c.udp_datagram_loss_probability, 0.0, 0.5);
    Range("capture.ip_fragment_loss_probability", c.ip_fragment_loss_probability, 0.0, 0.5);
    const ConfigErrorConfig& e = s.config_error;
    Range("config_error.pt_latency_ms", e.pt_latency_ms, -1000.0, 1000.0);
    // hatchd's latency is the age of a reading: it cannot be negative.
    Require(s.pt.latency_s * 1e3 + e.pt_latency_ms >= 0.0, "config_error.pt_latency_ms",
            "makes the configured latency negative (pt.latency_s is " + Num(s.pt.latency_s * 1e3) +
                " ms)");
    for (int k = 0; k < 3; ++k) {
        Range("config_error.mount_rpy_deg", e.mount_rpy_deg[k], -10.0, 10.0);
    }
}

void ValidateCycles(const Scene& s) {
    const CyclesConfig& c = s.cycles;
    Range("cycles.count", c.count, 1, 100000);
    Range("cycles.lead_in_s", c.lead_in_s, 0.0, 3600.0);
    Range("cycles.lead_out_s", c.lead_out_s, 0.0, 3600.0);
    const double sweep_s = SweepDurationS(s.pt);
    const double back_s = ReturnDurationS(s.pt);
    Range("cycles.period_s", c.period_s, sweep_s + back_s, 86400.0);
    const double total_s = c.lead_in_s + c.period_s * (c.count - 1) + sweep_s + c.lead_out_s;
    Require(total_s <= 7.0 * 86400.0, "cycles.count", "makes the run longer than 7 days");
    const GrabConfig& g = c.grab;
    if (g.enabled) {
        for (int k = 0; k < 3; ++k) {
            Above("cycles.grab.size_m", g.size_m[k], 0.0, 50.0);
        }
        Range("cycles.grab.centre_xy_m", g.centre_xy_m.x(), -100.0, 100.0);
        Range("cycles.grab.centre_xy_m", g.centre_xy_m.y(), -100.0, 100.0);
        const double reach_m = s.pt.mount_xyz_m.norm() + s.pt.tilt_axis_offset_m.norm();
        Range("cycles.grab.bottom_depth_m", g.bottom_depth_m, g.size_m.z() + reach_m + 0.1, 400.0);
        Range("cycles.grab.visible_from_s", g.visible_from_s, -c.period_s, c.period_s);
        Range("cycles.grab.visible_to_s", g.visible_to_s, g.visible_from_s, c.period_s);
    }
    Range("cycles.motion.step_at_cycle", c.motion.step_at_cycle, -1, c.count);
    for (int k = 0; k < 2; ++k) {
        Range("cycles.motion.step_xy_m", c.motion.step_xy_m[k], -50.0, 50.0);
        Range("cycles.motion.drift_xy_m_per_cycle", c.motion.drift_xy_m_per_cycle[k], -5.0, 5.0);
    }
}

}  // namespace

double MoveDurationS(double distance_deg, double speed_deg_s, double accel_deg_s2) {
    if (!(accel_deg_s2 > 0.0)) {
        return distance_deg / speed_deg_s;
    }
    const double ramp_deg = speed_deg_s * speed_deg_s / accel_deg_s2;  // up and down together
    if (ramp_deg >= distance_deg) {
        return 2.0 * std::sqrt(distance_deg / accel_deg_s2);  // never reaches full speed
    }
    return distance_deg / speed_deg_s + speed_deg_s / accel_deg_s2;
}

double MoveProgressDeg(double distance_deg, double speed_deg_s, double accel_deg_s2, double t_s) {
    const double total_s = MoveDurationS(distance_deg, speed_deg_s, accel_deg_s2);
    if (t_s <= 0.0) {
        return 0.0;
    }
    if (t_s >= total_s) {
        return distance_deg;
    }
    if (!(accel_deg_s2 > 0.0)) {
        return speed_deg_s * t_s;
    }
    const double a = accel_deg_s2;
    const double t_ramp = std::min(speed_deg_s / a, total_s / 2.0);
    if (t_s < t_ramp) {
        return 0.5 * a * t_s * t_s;
    }
    if (t_s > total_s - t_ramp) {
        const double left_s = total_s - t_s;
        return distance_deg - 0.5 * a * left_s * left_s;
    }
    return 0.5 * a * t_ramp * t_ramp + speed_deg_s * (t_s - t_ramp);
}

double SweepDurationS(const PtConfig& pt) {
    return MoveDurationS(std::abs(pt.sweep_to_deg - pt.sweep_from_deg), pt.speed_deg_s,
                         pt.accel_deg_s2);
}

double ReturnDurationS(const PtConfig& pt) {
    if (pt.bidirectional) {
        return 0.0;  // the next sweep starts where this one ended
    }
    return MoveDurationS(std::abs(pt.sweep_to_deg - pt.sweep_from_deg), pt.return_speed_deg_s,
                         pt.accel_deg_s2);
}

int SweepDirection(const PtConfig& pt, int cycle) {
    const int forward = pt.sweep_to_deg > pt.sweep_from_deg ? 1 : -1;
    return pt.bidirectional && cycle % 2 != 0 ? -forward : forward;
}

void Validate(const Scene& scene) {
    Range("start_unix_s", scene.start_unix_s, 0.0, 4.0e9);
    ValidateHatch(scene);
    ValidateCargo(scene);
    ValidateSensor(scene);
    ValidatePt(scene);
    ValidateCycles(scene);
    ValidateCaptureAndConfig(scene);
}

}  // namespace hatch::sim
