// The strict scene YAML reader (scene_yaml.cpp): every key lands in its own Scene field as written
// (the reader converts no units), absent keys keep the struct's defaults, and unknown keys,
// duplicate keys, wrong types (yes for a boolean, a quoted number) and wrong list lengths are
// refused with the full key path and its line.
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <sstream>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include <gtest/gtest.h>

#include "hatch/sim/scene.hpp"

namespace hatch::sim {
namespace {

namespace fs = std::filesystem;

/// Every value of a Scene by the YAML key it comes from (list elements as key[i]), printed
/// exactly, so that two scenes compare field by field and a difference names its key.
using Fields = std::map<std::string, std::string>;

std::string Exact(double v) {
    std::ostringstream s;
    s.precision(17);
    s << v;
    return s.str();
}

template <class Vec>
void PutVec(Fields& f, const std::string& key, const Vec& v) {
    for (decltype(v.size()) k = 0; k < v.size(); ++k) {
        f[key + "[" + std::to_string(k) + "]"] = Exact(v[k]);
    }
}

Fields Flatten(const Scene& s) {
    Fields f;
    f["seed"] = std::to_string(s.seed);
    f["start_unix_s"] = Exact(s.start_unix_s);

    const HatchConfig& h = s.hatch;
    f["hatch.length_m"] = Exact(h.length_m);
    f["hatch.width_m"] = Exact(h.width_m);
    PutVec(f, "hatch.centre_xy_m", h.centre_xy_m);
    f["hatch.yaw_deg"] = Exact(h.yaw_deg);
    f["hatch.depth_m"] = Exact(h.depth_m);
    f["hatch.wall_thickness_m"] = Exact(h.wall_thickness_m);
    f["hatch.wall_depth_m"] = Exact(h.wall_depth_m);
    f["hatch.deck_depth_m"] = Exact(h.deck_depth_m);
    f["hatch.floor_depth_m"] = Exact(h.floor_depth_m);

    f["surround.depth_m"] = Exact(s.surround.depth_m);
    f["surround.gap_m"] = Exact(s.surround.gap_m);
    PutVec(f, "surround.depth_slope_xy", s.surround.depth_slope_xy);

    const CargoConfig& c = s.cargo;
    f["cargo.level_depth_m"] = Exact(c.level_depth_m);
    f["cargo.cell_m"] = Exact(c.cell_m);
    f["cargo.piles.size"] = std::to_string(c.piles.size());
    for (std::size_t i = 0; i < c.piles.size(); ++i) {
        const std::string p = "cargo.piles[" + std::to_string(i) + "].";
        PutVec(f, p + "centre_xy_m", c.piles[i].centre_xy_m);
        f[p + "peak_depth_m"] = Exact(c.piles[i].peak_depth_m);
        f[p + "repose_deg"] = Exact(c.piles[i].repose_deg);
    }
    f["cargo.craters.size"] = std::to_string(c.craters.size());
    for (std::size_t i = 0; i < c.craters.size(); ++i) {
        const std::string p = "cargo.craters[" + std::to_string(i) + "].";
        PutVec(f, p + "centre_xy_m", c.craters[i].centre_xy_m);
        f[p + "radius_m"] = Exact(c.craters[i].radius_m);
        f[p + "depth_m"] = Exact(c.craters[i].depth_m);
    }

    const SensorConfig& m = s.sensor;
    PutVec(f, "sensor.vertical_angles_deg", m.vertical_angles_deg);
    f["sensor.firing_rate_hz"] = Exact(m.firing_rate_hz);
    f["sensor.spin_rate_hz"] = Exact(m.spin_rate_hz);
    f["sensor.start_position"] = std::to_string(m.start_position);
    f["sensor.packet_type"] = std::to_string(m.packet_type);
    f["sensor.body_version"] = std::to_string(m.body_version);
    f["sensor.return_id"] = std::to_string(m.return_id);
    f["sensor.range_noise_m"] = Exact(m.range_noise_m);
    f["sensor.dropout_probability"] = Exact(m.dropout_probability);
    f["sensor.dust_probability"] = Exact(m.dust_probability);
    PutVec(f, "sensor.dust_range_m", m.dust_range_m);
    f["sensor.dust_intensity"] = std::to_string(m.dust_intensity);
    f["sensor.min_range_m"] = Exact(m.min_range_m);
    f["sensor.max_range_m"] = Exact(m.max_range_m);
    f["sensor.clock"] = m.clock == ClockSource::kGps ? "gps" : "free_running";
    f["sensor.uptime_at_start_s"] = Exact(m.uptime_at_start_s);
    f["sensor.drift_ppm"] = Exact(m.drift_ppm);

    const PtConfig& p = s.pt;
    PutVec(f, "pt.mount.xyz_m", p.mount_xyz_m);
    PutVec(f, "pt.mount.rpy_deg", p.mount_rpy_deg);
    PutVec(f, "pt.tilt_axis_offset_m", p.tilt_axis_offset_m);
    f["pt.pattern"] = p.pattern == ScanPattern::kSwipe ? "swipe" : "circular";
    f["pt.sweep_from_deg"] = Exact(p.sweep_from_deg);
    f["pt.sweep_to_deg"] = Exact(p.sweep_to_deg);
    f["pt.speed_deg_s"] = Exact(p.speed_deg_s);
    f["pt.return_speed_deg_s"] = Exact(p.return_speed_deg_s);
    f["pt.bidirectional"] = p.bidirectional ? "true" : "false";
    f["pt.accel_deg_s2"] = Exact(p.accel_deg_s2);
    f["pt.fixed_deg"] = Exact(p.fixed_deg);
    f["pt.poll_rate_hz"] = Exact(p.poll_rate_hz);
    f["pt.latency_s"] = Exact(p.latency_s);
    PutVec(f, "pt.reply_delay_ms", p.reply_delay_ms);
    f["pt.sample_point"] = p.sample_point == SamplePoint::kRequest    ? "request"
                           : p.sample_point == SamplePoint::kMidpoint ? "midpoint"
                                                                      : "reply";

    const CyclesConfig& y = s.cycles;
    f["cycles.count"] = std::to_string(y.count);
    f["cycles.period_s"] = Exact(y.period_s);
    f["cycles.lead_in_s"] = Exact(y.lead_in_s);
    f["cycles.lead_out_s"] = Exact(y.lead_out_s);
    f["cycles.motion.step_at_cycle"] = std::to_string(y.motion.step_at_cycle);
    PutVec(f, "cycles.motion.step_xy_m", y.motion.step_xy_m);
    PutVec(f, "cycles.motion.drift_xy_m_per_cycle", y.motion.drift_xy_m_per_cycle);
    f["cycles.grab.enabled"] = y.grab.enabled ? "true" : "false";
    PutVec(f, "cycles.grab.size_m", y.grab.size_m);
    PutVec(f, "cycles.grab.centre_xy_m", y.grab.centre_xy_m);
    f["cycles.grab.bottom_depth_m"] = Exact(y.grab.bottom_depth_m);
    f["cycles.grab.visible_from_s"] = Exact(y.grab.visible_from_s);
    f["cycles.grab.visible_to_s"] = Exact(y.grab.visible_to_s);

    f["capture.tcp_segment_loss_probability"] = Exact(s.capture.tcp_segment_loss_probability);
    f["capture.udp_datagram_loss_probability"] = Exact(s.capture.udp_datagram_loss_probability);
    f["capture.ip_fragment_loss_probability"] = Exact(s.capture.ip_fragment_loss_probability);
    f["config_error.pt_latency_ms"] = Exact(s.config_error.pt_latency_ms);
    PutVec(f, "config_error.mount_rpy_deg", s.config_error.mount_rpy_deg);
    return f;
}

/// Every field where `got` and `want` differ, one per line ("" when they are the same).
std::string Diff(const Fields& got, const Fields& want) {
    std::string out;
    for (const auto& [key, value] : want) {
        const auto it = got.find(key);
        const std::string have = it == got.end() ? "<missing>" : it->second;
        if (have != value) {
            out += key + ": got " + have + ", want " + value + "\n";
        }
    }
    for (const auto& [key, value] : got) {
        if (want.count(key) == 0) {
            out += key + ": got " + value + ", want <missing>\n";
        }
    }
    return out;
}

/// One value by key, for the expectations that say what a field must hold.
struct Set {
    std::string key;
    std::string value;
    Set(std::string k, double v) : key(std::move(k)), value(Exact(v)) {}
    Set(std::string k, const char* v) : key(std::move(k)), value(v) {}
};

/// The defaults with `changes` applied: what a scene that sets exactly those keys must read as.
Fields DefaultsWith(const std::vector<Set>& changes) {
    Fields f = Flatten(Scene{});
    for (const Set& c : changes) {
        f[c.key] = c.value;
    }
    return f;
}

/// The message of the std::invalid_argument that parsing `yaml` as "s.yaml" throws ("" if none).
std::string ErrorOf(const std::string& yaml) {
    try {
        ParseSceneYaml(yaml, "s.yaml");
    } catch (const std::invalid_argument& e) {
        return e.what();
    }
    return "";
}

// One key at a time, each set to a value that differs from its default: the scene read must
// differ from the defaults in that field only, so a key read into a neighbour's field, or a
// sibling reset by it, fails here. Values are compared as written: degrees stay degrees and
// milliseconds stay milliseconds (the physics converts, not the reader).
TEST(SimSceneYamlTest, EachKeyLandsInItsOwnFieldAsWritten) {
    struct Case {
        const char* yaml;
        std::vector<Set> changes;
    };
    const std::vector<Case> cases = {
        {"seed: 7", {{"seed", "7"}}},
        {"start_unix_s: 1.6e9", {{"start_unix_s", 1.6e9}}},
        {"hatch: {length_m: 20}", {{"hatch.length_m", 20.0}}},
        {"hatch: {width_m: 10.5}", {{"hatch.width_m", 10.5}}},
        {"hatch: {centre_xy_m: [1.5, -0.5]}",
         {{"hatch.centre_xy_m[0]", 1.5}, {"hatch.centre_xy_m[1]", -0.5}}},
        {"hatch: {yaw_deg: 2.5}", {{"hatch.yaw_deg", 2.5}}},
        {"hatch: {depth_m: 29}", {{"hatch.depth_m", 29.0}}},
        {"hatch: {wall_thickness_m: 0.35}", {{"hatch.wall_thickness_m", 0.35}}},
        {"hatch: {wall_depth_m: 2}", {{"hatch.wall_depth_m", 2.0}}},
        {"hatch: {deck_depth_m: 31}", {{"hatch.deck_depth_m", 31.0}}},
        {"hatch: {floor_depth_m: 50}", {{"hatch.floor_depth_m", 50.0}}},
        {"surround: {depth_m: 33}", {{"surround.depth_m", 33.0}}},
        {"surround: {gap_m: 1.5}", {{"surround.gap_m", 1.5}}},
        {"surround: {depth_slope_xy: [0.01, -0.02]}",
         {{"surround.depth_slope_xy[0]", 0.01}, {"surround.depth_slope_xy[1]", -0.02}}},
        {"cargo: {level_depth_m: 35}", {{"cargo.level_depth_m", 35.0}}},
        {"cargo: {cell_m: 0.2}", {{"cargo.cell_m", 0.2}}},
        {"cargo: {piles: [{centre_xy_m: [1, -2], peak_depth_m: 30, repose_deg: 25}]}",
         {{"cargo.piles.size", "1"},
          {"cargo.piles[0].centre_xy_m[0]", 1.0},
          {"cargo.piles[0].centre_xy_m[1]", -2.0},
          {"cargo.piles[0].peak_depth_m", 30.0},
          {"cargo.piles[0].repose_deg", 25.0}}},
        // An item without keys is PileConfig's defaults.
        {"cargo: {piles: [{}]}",
         {{"cargo.piles.size", "1"},
          {"cargo.piles[0].centre_xy_m[0]", 0.0},
          {"cargo.piles[0].centre_xy_m[1]", 0.0},
          {"cargo.piles[0].peak_depth_m", 26.0},
          {"cargo.piles[0].repose_deg", 35.0}}},
        {"cargo: {craters: [{centre_xy_m: [-1.5, 0.5], radius_m: 1.25, depth_m: 0.4}]}",
         {{"cargo.craters.size", "1"},
          {"cargo.craters[0].centre_xy_m[0]", -1.5},
          {"cargo.craters[0].centre_xy_m[1]", 0.5},
          {"cargo.craters[0].radius_m", 1.25},
          {"cargo.craters[0].depth_m", 0.4}}},
        {"cargo: {craters: [{}]}",
         {{"cargo.craters.size", "1"},
          {"cargo.craters[0].centre_xy_m[0]", 0.0},
          {"cargo.craters[0].centre_xy_m[1]", 0.0},
          {"cargo.craters[0].radius_m", 2.0},
          {"cargo.craters[0].depth_m", 1.0}}},
        {"sensor: {vertical_angles_deg: [-20, -15.5, -10, -5.25, 0, 5, 10.75, 15]}",
         {{"sensor.vertical_angles_deg[0]", -20.0},
          {"sensor.vertical_angles_deg[1]", -15.5},
          {"sensor.vertical_angles_deg[2]", -10.0},
          {"sensor.vertical_angles_deg[3]", -5.25},
          {"sensor.vertical_angles_deg[4]", 0.0},
          {"sensor.vertical_angles_deg[5]", 5.0},
          {"sensor.vertical_angles_deg[6]", 10.75},
          {"sensor.vertical_angles_deg[7]", 15.0}}},
        {"sensor: {firing_rate_hz: 40000}", {{"sensor.firing_rate_hz", 40000.0}}},
        {"sensor: {spin_rate_hz: 12.5}", {{"sensor.spin_rate_hz", 12.5}}},
        {"sensor: {start_position: 5200}", {{"sensor.start_position", "5200"}}},
        {"sensor: {packet_type: 0x04}", {{"sensor.packet_type", "4"}}},
        {"sensor: {body_version: 3}", {{"sensor.body_version", "3"}}},
        {"sensor: {return_id: 2}", {{"sensor.return_id", "2"}}},
        {"sensor: {range_noise_m: 0.05}", {{"sensor.range_noise_m", 0.05}}},
        {"sensor: {dropout_probability: 0.25}", {{"sensor.dropout_probability", 0.25}}},
        {"sensor: {dust_probability: 0.125}", {{"sensor.dust_probability", 0.125}}},
        {"sensor: {dust_range_m: [0.5, 3]}",
         {{"sensor.dust_range_m[0]", 0.5}, {"sensor.dust_range_m[1]", 3.0}}},
        {"sensor: {dust_intensity: 20}", {{"sensor.dust_intensity", "20"}}},
        {"sensor: {min_range_m: 1.5}", {{"sensor.min_range_m", 1.5}}},
        {"sensor: {max_range_m: 120}", {{"sensor.max_range_m", 120.0}}},
        {"sensor: {clock: free_running}", {{"sensor.clock", "free_running"}}},
        {"sensor: {uptime_at_start_s: 100.5}", {{"sensor.uptime_at_start_s", 100.5}}},
        {"sensor: {drift_ppm: -12.5}", {{"sensor.drift_ppm", -12.5}}},
        {"pt: {mount: {xyz_m: [0.1, -0.2, 0.3]}}",
         {{"pt.mount.xyz_m[0]", 0.1}, {"pt.mount.xyz_m[1]", -0.2}, {"pt.mount.xyz_m[2]", 0.3}}},
        {"pt: {mount: {rpy_deg: [1, 85, -1]}}",
         {{"pt.mount.rpy_deg[0]", 1.0},
          {"pt.mount.rpy_deg[1]", 85.0},
          {"pt.mount.rpy_deg[2]", -1.0}}},
        {"pt: {tilt_axis_offset_m: [0.1, 0.05, 0.2]}",
         {{"pt.tilt_axis_offset_m[0]", 0.1},
          {"pt.tilt_axis_offset_m[1]", 0.05},
          {"pt.tilt_axis_offset_m[2]", 0.2}}},
        {"pt: {pattern: circular}", {{"pt.pattern", "circular"}}},
        {"pt: {sweep_from_deg: -30}", {{"pt.sweep_from_deg", -30.0}}},
        {"pt: {sweep_to_deg: 30}", {{"pt.sweep_to_deg", 30.0}}},
        {"pt: {speed_deg_s: 4}", {{"pt.speed_deg_s", 4.0}}},
        {"pt: {return_speed_deg_s: 40}", {{"pt.return_speed_deg_s", 40.0}}},
        {"pt: {bidirectional: true}", {{"pt.bidirectional", "true"}}},
        {"pt: {accel_deg_s2: 50}", {{"pt.accel_deg_s2", 50.0}}},
        {"pt: {fixed_deg: 15}", {{"pt.fixed_deg", 15.0}}},
        {"pt: {poll_rate_hz: 100}", {{"pt.poll_rate_hz", 100.0}}},
        {"pt: {latency_s: 0.08}", {{"pt.latency_s", 0.08}}},
        {"pt: {reply_delay_ms: [1, 2]}",
         {{"pt.reply_delay_ms[0]", 1.0}, {"pt.reply_delay_ms[1]", 2.0}}},
        {"pt: {sample_point: request}", {{"pt.sample_point", "request"}}},
        {"cycles: {count: 3}", {{"cycles.count", "3"}}},
        {"cycles: {period_s: 60}", {{"cycles.period_s", 60.0}}},
        {"cycles: {lead_in_s: 1.5}", {{"cycles.lead_in_s", 1.5}}},
        {"cycles: {lead_out_s: 2.5}", {{"cycles.lead_out_s", 2.5}}},
        {"cycles: {motion: {step_at_cycle: 1}}", {{"cycles.motion.step_at_cycle", "1"}}},
        {"cycles: {motion: {step_xy_m: [0.5, -0.5]}}",
         {{"cycles.motion.step_xy_m[0]", 0.5}, {"cycles.motion.step_xy_m[1]", -0.5}}},
        {"cycles: {motion: {drift_xy_m_per_cycle: [0.01, 0.02]}}",
         {{"cycles.motion.drift_xy_m_per_cycle[0]", 0.01},
          {"cycles.motion.drift_xy_m_per_cycle[1]", 0.02}}},
        {"cycles: {grab: {enabled: true}}", {{"cycles.grab.enabled", "true"}}},
        {"cycles: {grab: {size_m: [2, 2.5, 1]}}",
         {{"cycles.grab.size_m[0]", 2.0},
          {"cycles.grab.size_m[1]", 2.5},
          {"cycles.grab.size_m[2]", 1.0}}},
        {"cycles: {grab: {centre_xy_m: [1, -1]}}",
         {{"cycles.grab.centre_xy_m[0]", 1.0}, {"cycles.grab.centre_xy_m[1]", -1.0}}},
        {"cycles: {grab: {bottom_depth_m: 15}}", {{"cycles.grab.bottom_depth_m", 15.0}}},
        {"cycles: {grab: {visible_from_s: -2}}", {{"cycles.grab.visible_from_s", -2.0}}},
        {"cycles: {grab: {visible_to_s: 2}}", {{"cycles.grab.visible_to_s", 2.0}}},
        {"capture: {tcp_segment_loss_probability: 0.01}",
         {{"capture.tcp_segment_loss_probability", 0.01}}},
        {"capture: {udp_datagram_loss_probability: 0.02}",
         {{"capture.udp_datagram_loss_probability", 0.02}}},
        {"capture: {ip_fragment_loss_probability: 0.03}",
         {{"capture.ip_fragment_loss_probability", 0.03}}},
        {"config_error: {pt_latency_ms: 5}", {{"config_error.pt_latency_ms", 5.0}}},
        {"config_error: {mount_rpy_deg: [0.1, 0.2, 0.3]}",
         {{"config_error.mount_rpy_deg[0]", 0.1},
          {"config_error.mount_rpy_deg[1]", 0.2},
          {"config_error.mount_rpy_deg[2]", 0.3}}},
    };
    const Fields defaults = Flatten(Scene{});
    std::map<std::string, int> covered;
    for (const Case& c : cases) {
        SCOPED_TRACE(c.yaml);
        const Fields want = DefaultsWith(c.changes);
        ASSERT_NE(want, defaults) << "the case must change something";
        EXPECT_EQ(Diff(Flatten(ParseSceneYaml(c.yaml)), want), "");
        for (const Set& s : c.changes) {
            ++covered[s.key];
        }
    }
    // The table reaches every field a Scene has, so a key added without a case shows up here.
    for (const auto& [key, value] : defaults) {
        EXPECT_GT(covered[key], 0) << key << " has no case";
    }
}

// A whole scene in block style, every key given at once: keys of one section do not disturb each
// other, and the durations the physics derives from them come out as computed by hand.
TEST(SimSceneYamlTest, EveryKeyAtOnceInBlockStyle) {
    const Scene s = ParseSceneYaml(R"(name: every key
seed: 18446744073709551615
start_unix_s: 1.6e9
hatch:
  length_m: 14.5
  width_m: 3.25
  centre_xy_m: [1.5, -0.75]
  yaw_deg: 2.5
  depth_m: 7.5
  wall_thickness_m: 0.15
  wall_depth_m: 3.5
  deck_depth_m: 9.25
  floor_depth_m: 12.5
surround:
  depth_m: 6.5
  gap_m: 1.25
  depth_slope_xy: [0.0125, -0.0075]
cargo:
  level_depth_m: 11.5
  cell_m: 0.25
  piles:
    - centre_xy_m: [2.5, -0.5]
      peak_depth_m: 6.75
      repose_deg: 32.5
    - {centre_xy_m: [-3, 1], peak_depth_m: 8, repose_deg: 40}
  craters:
    - {centre_xy_m: [-1.5, 0.25], radius_m: 1.75, depth_m: 0.625}
sensor:
  vertical_angles_deg: [-20, -15.5, -10, -5.25, 0, 5, 10.75, 15]
  firing_rate_hz: 40000
  spin_rate_hz: 12.5
  start_position: 5200
  packet_type: 4
  body_version: 3
  return_id: 1
  range_noise_m: 0.035
  dropout_probability: 0.125
  dust_probability: 0.0625
  dust_range_m: [0.75, 4.5]
  dust_intensity: 17
  min_range_m: 0.25
  max_range_m: 120
  clock: free_running
  uptime_at_start_s: 7200.5
  drift_ppm: -12.5
pt:
  mount:
    xyz_m: [0.125, -0.25, 0.375]
    rpy_deg: [1.5, 88, -2.25]
  tilt_axis_offset_m: [0.05, 0.1, -0.2]
  pattern: circular
  sweep_from_deg: -60
  sweep_to_deg: 60
  speed_deg_s: 12
  return_speed_deg_s: 30
  bidirectional: true
  accel_deg_s2: 24
  fixed_deg: 35
  poll_rate_hz: 40
  latency_s: 0.045
  reply_delay_ms: [1.5, 3.25]
  sample_point: request
cycles:
  count: 6
  period_s: 15
  lead_in_s: 0.75
  lead_out_s: 1.25
  motion:
    step_at_cycle: 3
    step_xy_m: [0.5, -0.25]
    drift_xy_m_per_cycle: [0.01, -0.02]
  grab:
    enabled: true
    size_m: [2.5, 1.5, 1.25]
    centre_xy_m: [-0.5, 0.75]
    bottom_depth_m: 4.5
    visible_from_s: -3
    visible_to_s: 0.5
capture:
  tcp_segment_loss_probability: 0.01
  udp_datagram_loss_probability: 0.02
  ip_fragment_loss_probability: 0.03
config_error:
  pt_latency_ms: -5
  mount_rpy_deg: [0.25, -0.5, 0.75]
)",
                                   "every.yaml");
    EXPECT_EQ(s.name, "every key");
    EXPECT_EQ(s.seed, std::numeric_limits<std::uint64_t>::max());
    const Fields want = {
        {"seed", "18446744073709551615"},
        {"start_unix_s", Exact(1.6e9)},
        {"hatch.length_m", Exact(14.5)},
        {"hatch.width_m", Exact(3.25)},
        {"hatch.centre_xy_m[0]", Exact(1.5)},
        {"hatch.centre_xy_m[1]", Exact(-0.75)},
        {"hatch.yaw_deg", Exact(2.5)},
        {"hatch.depth_m", Exact(7.5)},
        {"hatch.wall_thickness_m", Exact(0.15)},
        {"hatch.wall_depth_m", Exact(3.5)},
        {"hatch.deck_depth_m", Exact(9.25)},
        {"hatch.floor_depth_m", Exact(12.5)},
        {"surround.depth_m", Exact(6.5)},
        {"surround.gap_m", Exact(1.25)},
        {"surround.depth_slope_xy[0]", Exact(0.0125)},
        {"surround.depth_slope_xy[1]", Exact(-0.0075)},
        {"cargo.level_depth_m", Exact(11.5)},
        {"cargo.cell_m", Exact(0.25)},
        {"cargo.piles.size", "2"},
        {"cargo.piles[0].centre_xy_m[0]", Exact(2.5)},
        {"cargo.piles[0].centre_xy_m[1]", Exact(-0.5)},
        {"cargo.piles[0].peak_depth_m", Exact(6.75)},
        {"cargo.piles[0].repose_deg", Exact(32.5)},
        {"cargo.piles[1].centre_xy_m[0]", Exact(-3.0)},
        {"cargo.piles[1].centre_xy_m[1]", Exact(1.0)},
        {"cargo.piles[1].peak_depth_m", Exact(8.0)},
        {"cargo.piles[1].repose_deg", Exact(40.0)},
        {"cargo.craters.size", "1"},
        {"cargo.craters[0].centre_xy_m[0]", Exact(-1.5)},
        {"cargo.craters[0].centre_xy_m[1]", Exact(0.25)},
        {"cargo.craters[0].radius_m", Exact(1.75)},
        {"cargo.craters[0].depth_m", Exact(0.625)},
        {"sensor.vertical_angles_deg[0]", Exact(-20.0)},
        {"sensor.vertical_angles_deg[1]", Exact(-15.5)},
        {"sensor.vertical_angles_deg[2]", Exact(-10.0)},
        {"sensor.vertical_angles_deg[3]", Exact(-5.25)},
        {"sensor.vertical_angles_deg[4]", Exact(0.0)},
        {"sensor.vertical_angles_deg[5]", Exact(5.0)},
        {"sensor.vertical_angles_deg[6]", Exact(10.75)},
        {"sensor.vertical_angles_deg[7]", Exact(15.0)},
        {"sensor.firing_rate_hz", Exact(40000.0)},
        {"sensor.spin_rate_hz", Exact(12.5)},
        {"sensor.start_position", "5200"},
        {"sensor.packet_type", "4"},
        {"sensor.body_version", "3"},
        {"sensor.return_id", "1"},
        {"sensor.range_noise_m", Exact(0.035)},
        {"sensor.dropout_probability", Exact(0.125)},
        {"sensor.dust_probability", Exact(0.0625)},
        {"sensor.dust_range_m[0]", Exact(0.75)},
        {"sensor.dust_range_m[1]", Exact(4.5)},
        {"sensor.dust_intensity", "17"},
        {"sensor.min_range_m", Exact(0.25)},
        {"sensor.max_range_m", Exact(120.0)},
        {"sensor.clock", "free_running"},
        {"sensor.uptime_at_start_s", Exact(7200.5)},
        {"sensor.drift_ppm", Exact(-12.5)},
        {"pt.mount.xyz_m[0]", Exact(0.125)},
        {"pt.mount.xyz_m[1]", Exact(-0.25)},
        {"pt.mount.xyz_m[2]", Exact(0.375)},
        {"pt.mount.rpy_deg[0]", Exact(1.5)},
        {"pt.mount.rpy_deg[1]", Exact(88.0)},
        {"pt.mount.rpy_deg[2]", Exact(-2.25)},
        {"pt.tilt_axis_offset_m[0]", Exact(0.05)},
        {"pt.tilt_axis_offset_m[1]", Exact(0.1)},
        {"pt.tilt_axis_offset_m[2]", Exact(-0.2)},
        {"pt.pattern", "circular"},
        {"pt.sweep_from_deg", Exact(-60.0)},
        {"pt.sweep_to_deg", Exact(60.0)},
        {"pt.speed_deg_s", Exact(12.0)},
        {"pt.return_speed_deg_s", Exact(30.0)},
        {"pt.bidirectional", "true"},
        {"pt.accel_deg_s2", Exact(24.0)},
        {"pt.fixed_deg", Exact(35.0)},
        {"pt.poll_rate_hz", Exact(40.0)},
        {"pt.latency_s", Exact(0.045)},
        {"pt.reply_delay_ms[0]", Exact(1.5)},
        {"pt.reply_delay_ms[1]", Exact(3.25)},
        {"pt.sample_point", "request"},
        {"cycles.count", "6"},
        {"cycles.period_s", Exact(15.0)},
        {"cycles.lead_in_s", Exact(0.75)},
        {"cycles.lead_out_s", Exact(1.25)},
        {"cycles.motion.step_at_cycle", "3"},
        {"cycles.motion.step_xy_m[0]", Exact(0.5)},
        {"cycles.motion.step_xy_m[1]", Exact(-0.25)},
        {"cycles.motion.drift_xy_m_per_cycle[0]", Exact(0.01)},
        {"cycles.motion.drift_xy_m_per_cycle[1]", Exact(-0.02)},
        {"cycles.grab.enabled", "true"},
        {"cycles.grab.size_m[0]", Exact(2.5)},
        {"cycles.grab.size_m[1]", Exact(1.5)},
        {"cycles.grab.size_m[2]", Exact(1.25)},
        {"cycles.grab.centre_xy_m[0]", Exact(-0.5)},
        {"cycles.grab.centre_xy_m[1]", Exact(0.75)},
        {"cycles.grab.bottom_depth_m", Exact(4.5)},
        {"cycles.grab.visible_from_s", Exact(-3.0)},
        {"cycles.grab.visible_to_s", Exact(0.5)},
        {"capture.tcp_segment_loss_probability", Exact(0.01)},
        {"capture.udp_datagram_loss_probability", Exact(0.02)},
        {"capture.ip_fragment_loss_probability", Exact(0.03)},
        {"config_error.pt_latency_ms", Exact(-5.0)},
        {"config_error.mount_rpy_deg[0]", Exact(0.25)},
        {"config_error.mount_rpy_deg[1]", Exact(-0.5)},
        {"config_error.mount_rpy_deg[2]", Exact(0.75)},
    };
    EXPECT_EQ(Diff(Flatten(s), want), "");
    // 120° at 12 deg/s ramped at 24 deg/s²: 120/12 + 12/24 = 10.5 s; bidirectional, no return.
    EXPECT_DOUBLE_EQ(SweepDurationS(s.pt), 10.5);
    EXPECT_DOUBLE_EQ(ReturnDurationS(s.pt), 0.0);
}

// A section that is present but empty (null, {} or a bare key) and a list left empty are "use
// the defaults", not an error and not a reset to zero.
TEST(SimSceneYamlTest, EmptySectionsAndListsKeepTheDefaults) {
    const Scene s = ParseSceneYaml(R"(name: empty sections
hatch:
surround: ~
cargo:
  piles:
  craters: []
sensor: {}
pt:
  mount:
cycles:
  motion: {}
  grab:
capture:
config_error: {}
)");
    EXPECT_EQ(s.name, "empty sections");
    EXPECT_EQ(Diff(Flatten(s), Flatten(Scene{})), "");

    // Siblings of a key that is given keep their defaults, also one level down.
    const Scene m = ParseSceneYaml("pt:\n  mount:\n    xyz_m: [0.1, 0, 0]\n");
    EXPECT_EQ(Diff(Flatten(m), DefaultsWith({{"pt.mount.xyz_m[0]", 0.1}})), "");
    EXPECT_DOUBLE_EQ(m.pt.mount_rpy_deg.y(), 90.0);
}

TEST(SimSceneYamlTest, EveryEnumNameMapsToItsValue) {
    EXPECT_EQ(ParseSceneYaml("sensor: {clock: gps}").sensor.clock, ClockSource::kGps);
    EXPECT_EQ(ParseSceneYaml("sensor: {clock: free_running}").sensor.clock,
              ClockSource::kFreeRunning);
    EXPECT_EQ(ParseSceneYaml("pt: {pattern: swipe}").pt.pattern, ScanPattern::kSwipe);
    EXPECT_EQ(ParseSceneYaml("pt: {pattern: circular}").pt.pattern, ScanPattern::kCircular);
    EXPECT_EQ(ParseSceneYaml("pt: {sample_point: request}").pt.sample_point, SamplePoint::kRequest);
    EXPECT_EQ(ParseSceneYaml("pt: {sample_point: midpoint}").pt.sample_point,
              SamplePoint::kMidpoint);
    EXPECT_EQ(ParseSceneYaml("pt: {sample_point: reply}").pt.sample_point, SamplePoint::kReply);
    // Names are exact: no case folding. The message lists the accepted names.
    EXPECT_EQ(ErrorOf("sensor:\n  clock: utc\n"),
              "s.yaml: 'sensor.clock' (line 2): unknown value 'utc' (one of: free_running, gps)");
    EXPECT_EQ(ErrorOf("pt:\n  pattern: Swipe\n"),
              "s.yaml: 'pt.pattern' (line 2): unknown value 'Swipe' (one of: circular, swipe)");
}

// The seed is the whole unsigned 64-bit range (a seed sweep may use any of them), and the name is
// any string.
TEST(SimSceneYamlTest, SeedAndNameTakeTheirWholeRange) {
    EXPECT_EQ(ParseSceneYaml("seed: 0").seed, 0U);
    EXPECT_EQ(ParseSceneYaml("seed: 0x10").seed, 16U);
    EXPECT_EQ(ParseSceneYaml("seed: 18446744073709551615").seed,
              std::numeric_limits<std::uint64_t>::max());
    EXPECT_EQ(ErrorOf("seed: 18446744073709551616"),
              "s.yaml: 'seed' (line 1): expected a non-negative integer, got "
              "'18446744073709551616'");
    EXPECT_EQ(ErrorOf("seed: -3"),
              "s.yaml: 'seed' (line 1): expected a non-negative integer, got '-3'");
    EXPECT_EQ(ErrorOf("seed: 1.5"),
              "s.yaml: 'seed' (line 1): expected a non-negative integer, got '1.5'");
    EXPECT_EQ(ParseSceneYaml("name: ship hold 3").name, "ship hold 3");
    EXPECT_EQ(ParseSceneYaml("name: 'colon: inside'").name, "colon: inside");
}

// Unknown keys in the sections and nested maps the scene test leaves out: the message carries the
// whole dotted path (with list indices) and the line of the key itself.
TEST(SimSceneYamlTest, UnknownKeysInEveryMapNameThePathAndLine) {
    const std::vector<std::pair<const char*, const char*>> cases = {
        {"surround:\n  depth_m: 30\n  gap: 1\n", "s.yaml: 'surround.gap' (line 3): unknown key"},
        {"cargo:\n  level_depth_m: 35\n  pile: []\n", "s.yaml: 'cargo.pile' (line 3): unknown key"},
        {"cargo:\n  craters:\n    - radius_m: 1\n      depth: 0.5\n",
         "s.yaml: 'cargo.craters[0].depth' (line 4): unknown key"},
        {"sensor: {spin_rate_hz: 10,\n         spin_hz: 10}\n",
         "s.yaml: 'sensor.spin_hz' (line 2): unknown key"},
        // A latency given in the wrong unit is a different key, not a silent conversion.
        {"pt:\n  latency_ms: 20\n", "s.yaml: 'pt.latency_ms' (line 2): unknown key"},
        {"pt:\n  mount:\n    xyz_m: [0, 0, 0]\n    rpy: [0, 90, 0]\n",
         "s.yaml: 'pt.mount.rpy' (line 4): unknown key"},
        {"cycles:\n  counts: 2\n", "s.yaml: 'cycles.counts' (line 2): unknown key"},
        {"cycles:\n  motion:\n    step_at: 2\n",
         "s.yaml: 'cycles.motion.step_at' (line 3): unknown key"},
        {"cycles:\n  grab:\n    enable: true\n",
         "s.yaml: 'cycles.grab.enable' (line 3): unknown key"},
        {"config_error:\n  pt_latency_s: 0.01\n",
         "s.yaml: 'config_error.pt_latency_s' (line 2): unknown key"},
        // A key of another section is unknown where it does not belong.
        {"name: x\npt:\n  seed: 3\n", "s.yaml: 'pt.seed' (line 3): unknown key"},
        {"hatch:\n  mount:\n    xyz_m: [0, 0, 0]\n", "s.yaml: 'hatch.mount' (line 2): unknown key"},
    };
    for (const auto& [yaml, want] : cases) {
        SCOPED_TRACE(yaml);
        EXPECT_EQ(ErrorOf(yaml), want);
    }
    // Without a source name the message says "scene".
    try {
        ParseSceneYaml("x: 1");
        ADD_FAILURE() << "no error";
    } catch (const std::invalid_argument& e) {
        EXPECT_STREQ(e.what(), "scene: 'x' (line 1): unknown key");
    }
}

// Each kind of value refuses the others, naming the key, its line and what it wanted.
TEST(SimSceneYamlTest, WrongTypesNameTheKeyLineAndWhatWasExpected) {
    const std::vector<std::pair<const char*, const char*>> cases = {
        {"name: {first: a}\n",
         "s.yaml: 'name' (line 1): expected a single value, got a list or mapping"},
        {"hatch:\n  width_m: [1, 2]\n",
         "s.yaml: 'hatch.width_m' (line 2): expected a single value, got a list or mapping"},
        {"cycles:\n  count: true\n",
         "s.yaml: 'cycles.count' (line 2): expected an integer, got 'true'"},
        // Beyond int, before any range check could see a wrapped value.
        {"sensor:\n  start_position: 3000000000\n",
         "s.yaml: 'sensor.start_position' (line 2): out of range [-2147483648, 2147483647]: "
         "3000000000"},
        {"sensor:\n  body_version: -2147483649\n",
         "s.yaml: 'sensor.body_version' (line 2): out of range [-2147483648, 2147483647]: "
         "-2147483649"},
        {"sensor:\n  clock: [gps]\n",
         "s.yaml: 'sensor.clock' (line 2): expected a single value, got a list or mapping"},
        {"pt:\n  bidirectional: [true]\n",
         "s.yaml: 'pt.bidirectional' (line 2): expected a single value, got a list or mapping"},
        {"cycles:\n  grab:\n    enabled: 1\n",
         "s.yaml: 'cycles.grab.enabled' (line 3): expected true or false, got '1'"},
        {"hatch:\n  centre_xy_m: [1, north]\n",
         "s.yaml: 'hatch.centre_xy_m' (line 2): expected a number, got 'north'"},
        {"hatch:\n  centre_xy_m: [[1], 2]\n",
         "s.yaml: 'hatch.centre_xy_m' (line 2): expected a single value, got a list or mapping"},
        {"hatch:\n  centre_xy_m: 4\n",
         "s.yaml: 'hatch.centre_xy_m' (line 2): expected a list of 2 numbers"},
        {"cargo:\n  piles: {peak_depth_m: 30}\n",
         "s.yaml: 'cargo.piles' (line 2): expected a list"},
        {"cargo:\n  craters: [3]\n", "s.yaml: 'cargo.craters[0]' (line 2): expected a map"},
        {"pt:\n  mount: [0, 0, 0]\n", "s.yaml: 'pt.mount' (line 2): expected a map"},
        {"sensor: [1, 2]\n", "s.yaml: 'sensor' (line 1): expected a map"},
        {"- 1\n- 2\n", "s.yaml: '<root>' (line 1): expected a map"},
    };
    for (const auto& [yaml, want] : cases) {
        SCOPED_TRACE(yaml);
        EXPECT_EQ(ErrorOf(yaml), want);
    }
    // A key with no value is not a default: it is refused like any other non-number. (yaml-cpp
    // marks an empty value where the next token starts, so the line is not pinned here.)
    const std::string e = ErrorOf("hatch:\n  length_m:\n  width_m: 3\n");
    EXPECT_EQ(e.rfind("s.yaml: 'hatch.length_m' (line ", 0), 0U) << e;
    EXPECT_TRUE(e.ends_with("): expected a single value, got none")) << e;
}

// yaml-cpp keeps the first of two equal keys and drops the second without a word; a scene refuses
// them, naming the key's whole path and both lines, wherever the mapping is.
TEST(SimSceneYamlTest, DuplicateKeysAreRefusedNamingTheKeyAndBothLines) {
    const std::vector<std::pair<const char*, const char*>> cases = {
        {"seed: 1\nname: a\nseed: 2\n",
         "s.yaml: duplicate key 'seed' at line 3 (first at line 1): YAML keeps only one of them; "
         "merge the two"},
        {"hatch:\n  length_m: 20\n  width_m: 3\n  length_m: 22\n",
         "s.yaml: duplicate key 'hatch.length_m' at line 4 (first at line 2): YAML keeps only one "
         "of them; merge the two"},
        // A whole section given twice: the second would be dropped with everything in it.
        {"pt:\n  speed_deg_s: 4\ncycles:\n  count: 2\npt:\n  speed_deg_s: 8\n",
         "s.yaml: duplicate key 'pt' at line 5 (first at line 1): YAML keeps only one of them; "
         "merge the two"},
        {"pt:\n  mount:\n    xyz_m: [0, 0, 0]\n    xyz_m: [1, 0, 0]\n",
         "s.yaml: duplicate key 'pt.mount.xyz_m' at line 4 (first at line 3): YAML keeps only one "
         "of them; merge the two"},
        {"cargo:\n  piles:\n    - {peak_depth_m: 30}\n    - peak_depth_m: 30\n"
         "      repose_deg: 30\n      peak_depth_m: 31\n",
         "s.yaml: duplicate key 'cargo.piles[1].peak_depth_m' at line 6 (first at line 4): YAML "
         "keeps only one of them; merge the two"},
        // Before an unknown key is looked for: the duplicate is the first thing to fix.
        {"hatch: {yaw: 1, yaw: 2}\n",
         "s.yaml: duplicate key 'hatch.yaw' at line 1 (first at line 1): YAML keeps only one of "
         "them; merge the two"},
    };
    for (const auto& [yaml, want] : cases) {
        SCOPED_TRACE(yaml);
        EXPECT_EQ(ErrorOf(yaml), want);
    }
    // The same key in two mappings, or in two items of a list, is no duplicate.
    const Scene s = ParseSceneYaml(
        "hatch: {depth_m: 29}\nsurround: {depth_m: 33}\n"
        "cargo: {piles: [{peak_depth_m: 30}, {peak_depth_m: 31}]}\n");
    EXPECT_DOUBLE_EQ(s.hatch.depth_m, 29.0);
    EXPECT_DOUBLE_EQ(s.surround.depth_m, 33.0);
    ASSERT_EQ(s.cargo.piles.size(), 2U);
    EXPECT_DOUBLE_EQ(s.cargo.piles[1].peak_depth_m, 31.0);
}

// Booleans are the two words only: YAML 1.1's yes/no/on/off/y/n and other spellings are refused
// (yaml-cpp would read them as booleans), and so is a quoted word, which is text.
TEST(SimSceneYamlTest, BooleansAreTrueOrFalseOnly) {
    for (const char* word : {"yes", "no", "on", "off", "y", "n", "True", "FALSE"}) {
        SCOPED_TRACE(word);
        EXPECT_EQ(
            ErrorOf(std::string("pt:\n  bidirectional: ") + word + "\n"),
            std::string("s.yaml: 'pt.bidirectional' (line 2): expected true or false, got '") +
                word + "'");
    }
    EXPECT_EQ(ErrorOf("cycles:\n  grab:\n    enabled: 'true'\n"),
              "s.yaml: 'cycles.grab.enabled' (line 3): expected true or false, got the quoted text "
              "'true'");
    EXPECT_TRUE(ParseSceneYaml("cycles: {grab: {enabled: true}}").cycles.grab.enabled);
    EXPECT_FALSE(ParseSceneYaml("pt: {bidirectional: false}").pt.bidirectional);
}

// A quoted value is text, whatever it looks like: it is no number, integer or seed (yaml-cpp would
// read '20' as 20), and still any name.
TEST(SimSceneYamlTest, QuotedNumbersAreRefused) {
    const std::vector<std::pair<const char*, const char*>> cases = {
        {"hatch:\n  length_m: '20'\n",
         "s.yaml: 'hatch.length_m' (line 2): expected a number, got the quoted text '20'"},
        {"cycles:\n  count: \"3\"\n",
         "s.yaml: 'cycles.count' (line 2): expected an integer, got the quoted text '3'"},
        {"name: x\nseed: '7'\n",
         "s.yaml: 'seed' (line 2): expected a non-negative integer, got the quoted text '7'"},
        {"hatch:\n  centre_xy_m: [1, '2']\n",
         "s.yaml: 'hatch.centre_xy_m' (line 2): expected a number, got the quoted text '2'"},
        // An explicit tag is no way around it: these rules read plain values only.
        {"hatch:\n  width_m: !!str 3\n",
         "s.yaml: 'hatch.width_m' (line 2): expected a number, got '3' tagged "
         "tag:yaml.org,2002:str"},
    };
    for (const auto& [yaml, want] : cases) {
        SCOPED_TRACE(yaml);
        EXPECT_EQ(ErrorOf(yaml), want);
    }
    EXPECT_EQ(ParseSceneYaml("name: '20'").name, "20");
    EXPECT_EQ(ParseSceneYaml("name: 20").name, "20");
    EXPECT_EQ(ParseSceneYaml("name: yes").name, "yes");
}

// Integers are decimal or 0x hex. A decimal with a leading zero is refused: yaml-cpp read 010 as
// octal 8 where a reader of YAML 1.2 (and hatchd's config before) reads 10.
TEST(SimSceneYamlTest, IntegersWithALeadingZeroAreRefused) {
    EXPECT_EQ(ErrorOf("cycles:\n  count: 010\n"),
              "s.yaml: 'cycles.count' (line 2): expected an integer, got '010': a leading zero is "
              "octal to some YAML readers and decimal to others; write the number without it");
    EXPECT_EQ(ErrorOf("seed: 07\n"),
              "s.yaml: 'seed' (line 1): expected a non-negative integer, got '07': a leading zero "
              "is octal to some YAML readers and decimal to others; write the number without it");
    EXPECT_EQ(ParseSceneYaml("cycles: {count: 0x0A}").cycles.count, 10);
    EXPECT_EQ(ParseSceneYaml("sensor: {return_id: 0}").sensor.return_id, 0);
    // A number keeps its leading zeros' decimal meaning, as every YAML reader takes it.
    EXPECT_DOUBLE_EQ(ParseSceneYaml("hatch: {length_m: 020.5}").hatch.length_m, 20.5);
}

// Every fixed-size list refuses one element too few, one too many and none, naming the key with
// its path and the count it wants; exactly that count of numbers is read.
TEST(SimSceneYamlTest, ListsOfTheWrongLengthAreRefused) {
    struct Case {
        const char* before;  // the YAML up to the list
        const char* after;   // and after it
        const char* key;
        int count;
    };
    const std::vector<Case> cases = {
        {"hatch: {centre_xy_m: ", "}", "hatch.centre_xy_m", 2},
        {"cargo: {piles: [{centre_xy_m: ", "}]}", "cargo.piles[0].centre_xy_m", 2},
        {"cargo: {craters: [{}, {centre_xy_m: ", "}]}", "cargo.craters[1].centre_xy_m", 2},
        {"sensor: {vertical_angles_deg: ", "}", "sensor.vertical_angles_deg", 8},
        {"sensor: {dust_range_m: ", "}", "sensor.dust_range_m", 2},
        {"pt: {mount: {xyz_m: ", "}}", "pt.mount.xyz_m", 3},
        {"pt: {mount: {rpy_deg: ", "}}", "pt.mount.rpy_deg", 3},
        {"pt: {tilt_axis_offset_m: ", "}", "pt.tilt_axis_offset_m", 3},
        {"pt: {reply_delay_ms: ", "}", "pt.reply_delay_ms", 2},
        {"cycles: {motion: {step_xy_m: ", "}}", "cycles.motion.step_xy_m", 2},
        {"cycles: {motion: {drift_xy_m_per_cycle: ", "}}", "cycles.motion.drift_xy_m_per_cycle", 2},
        {"cycles: {grab: {size_m: ", "}}", "cycles.grab.size_m", 3},
        {"cycles: {grab: {centre_xy_m: ", "}}", "cycles.grab.centre_xy_m", 2},
        {"config_error: {mount_rpy_deg: ", "}", "config_error.mount_rpy_deg", 3},
    };
    const auto ones = [](int n) {
        std::string list = "[";
        for (int k = 0; k < n; ++k) {
            list += k == 0 ? "1" : ", 1";
        }
        return list + "]";
    };
    for (const Case& c : cases) {
        SCOPED_TRACE(c.key);
        const std::string want = std::string("s.yaml: '") + c.key +
                                 "' (line 1): expected a list of " + std::to_string(c.count) +
                                 " numbers";
        for (const int n : {0, c.count - 1, c.count + 1}) {
            const std::string yaml = c.before + ones(n) + c.after;
            EXPECT_EQ(ErrorOf(yaml), want) << yaml;
        }
        const std::string yaml = c.before + ones(c.count) + c.after;
        EXPECT_EQ(ErrorOf(yaml), "") << yaml;
    }
}

// A range or cross-field error found after reading points at the offending value's line; a field
// the file leaves out points at its nearest enclosing key in the file, and a rule broken by
// defaults alone says so.
TEST(SimSceneYamlTest, ValidationErrorsPointAtTheNearestLine) {
    // min and max both given: the line is the one of the key the rule names.
    EXPECT_EQ(ErrorOf("sensor:\n  min_range_m: 60\n  max_range_m: 50\n"),
              "s.yaml: 'sensor.max_range_m' (line 3): must be in (60, 1000], got 50");
    // floor_depth_m keeps its default 45, which is no longer below a 50 m coaming top.
    EXPECT_EQ(ErrorOf("name: x\nhatch: {depth_m: 50}\n"),
              "s.yaml: 'hatch.floor_depth_m' (line 2): must be in (50, 400], got 45");
    // 80° at 1 deg/s is 80 s, and 4 s back at 20 deg/s: the default 30 s period is too short,
    // and no key of 'cycles' is in the file.
    EXPECT_EQ(ErrorOf("pt: {speed_deg_s: 1}\n"),
              "s.yaml: 'cycles.period_s' (default value): must be in [84, 86400], got 30");
}

TEST(SimSceneYamlTest, SyntaxErrorsNameTheSourceAndLine) {
    std::string e = ErrorOf("name: a\nseed: 1\nhatch: {length_m: 1}}\n");
    EXPECT_EQ(e.rfind("s.yaml: YAML error at line 3: ", 0), 0U) << e;
    e = ErrorOf("name: a\nseed: 1\nhatch:\n  length_m: 1\n width_m: 2\n");
    EXPECT_EQ(e.rfind("s.yaml: YAML error at line 5: ", 0), 0U) << e;
}

/// A directory of its own under the system temp directory, removed with everything in it.
class SimSceneYamlFileTest : public ::testing::Test {
  protected:
    void SetUp() override {
        std::string pattern = (fs::temp_directory_path() / "scene_yaml_test.XXXXXX").string();
        ASSERT_NE(mkdtemp(pattern.data()), nullptr);
        dir_ = pattern;
    }
    void TearDown() override {
        std::error_code ec;
        fs::remove_all(dir_, ec);
    }
    std::string Write(const std::string& name, const std::string& text) {
        const fs::path path = dir_ / name;
        std::ofstream(path) << text;
        return path.string();
    }
    fs::path dir_;
};

// LoadSceneFile reads what ParseSceneYaml reads, and its messages name the file by its path.
TEST_F(SimSceneYamlFileTest, LoadsAFileAndNamesItInErrors) {
    const std::string good =
        Write("good.yaml", "name: from file\nseed: 42\nhatch:\n  yaw_deg: -1.5\n");
    const Scene s = LoadSceneFile(good);
    EXPECT_EQ(s.name, "from file");
    EXPECT_EQ(Diff(Flatten(s), DefaultsWith({{"seed", "42"}, {"hatch.yaw_deg", -1.5}})), "");

    const std::string bad = Write("bad.yaml", "seed: 42\nhatch:\n  yaw: 1\n");
    try {
        LoadSceneFile(bad);
        ADD_FAILURE() << "no error";
    } catch (const std::invalid_argument& e) {
        EXPECT_EQ(std::string(e.what()), bad + ": 'hatch.yaw' (line 3): unknown key");
    }

    const std::string absent = (dir_ / "absent.yaml").string();
    try {
        LoadSceneFile(absent);
        ADD_FAILURE() << "no error";
    } catch (const std::runtime_error& e) {
        EXPECT_EQ(std::string(e.what()), "cannot read scene file '" + absent + "'");
    }
    // A directory is no scene (an ifstream would open it and read nothing: the defaults).
    try {
        LoadSceneFile(dir_.string());
        ADD_FAILURE() << "no error";
    } catch (const std::runtime_error& e) {
        EXPECT_EQ(std::string(e.what()), "scene file '" + dir_.string() + "' is a directory");
    }
}

}  // namespace
}  // namespace hatch::sim
