// The config's key table (config_schema.hpp): every key reads back what the writer wrote, out of
// range values and unknown keys are refused with the key and its line, the table's defaults are
// the structs' defaults, and the documented config/hatchd.yaml shows every key at its default.
#include "config_schema.hpp"

#include "config.hpp"

#include "config_error.hpp"

#include <gtest/gtest.h>

#include <fstream>
#include <map>
#include <regex>
#include <set>
#include <sstream>

namespace hatch::daemon {
namespace {

const char* kGeofence = "geofence:\n  x_m: [-20, 20]\n  y_m: [-15, 15]\n  z_m: [20, 36]\n";

// A valid config where every key differs from its default.
const char* kVaried = R"(
lidar:
  transport: udp
  host: sensor.local
  port: 4200
  connect_timeout_ms: 1500
  silence_timeout_ms: 900
  backoff_initial_ms: 150
  backoff_max_ms: 6000
  receive_buffer_bytes: 1048576
  udp: {bind: 127.0.0.1, port: 4300, receive_buffer_bytes: 2097152}
  returns: all
  min_range_m: 0.5
  max_range_m: 300.25
  vertical_angles_deg: [-18.5, -15.5, -12.5, -9.5, -6.5, -3.25, 0.125, 3.5]
  mount: {xyz_m: [0.1, -0.2, 0.3], rpy_deg: [0.5, 89.5, -1.25], sigma_deg: 0.05}
pt:
  link: rtu
  tcp: {host: 10.1.2.3, port: 1502}
  rtu: {device: /dev/ttyS3, baud: 115200, parity: E, data_bits: 7, stop_bits: 2, rs485: true}
  unit_id: 7
  poll_rate_hz: 40.5
  response_timeout_ms: 120.5
  max_consecutive_timeouts: 5
  reconnect_min_ms: 60
  reconnect_max_ms: 700
  stale_after_ms: 250
  frozen_polls: 12
  latency_ms: 12.25
  latency_sigma_ms: 0.75
  max_gap_ms: 110
  max_extrapolation_ms: 25
  pan_max_speed_deg_s: 55.5
  tilt_max_speed_deg_s: 45.25
  tilt_range_deg: [-80.5, 85]
  tilt_axis_offset_m: [0.01, 0.02, -0.03]
  position_tolerance_deg: 0.2
  travel_speed_deg_s: 15.5
  use_in_position_bit: false
  registers:
    max_read_registers: 100
    max_gap_registers: 8
    signals:
      pan_pos: {table: input, address: 100, type: int32, word_order: little, byte_order: big,
                scale: 0.001, offset_deg: 1.5, invert: true, wrap_deg: [-180.0, 180.0]}
      tilt_pos: {table: input, address: 102, type: int32, scale: 0.01}
      moving: {table: holding, address: 110, type: uint16, bit: 3, active_high: false}
      pan_target: {table: holding, address: 120, type: int32, scale: 0.01,
                   limits_deg: [-170.0, 170.0]}
      tilt_target: {table: holding, address: 122, type: int32, scale: 0.01,
                    limits_deg: [-70.0, 70.0]}
      platform_x: {table: holding, address: 130, type: int32, scale: 0.001, offset_m: 2.5}
      platform_y: {table: holding, address: 132, type: int32, scale: 0.001, invert: true}
scan:
  mode: circular
  trigger: command
  from_deg: 10
  to_deg: 100.5
  speed_deg_s: 6.5
  hold_deg: 20.5
  pause_s: 1.5
  bidirectional: true
  min_sweep_deg: 12.5
  start_speed_deg_s: 1.5
  stop_speed_deg_s: 0.25
  confirm_samples: 3
  max_scan_s: 100
  max_sample_gap_s: 0.75
  speed_tolerance: 0.4
  max_lost_fraction: 0.3
  max_hole_deg: 2.5
  park_deg: [15.0, 30.0]
geofence: {x_m: [-21.5, 22], y_m: [-14, 16.5], z_m: [19, 35.5]}
hatch:
  cell_size_m: 0.06
  blur_cells: 2
  gap_cells: 4
  wall_depth_m: 0.6
  shallow_wall_depth_m: 0.0
  hough_half_range_deg: 6.5
  theta_step_rad: 0.0025
  min_edge_length_x_m: 4.5
  min_edge_length_y_m: 3.5
  max_edge_gap_m: 0.6
  max_length_x_m: 38
  max_width_y_m: 28
  min_length_x_m: 1.5
  min_width_y_m: 1.25
  hough_min_fill: 0.35
  nms_theta_bins: 4
  nms_rho_cells: 2
  max_candidates: 32
  suppress_duplicate_lines: false
  edge_method: nearest
  refine_band_cells: 4
  safety_margin_m: 0.2
  margin_sigma_factor: 2.5
  track_window: false
  known_length_x_m: 20.5
  known_width_y_m: 12.5
  full_hatch_every_cycle: true
  rectangle_fit: false
  wall_straightness_m: 0.02
  track_cycles: false
  acceptance: {enabled: false, min_expected_fraction: 0.25, min_segment_m: 0.7,
               min_confidence: 0.6, gate_sigmas: 3.5, gate_floor_m: 0.12,
               gate_floor_theta_deg: 0.75, check_tops: false, top_tolerance_m: 0.35,
               last_wall_fraction: 0.15, max_overrun_m: 1.5}
  memory_budget_mib: 128.5
result: {max_corner_sigma_m: 0.06, max_carried_cycles: 4, max_size_jump_m: 0.4,
         allow_inferred: true}
world:
  yaw_deg: 1.5
  platform: {source: json, xyz_m: [100, 20.5, -1], max_age_s: 2.5, max_motion_m: 0.1,
             max_speed_m_s: 12.5}
server:
  enabled: false
  bind: 0.0.0.0
  port: 5555
  max_clients: 20
  max_control_clients: 3
  max_line_bytes: 70000
  client_queue_lines: 300
  history_cycles: 150
  control_token: s3cret-token
  max_requests_per_s: 40.5
  first_request_timeout_s: 12.5
  idle_timeout_s: 250
  tcp_keepalive_s: 45
  auth_log_interval_s: 20
plc:
  modbus: {enabled: true, bind: 0.0.0.0, port: 1503, unit_id: 9, word_order: little,
           allow_control: true, max_clients: 4, idle_timeout_s: 30, frame_timeout_s: 2}
http:
  enabled: true
  bind: 127.0.0.2
  port: 8081
  static_dir: /var/tmp/hatchd-web
  control_token: "page token: 1"
  allowed_host_names: [hatchd.local, crane-7]
  max_connections: 40
  max_event_clients: 10
  max_header_bytes: 9000
  max_body_bytes: 5000
  request_timeout_s: 9.5
  write_timeout_s: 8.5
  event_queue_bytes: 3000000
  event_keepalive_s: 14.5
  max_static_bytes: 5000000
  view: {max_top_pixels: 50000, max_side_pixels: 17000, max_image_pixels: 600000,
         max_bytes: 120000}
record:
  ring: {enabled: true, dir: /var/tmp/ring-test, max_minutes: 5.5, max_mib: 2048,
         segment_mib: 8, saved_max_mib: 4096, save_on_not_found: true, save_on_fault: false,
         trigger_after_s: 5, trigger_min_interval_s: 120}
log: {level: debug, sink: journal, warn_interval_s: 5, debug_images: true,
      debug_dir: /var/tmp/dbg}
)";

const auto& ErrorOf = test::ConfigErrorOf;

// `path: value` as nested block YAML ("a.b.c" → "a:\n  b:\n    c: value\n"): the value is on
// the line numbered the path's depth.
std::string Nested(const std::string& path, const std::string& value) {
    std::string out, indent;
    std::size_t from = 0;
    for (std::size_t dot = path.find('.'); dot != std::string::npos; dot = path.find('.', from)) {
        out += indent + path.substr(from, dot - from) + ":\n";
        indent += "  ";
        from = dot + 1;
    }
    return out + indent + path.substr(from) + ": " + value + "\n";
}

int Depth(const std::string& path) {
    return static_cast<int>(std::count(path.begin(), path.end(), '.')) + 1;
}

DaemonConfig Defaults() {
    return ParseConfig(kGeofence, "defaults");
}

TEST(ConfigSchema, TheVariedConfigChangesEveryKey) {
    // Without this the round trip below could pass on keys the writer or reader ignore.
    const DaemonConfig varied = ParseConfig(kVaried, "varied");
    const DaemonConfig def = Defaults();
    for (const ConfigKey& k : ConfigKeys()) {
        EXPECT_FALSE(k.same(varied, def)) << k.path << " keeps its default in kVaried";
    }
}

TEST(ConfigSchema, EveryKeyRoundTripsThroughTheWriter) {
    const DaemonConfig varied = ParseConfig(kVaried, "varied");
    ConfigYamlWriter all(varied);
    for (const ConfigKey& k : ConfigKeys()) {
        all.Add(k);
    }
    const std::string text = all.Yaml();
    const DaemonConfig back = ParseConfig(text, "written");
    for (const ConfigKey& k : ConfigKeys()) {
        EXPECT_TRUE(k.same(varied, back)) << k.path << " in\n" << text;
    }
    // One key at a time: just that key differs from the defaults when read back, but for the
    // keys that follow it (the park pose is the sweep's start until set) ...
    const std::map<std::string, std::set<std::string>> follows = {
        {"lidar.port", {"lidar.udp.port"}},
        {"scan.mode", {"scan.park_deg"}},
        {"scan.from_deg", {"scan.park_deg"}},
        {"scan.hold_deg", {"scan.park_deg"}}};
    // ... and the keys another key's rule refuses alone: a sweep end the default PT limits
    // refuse, half a known hatch size, debug images without their folder.
    const std::set<std::string> not_alone = {"scan.to_deg", "hatch.known_length_x_m",
                                             "hatch.known_width_y_m", "log.debug_images"};
    const DaemonConfig def = Defaults();
    std::set<std::string> refused;
    for (const ConfigKey& k : ConfigKeys()) {
        if (k.required) {
            continue;
        }
        ConfigYamlWriter one(varied);
        one.Add(k);
        const std::string single = one.Yaml();
        // A line a section, but a section of plain values inside another is one line.
        EXPECT_LE(std::count(single.begin(), single.end(), '\n'), Depth(k.path)) << single;
        EXPECT_NE(single.find(std::string(k.Leaf()) + ": "), std::string::npos) << single;
        DaemonConfig read;
        try {
            read = ParseConfig(single + kGeofence, "one");
        } catch (const ConfigError& e) {
            EXPECT_NE(std::string(e.what()).find(k.Leaf()), std::string::npos) << e.what();
            refused.insert(k.path);
            continue;
        }
        EXPECT_TRUE(k.same(read, varied)) << single;
        const auto f = follows.find(k.path);
        for (const ConfigKey& other : ConfigKeys()) {
            if (&other == &k || other.required) {
                continue;
            }
            const bool moves = f != follows.end() && f->second.count(other.path) != 0;
            EXPECT_EQ(other.same(read, def), !moves) << k.path << " and " << other.path;
        }
    }
    EXPECT_EQ(refused, not_alone);
}

TEST(ConfigSchema, TheWriterNestsSectionsOnceInTableOrder) {
    DaemonConfig c = Defaults();
    c.hatch.memory_budget_bytes = std::size_t{96} << 20;
    c.hatch.cell_size_m = 0.1;
    c.estimator.result.allow_inferred = true;
    c.lidar.mount_rpy_deg = {0.0, 89.7, 0.25};
    c.lidar.points.return_selection = m8::ReturnSelection::kReturn0;
    c.lidar.decoder.return_selection = m8::ReturnSelection::kReturn0;
    c.pt.track.latency_ns = 37'000'000;
    c.http.allowed_host_names = {"a.example"};
    c.pt.poller.tcp.host = "10.0.0.3";
    c.pt.poller.tcp.port = 1502;
    ConfigYamlWriter w(c);
    // Added out of order: the table decides; hatch.memory_budget_mib follows result in the
    // table, yet hatch is opened once; a section of plain values inside another is one line,
    // one with a list is not.
    w.Add(c.hatch.memory_budget_bytes)
        .Add(c.estimator.result.allow_inferred)
        .Add(c.hatch.cell_size_m)
        .Add(c.pt.track.latency_ns)
        .Add(c.lidar.mount_rpy_deg)
        .Add(c.lidar.decoder.return_selection)
        .Add(c.http.allowed_host_names)
        .Add(c.pt.poller.tcp.port)
        .Add(c.pt.poller.tcp.host);
    EXPECT_EQ(w.Yaml(10),
              "lidar:\n"
              "  returns: \"0\"\n"
              "  mount:\n"
              "    rpy_deg: [0, 89.7, 0.25]\n"
              "pt:\n"
              "  tcp: {host: 10.0.0.3, port: 1502}\n"
              "  latency_ms: 37\n"
              "hatch:\n"
              "  cell_size_m: 0.1\n"
              "  memory_budget_mib: 96\n"
              "result:\n"
              "  allow_inferred: true\n"
              "http:\n"
              "  allowed_host_names: [a.example]\n");
}

TEST(ConfigSchema, TheWriterRefusesAFieldNoKeySets) {
    const DaemonConfig c = Defaults();
    ConfigYamlWriter w(c);
    w.Add(c.lidar.tcp.read_chunk_bytes);  // a module setting the file does not expose
    EXPECT_THROW((void)w.Yaml(), std::logic_error);
    // A struct shares its address with its first member: the type tells them apart.
    ConfigYamlWriter scan(c);
    scan.Add(c.scan);
    EXPECT_NE(scan.Yaml().find("park_deg"), std::string::npos);
    EXPECT_EQ(scan.Yaml().find("mode"), std::string::npos);
}

TEST(ConfigSchema, OutOfRangeValuesNameTheKeyAndTheLine) {
    int checked = 0;
    for (const ConfigKey& k : ConfigKeys()) {
        const KeyRange& r = k.range;
        if (r.check == RangeCheck::kNone || std::string_view(k.path) == "http.allowed_host_names") {
            continue;
        }
        // Just past the bound (an integer when the bound is one, so integer keys see a number
        // they can take).
        const double past = std::isfinite(r.hi) ? std::floor(r.hi) + 1.0 : r.lo - 1.0;
        std::ostringstream v;
        v.precision(17);
        v << past;
        const std::string e = ErrorOf(Nested(k.path, v.str()) + kGeofence);
        const std::string where =
            std::string(k.path) + " (line " + std::to_string(Depth(k.path)) + ")";
        EXPECT_NE(e.find(where), std::string::npos) << k.path << " = " << v.str() << ": " << e;
        ++checked;
    }
    EXPECT_GE(checked, 40);
    // The message of a range checked after reading says what the range is.
    EXPECT_EQ(ErrorOf(Nested("lidar.mount.sigma_deg", "6") + kGeofence),
              "test.yaml: lidar.mount.sigma_deg (line 3): must be in [0, 5] degrees");
    EXPECT_EQ(ErrorOf(Nested("hatch.memory_budget_mib", "0") + kGeofence),
              "test.yaml: hatch.memory_budget_mib (line 2): must be in (0, 4096]");
    EXPECT_EQ(ErrorOf(Nested("server.max_requests_per_s", "0.05") + kGeofence),
              "test.yaml: server.max_requests_per_s (line 2): out of range [0.1, 10000]: 0.05");
}

TEST(ConfigSchema, UnknownKeysAreRefusedInEverySection) {
    std::set<std::string> sections;
    for (const ConfigKey& k : ConfigKeys()) {
        const std::string path(k.path);
        sections.insert(path.substr(0, path.rfind('.')));
    }
    sections.insert("");
    for (const std::string& s : sections) {
        const std::string path = s.empty() ? "zz_unknown" : s + ".zz_unknown";
        // The geofence is required: its unknown key goes into the one geofence section.
        const bool fence = s == "geofence";
        const std::string text =
            fence ? std::string(kGeofence) + "  zz_unknown: 1\n" : Nested(path, "1") + kGeofence;
        const int line = fence ? 5 : Depth(path);
        const std::string e = ErrorOf(text);
        EXPECT_EQ(e, "test.yaml: unknown key '" + path + "' (line " + std::to_string(line) + ")");
    }
    EXPECT_GE(sections.size(), 17u);
}

TEST(ConfigSchema, DefaultsAreTheStructDefaults) {
    const DaemonConfig def = Defaults();
    const DaemonConfig raw;
    for (const ConfigKey& k : ConfigKeys()) {
        if (k.required) {
            EXPECT_EQ(k.default_yaml, nullptr) << k.path;
            continue;
        }
        // The page's folder is resolved where hatchd is installed; every other default is the
        // struct's own.
        if (std::string_view(k.path) != "http.static_dir") {
            EXPECT_TRUE(k.same(raw, def)) << k.path << ": an absent key is not the struct's";
        }
        if (k.default_yaml == nullptr) {
            continue;  // follows other keys (doc): the documented-file test below checks it
        }
        const DaemonConfig given = ParseConfig(Nested(k.path, k.default_yaml) + kGeofence, "d");
        EXPECT_TRUE(k.same(given, def)) << k.path << ": the table's default " << k.default_yaml;
    }
}

TEST(ConfigSchema, UnitsAreInTheKeyNames) {
    const std::map<std::string, std::string> suffix = {
        {"m", "_m"},     {"deg", "_deg"}, {"deg/s", "_deg_s"}, {"m/s", "_m_s"},
        {"ms", "_ms"},   {"s", "_s"},     {"Hz", "_hz"},       {"bytes", "_bytes"},
        {"MiB", "_mib"}, {"rad", "_rad"}, {"min", "_minutes"}, {"1/s", "_per_s"}};
    for (const ConfigKey& k : ConfigKeys()) {
        const std::string leaf = k.Leaf();
        EXPECT_FALSE(std::string(k.doc).empty()) << k.path;
        if (std::string(k.unit).empty()) {
            for (const auto& [unit, end] : suffix) {
                EXPECT_FALSE(leaf.size() > end.size() &&
                             leaf.compare(leaf.size() - end.size(), end.size(), end) == 0)
                    << k.path << " reads like " << unit << " but the table gives no unit";
            }
            continue;
        }
        ASSERT_EQ(suffix.count(k.unit), 1u) << k.path << ": unit " << k.unit;
        const std::string& end = suffix.at(k.unit);
        EXPECT_TRUE(leaf.size() > end.size() &&
                    leaf.compare(leaf.size() - end.size(), end.size(), end) == 0)
            << k.path << " (" << k.unit << ")";
    }
}

// config/hatchd.yaml: every key is there, set or shown in a comment ("  # park_deg: [0, -5]"),
// at its default as resolved.
TEST(ConfigSchema, TheDocumentedFileShowsEveryKeyAtItsDefault) {
    const std::string path = std::string(HATCH_TEST_DATA_DIR) + "/../../config/hatchd.yaml";
    std::ifstream in(path);
    ASSERT_TRUE(in) << path;
    std::stringstream ss;
    ss << in.rdbuf();
    const std::string text = ss.str();
    const YAML::Node doc = YAML::Load(text);
    const DaemonConfig file = ParseConfig(text, path);
    const DaemonConfig def = Defaults();
    for (const ConfigKey& k : ConfigKeys()) {
        // Present: the path's nodes exist in the file.
        bool present = true;
        std::vector<YAML::Node> chain{doc};
        std::string rest = k.path;
        for (std::size_t dot = 0; present && !rest.empty();) {
            dot = rest.find('.');
            const std::string part = rest.substr(0, dot);
            present = chain.back().IsMap() && chain.back()[part].IsDefined();
            if (present) {
                chain.push_back(chain.back()[part]);
            }
            rest = dot == std::string::npos ? "" : rest.substr(dot + 1);
        }
        if (k.required) {
            EXPECT_TRUE(present) << k.path;
            continue;
        }
        if (present) {
            EXPECT_TRUE(k.same(file, def)) << k.path << " is documented at another value";
            continue;
        }
        const std::regex commented("\\n *# *" + std::string(k.Leaf()) + ": *([^#\\n]*[^ #\\n])");
        std::smatch m;
        ASSERT_TRUE(std::regex_search(text, m, commented)) << k.path << " is not documented";
        const DaemonConfig shown = ParseConfig(Nested(k.path, m[1]) + kGeofence, "comment");
        if (std::string_view(k.path) == "lidar.vertical_angles_deg") {
            // Shown rounded to a thousandth of a degree ("i.e. about").
            for (std::size_t i = 0; i < m8::kLasers; ++i) {
                EXPECT_NEAR(shown.lidar.points.vertical_angles_rad[i],
                            def.lidar.points.vertical_angles_rad[i], 1e-3 * 3.1416 / 180.0);
            }
        } else {
            EXPECT_TRUE(k.same(shown, def)) << k.path << " is shown at another value";
        }
    }
}

}  // namespace
}  // namespace hatch::daemon
