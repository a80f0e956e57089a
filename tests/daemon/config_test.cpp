#include "config.hpp"
#include "../core/enum_table_check.hpp"
#include "config_schema.hpp"
#include "notify.hpp"
#include "plc_registers.hpp"
#include "scan_controller.hpp"

#include "yaml_reader.hpp"

#include "config_error.hpp"

#include <gtest/gtest.h>

#include <fstream>
#include <sstream>

namespace hatch::daemon {
namespace {

const char* kMinimal = R"(
geofence:
  x_m: [-20, 20]
  y_m: [-15, 15]
  z_m: [20, 36]
)";

// The error message for a config text, or "" when it loads.
const auto& ErrorOf = test::ConfigErrorOf;

TEST(Config, TheDocumentedFileIsTheDefaults) {
    const std::string path = std::string(HATCH_TEST_DATA_DIR) + "/../../config/hatchd.yaml";
    const DaemonConfig doc = LoadConfig(path);
    const DaemonConfig def = ParseConfig(kMinimal, "minimal");
    // Every resolved value of the documented file equals the built-in default.
    std::string a = DescribeConfig(doc), b = DescribeConfig(def);
    EXPECT_EQ(a, b);
}

// check-config's output explains each key from the key table: its unit, its doc line and its
// range, as YAML comments the reader skips.
TEST(Config, TheResolvedValuesCarryTheTablesUnitDocAndRange) {
    const std::string d = DescribeConfig(ParseConfig(kMinimal, "minimal"));
    const ConfigKey* sigma = FindConfigKey("lidar.mount.sigma_deg");
    ASSERT_NE(sigma, nullptr);
    const std::string line =
        std::string("    sigma_deg: 0  # [deg] ") + sigma->doc + "; " + sigma->range.Text() + "\n";
    EXPECT_NE(d.find(line), std::string::npos) << d;
    const ConfigKey* link = FindConfigKey("pt.link");
    ASSERT_NE(link, nullptr);
    EXPECT_NE(d.find(std::string("  link: tcp  # ") + link->doc + "\n"), std::string::npos);
    // A section header is no key: no comment.
    EXPECT_NE(d.find("\n  mount:\n"), std::string::npos);
}

TEST(Config, ResolvedValuesRoundTrip) {
    const std::string text = std::string(kMinimal) + R"(
lidar: {host: 10.0.0.9, returns: all, mount: {rpy_deg: [0, 90, 5], sigma_deg: 0.05}}
pt: {link: rtu, rtu: {device: /dev/ttyS3, baud: 115200, parity: E}, latency_ms: 12.5,
     latency_sigma_ms: 0.7}
hatch: {cell_size_m: 0.1, min_edge_length_y_m: 2.0, shallow_wall_depth_m: 0.3}
scan: {mode: circular, trigger: command}
world: {yaw_deg: 1.5, platform: {source: json, xyz_m: [100, 20, 0]}}
server: {port: 5555, control_token: s3cret}
)";
    const DaemonConfig c = ParseConfig(text, "t");
    EXPECT_EQ(c.lidar.tcp.host, "10.0.0.9");
    EXPECT_EQ(c.lidar.points.return_selection, m8::ReturnSelection::kAll);
    EXPECT_EQ(c.pt.poller.link, pt::LinkKind::kRtu);
    EXPECT_EQ(c.pt.poller.rtu.parity, 'E');
    EXPECT_EQ(c.pt.track.latency_ns, 12'500'000);
    EXPECT_DOUBLE_EQ(c.lidar.mount_sigma_deg, 0.05);
    EXPECT_DOUBLE_EQ(c.pt.latency_sigma_ms, 0.7);
    EXPECT_DOUBLE_EQ(c.hatch.shallow_wall_depth_m, 0.3);
    EXPECT_DOUBLE_EQ(c.hatch.cell_size_m, 0.1);
    EXPECT_EQ(c.scan.segmenter.axis, ScanAxis::kPan);
    EXPECT_EQ(c.server.control_token, "s3cret");
    EXPECT_NEAR(c.PlatformTransform().yaw_rad, 1.5 * 3.14159265358979 / 180, 1e-12);
    // What check-config prints loads back to the same values (the token is not echoed).
    const DaemonConfig again = ParseConfig(DescribeConfig(c), "described");
    EXPECT_EQ(DescribeConfig(again), DescribeConfig(c));
}

TEST(Config, UnknownKeysAreErrorsWithTheirLine) {
    const std::string e = ErrorOf(std::string(kMinimal) + "lidar:\n  hots: 1.2.3.4\n");
    EXPECT_NE(e.find("unknown key 'lidar.hots'"), std::string::npos) << e;
    EXPECT_NE(e.find("line 7"), std::string::npos) << e;
    EXPECT_NE(ErrorOf(std::string(kMinimal) + "lidr: {}\n").find("unknown key 'lidr'"),
              std::string::npos);
    EXPECT_NE(ErrorOf(std::string(kMinimal) + "pt: {registers: {signals: {pan: {}}}}\n")
                  .find("pt.registers.signals.pan"),
              std::string::npos);
}

TEST(Config, WrongTypesNameTheKey) {
    auto has = [](const std::string& text, const std::string& what) {
        const std::string e = ErrorOf(std::string(kMinimal) + text);
        EXPECT_NE(e.find(what), std::string::npos) << "for " << text << ": " << e;
    };
    has("lidar: {port: abc}\n", "lidar.port");
    has("lidar: {port: 70000}\n", "out of range");
    has("hatch: {cell_size_m: [1, 2]}\n", "hatch.cell_size_m");
    has("hatch: {cell_size_m: fast}\n", "expected a number");
    has("server: {enabled: maybe}\n", "expected true or false");
    has("scan: {mode: zigzag}\n", "expected one of swipe, circular");
    has("lidar: {mount: {xyz_m: [1, 2]}}\n", "lidar.mount.xyz_m");
    has("lidar: 5\n", "expected a mapping");
    EXPECT_NE(ErrorOf("geofence: {x_m: [5, 1], y_m: [-1, 1], z_m: [1, 2]}\n").find("min < max"),
              std::string::npos);
}

TEST(Config, ImpossibleValuesNameTheKey) {
    auto has = [](const std::string& text, const std::string& what) {
        const std::string e = ErrorOf(std::string(kMinimal) + text);
        EXPECT_NE(e.find(what), std::string::npos) << "for " << text << ": " << e;
    };
    has("hatch: {cell_size_m: 0}\n", "cell_size_m");
    has("hatch: {cell_size_m: 0.02}\n", "MiB");
    has("hatch: {hough_half_range_deg: 50}\n", "hough_half_range_deg");
    has("server: {max_clients: 0}\n", "server.max_clients");
    has("lidar: {min_range_m: 10, max_range_m: 5}\n", "lidar");
    has("pt: {poll_rate_hz: 0}\n", "pt");
    has("pt: {registers: {signals: {pan_pos: {address: 0}}}}\n", "tilt");  // no tilt signal
    has("scan: {speed_deg_s: -1}\n", "scan.speed_deg_s");
    has("lidar: {mount: {sigma_deg: -0.1}}\n", "lidar.mount.sigma_deg");
    has("pt: {latency_sigma_ms: 2000}\n", "pt.latency_sigma_ms");
    has("hatch: {shallow_wall_depth_m: -0.5}\n", "shallow_wall_depth_m");
}

TEST(Config, MissingRequiredKeyAndBrokenYaml) {
    EXPECT_NE(ErrorOf("lidar: {}\n").find("geofence.x_m"), std::string::npos);
    EXPECT_NE(ErrorOf("geofence: {x_m: [1, 2]\n").find("not valid YAML"), std::string::npos);
    EXPECT_NE(ErrorOf("").find("geofence"), std::string::npos);
    try {
        (void)LoadConfig("/nonexistent/hatchd.yaml");
        FAIL();
    } catch (const ConfigError& e) {
        EXPECT_NE(std::string(e.what()).find("/nonexistent/hatchd.yaml"), std::string::npos);
    }
}

TEST(Config, AutoTriggerNeedsWritableTargets) {
    const std::string text = std::string(kMinimal) + R"(
pt:
  registers:
    signals:
      pan_pos: {table: input, address: 0, type: int32, scale: 0.01}
      tilt_pos: {table: input, address: 2, type: int32, scale: 0.01}
)";
    EXPECT_NE(ErrorOf(text).find("scan.trigger"), std::string::npos) << ErrorOf(text);
    EXPECT_EQ(ErrorOf(text + "scan: {trigger: command}\n"), "");
}

// hatch.track_window (on by default) turns the track-narrowed line search off.
TEST(Config, TrackWindowIsAHatchKey) {
    EXPECT_TRUE(ParseConfig(kMinimal, "t").hatch.track_window.enabled);
    const DaemonConfig off =
        ParseConfig(std::string(kMinimal) + "hatch: {track_window: false}\n", "t");
    EXPECT_FALSE(off.hatch.track_window.enabled);
    EXPECT_NE(DescribeConfig(off).find("track_window: false"), std::string::npos);
    const std::string e = ErrorOf(std::string(kMinimal) + "hatch: {track_window: maybe}\n");
    EXPECT_NE(e.find("track_window"), std::string::npos) << e;
}

// The exactly full hatch's size from the drawings: both or neither, within the size bounds.
TEST(Config, KnownHatchSizeIsBothOrNeither) {
    const DaemonConfig c = ParseConfig(
        std::string(kMinimal) + "hatch: {known_length_x_m: 23.75, known_width_y_m: 15.3}\n", "t");
    EXPECT_DOUBLE_EQ(c.hatch.known_length_x_m, 23.75);
    EXPECT_DOUBLE_EQ(c.hatch.known_width_y_m, 15.3);
    EXPECT_FALSE(c.hatch.full_hatch_every_cycle);
    const std::string e = ErrorOf(std::string(kMinimal) + "hatch: {known_length_x_m: 23.75}\n");
    EXPECT_NE(e.find("known_length_x_m"), std::string::npos) << e;
}

TEST(Config, ModbusPlatformNeedsItsRegisters) {
    const std::string modbus = "world: {platform: {source: modbus, max_age_s: 0.5}}\n";
    const std::string e = ErrorOf(std::string(kMinimal) + modbus);
    EXPECT_NE(e.find("world.platform.source"), std::string::npos) << e;
    EXPECT_NE(e.find("platform_x and platform_y"), std::string::npos) << e;

    // The default map plus the platform in mm (x, y) and an offset in metres on y.
    const std::string map = R"(
pt:
  registers:
    signals:
      pan_pos: {address: 0, type: int32, scale: 0.01, wrap_deg: [0, 360]}
      tilt_pos: {address: 2, type: int32, scale: 0.01}
      pan_target: {address: 10, type: int32, scale: 0.01, limits_deg: [0, 359.99]}
      tilt_target: {address: 12, type: int32, scale: 0.01, limits_deg: [-60, 60]}
      platform_x: {address: 20, type: int32, scale: 0.001}
      platform_y: {address: 22, type: int32, scale: 0.001, offset_m: 250}
)";
    const std::string text = std::string(kMinimal) + map +
                             "world: {platform: {source: modbus, xyz_m: [0, 0, 3.5], "
                             "max_age_s: 0.5, max_motion_m: 0.1, max_speed_m_s: 6}}\n";
    const DaemonConfig c = ParseConfig(text, "t");
    EXPECT_EQ(c.world.platform_source, PlatformSource::kModbus);
    EXPECT_EQ(c.world.platform_track.max_age_ns, 500'000'000);
    EXPECT_DOUBLE_EQ(c.world.platform_track.max_motion_m, 0.1);
    EXPECT_DOUBLE_EQ(c.world.platform_track.max_speed_m_s, 6.0);
    EXPECT_TRUE(c.pt.registers[pt::Signal::kPlatformY].enabled);
    EXPECT_DOUBLE_EQ(c.pt.registers[pt::Signal::kPlatformY].offset, 250.0);
    // check-config's output loads back to the same.
    const DaemonConfig again = ParseConfig(DescribeConfig(c), "described");
    EXPECT_EQ(DescribeConfig(again), DescribeConfig(c));
    EXPECT_NE(DescribeConfig(c).find("offset_m: 250"), std::string::npos);

    // Angles' keys are not a platform signal's: offset_deg and limits_deg are unknown there.
    std::string wrong = text;
    wrong.replace(wrong.find("offset_m: 250"), 13, "offset_deg: 250");
    EXPECT_NE(ErrorOf(wrong).find("unknown key 'pt.registers.signals.platform_y.offset_deg'"),
              std::string::npos)
        << ErrorOf(wrong);
    EXPECT_NE(ErrorOf(std::string(kMinimal) + "world: {platform: {max_motion_m: 0}}\n")
                  .find("world.platform.max_motion_m"),
              std::string::npos);
    EXPECT_NE(ErrorOf(std::string(kMinimal) + "world: {platform: {max_age_s: 0}}\n")
                  .find("world.platform.max_age_s"),
              std::string::npos);
}

// A second `server:` block used to be dropped without a word (yaml-cpp keeps the first), leaving
// the control token empty while check-config said "valid".
TEST(Config, DuplicateKeysAreErrorsNamingBothLines) {
    const std::string twice = std::string(kMinimal) +
                              "server:\n  port: 4243\n"              // lines 6-7
                              "server:\n  control_token: s3cret\n";  // lines 8-9
    const std::string e = ErrorOf(twice);
    EXPECT_NE(e.find("duplicate key 'server' at line 8 (first at line 6)"), std::string::npos) << e;
    // Inside one block, and deeper down.
    const std::string inner =
        std::string(kMinimal) + "server:\n  control_token: a\n  port: 1\n  control_token: b\n";
    const std::string ei = ErrorOf(inner);
    EXPECT_NE(ei.find("duplicate key 'server.control_token' at line 9 (first at line 7)"),
              std::string::npos)
        << ei;
    const std::string deep =
        std::string(kMinimal) +
        "pt:\n  registers:\n    signals:\n      pan_pos: {address: 0, address: 4}\n";
    EXPECT_NE(ErrorOf(deep).find("'pt.registers.signals.pan_pos.address' at line 9"),
              std::string::npos)
        << ErrorOf(deep);
    // The same key in two different blocks is no duplicate.
    EXPECT_EQ(ErrorOf(std::string(kMinimal) + "lidar: {port: 1}\npt: {tcp: {port: 2}}\n"), "");
}

// Addresses a socket binds must be IP literals (a name would be whatever the resolver says at
// start, or nothing: `run` then failed with exit 2 and no line).
TEST(Config, BindAddressesAreIpLiteralsWithTheirLine) {
    for (const char* bad : {"not-an-ip", "localhost", "127.0.0.1:80", "1.2.3", ""}) {
        const std::string text = std::string(kMinimal) + "server:\n  bind: '" + bad + "'\n";
        const std::string e = ErrorOf(text);
        EXPECT_NE(e.find("server.bind (line 7)"), std::string::npos) << bad << ": " << e;
        EXPECT_NE(e.find("address literal"), std::string::npos) << e;
    }
    EXPECT_EQ(ErrorOf(std::string(kMinimal) + "server: {bind: '::1'}\n"), "");
    EXPECT_EQ(ErrorOf(std::string(kMinimal) + "server: {bind: 0.0.0.0}\n"), "");
    EXPECT_NE(ErrorOf(std::string(kMinimal) + "lidar: {udp: {bind: any}}\n").find("lidar.udp.bind"),
              std::string::npos);
    EXPECT_NE(ErrorOf(std::string(kMinimal) + "plc: {modbus: {bind: plc.local}}\n")
                  .find("plc.modbus.bind"),
              std::string::npos);
    // Peers may be names (they are resolved at each connect), but well-formed ones.
    EXPECT_EQ(ErrorOf(std::string(kMinimal) + "lidar: {host: m8-1.site}\n"), "");
    EXPECT_NE(ErrorOf(std::string(kMinimal) + "lidar: {host: 'not an ip!'}\n").find("lidar.host"),
              std::string::npos);
    EXPECT_NE(ErrorOf(std::string(kMinimal) + "pt: {tcp: {host: '-bad-'}}\n").find("pt.tcp.host"),
              std::string::npos);
}

// Every count and size that costs memory has an upper bound, named with its line.
TEST(Config, CountsThatCostMemoryHaveUpperBounds) {
    auto has = [](const std::string& text, const std::string& what) {
        const std::string e = ErrorOf(std::string(kMinimal) + text);
        EXPECT_NE(e.find(what), std::string::npos) << "for " << text << ": " << e;
        EXPECT_NE(e.find("(line 6)"), std::string::npos) << "for " << text << ": " << e;
    };
    has("server: {history_cycles: 2001}\n", "server.history_cycles");
    has("server: {client_queue_lines: 4097}\n", "server.client_queue_lines");
    has("server: {max_clients: 1025}\n", "server.max_clients");
    has("server: {max_control_clients: 17}\n", "server.max_control_clients");
    has("server: {max_line_bytes: 20000000}\n", "server.max_line_bytes");
    has("server: {max_requests_per_s: 1e9}\n", "server.max_requests_per_s");
    has("lidar: {receive_buffer_bytes: 1000000000}\n", "lidar.receive_buffer_bytes");
    has("lidar: {udp: {receive_buffer_bytes: 1000000000}}\n", "lidar.udp.receive_buffer_bytes");
    has("hatch: {max_candidates: 100000}\n", "hatch.max_candidates");
    has("hatch: {memory_budget_mib: 5000}\n", "hatch.memory_budget_mib");
    has("plc: {modbus: {max_clients: 65}}\n", "plc.modbus.max_clients");
    has("plc: {modbus: {unit_id: 0}}\n", "plc.modbus.unit_id");
    has("server: {idle_timeout_s: 0}\n", "server.idle_timeout_s");
    EXPECT_EQ(ErrorOf(std::string(kMinimal) + "server: {history_cycles: 2000}\n"), "");
}

// The budget error names the key to raise and the lines that make the grids that big.
TEST(Config, MemoryBudgetErrorNamesTheBudgetTheGeofenceAndTheCellSize) {
    const std::string text = std::string(kMinimal) + "hatch:\n  cell_size_m: 0.02\n";
    const std::string e = ErrorOf(text);
    EXPECT_NE(e.find("hatch.memory_budget_mib"), std::string::npos) << e;
    EXPECT_NE(e.find("geofence.x_m (line 3)"), std::string::npos) << e;
    EXPECT_NE(e.find("geofence.y_m (line 4)"), std::string::npos) << e;
    EXPECT_NE(e.find("geofence.z_m (line 5)"), std::string::npos) << e;
    EXPECT_NE(e.find("hatch.cell_size_m (line 7)"), std::string::npos) << e;
    EXPECT_NE(e.find("MiB"), std::string::npos) << e;
}

// Every start-up failure caused by the config names the key and its line: also the checks the
// modules make themselves, and the poses the scan controller would command.
TEST(Config, ModuleChecksAndCommandedPosesNameTheLine) {
    auto has = [](const std::string& text, const std::string& what) {
        const std::string e = ErrorOf(std::string(kMinimal) + text);
        EXPECT_NE(e.find(what), std::string::npos) << "for " << text << ": " << e;
    };
    has("hatch:\n  hough_half_range_deg: 50\n", "hatch.hough_half_range_deg (line 7)");
    has("pt:\n  poll_rate_hz: 0\n", "pt.poll_rate_hz (line 7)");
    has("scan:\n  max_lost_fraction: 2\n", "scan.max_lost_fraction (line 7)");
    has("hatch:\n  acceptance:\n    gate_sigmas: -1\n", "hatch.acceptance.gate_sigmas (line 8)");
    has("lidar:\n  min_range_m: 10\n  max_range_m: 5\n", "lidar.min_range_m, line 7");
    // The PT's limits (tilt_target [-60, 60] in the default map) refuse these at start-up.
    has("scan:\n  to_deg: 200\n", "scan.to_deg (line 7): the PT's limits refuse it");
    has("scan:\n  park_deg: [0, 170]\n", "scan.park_deg (line 7): the PT's limits refuse it");
    EXPECT_EQ(ErrorOf(std::string(kMinimal) + "scan: {park_deg: [0, 10]}\n"), "");
}

TEST(Config, ADirectoryIsNotAConfigFile) {
    try {
        (void)LoadConfig("/tmp");
        FAIL() << "a directory loaded";
    } catch (const ConfigError& e) {
        EXPECT_NE(std::string(e.what()).find("/tmp: is a directory"), std::string::npos)
            << e.what();
    }
}

TEST(Config, PlcModbusSectionAndParkPoseRoundTrip) {
    const DaemonConfig def = ParseConfig(kMinimal, "t");
    EXPECT_FALSE(def.plc.modbus.enabled);
    EXPECT_EQ(def.plc.modbus.bind, "127.0.0.1");
    EXPECT_FALSE(def.plc.modbus.allow_control);
    const std::string text = std::string(kMinimal) +
                             "plc: {modbus: {enabled: true, bind: '::1', port: 1503, unit_id: 7, "
                             "word_order: little, allow_control: true}}\n"
                             "scan: {park_deg: [10, -20]}\n"
                             "server: {first_request_timeout_s: 2, idle_timeout_s: 30, "
                             "tcp_keepalive_s: 5, max_control_clients: 3}\n";
    const DaemonConfig c = ParseConfig(text, "t");
    EXPECT_TRUE(c.plc.modbus.enabled);
    EXPECT_EQ(c.plc.modbus.bind, "::1");
    EXPECT_EQ(c.plc.modbus.port, 1503);
    EXPECT_EQ(c.plc.modbus.unit_id, 7);
    EXPECT_EQ(c.plc.modbus.word_order, plc::WordOrder::kLittle);
    EXPECT_TRUE(c.plc.modbus.allow_control);
    EXPECT_TRUE(c.scan.has_park);
    EXPECT_DOUBLE_EQ(c.scan.park_tilt_deg, -20.0);
    EXPECT_DOUBLE_EQ(c.server.first_request_timeout_s, 2.0);
    EXPECT_EQ(c.server.max_control_clients, 3);
    const DaemonConfig again = ParseConfig(DescribeConfig(c), "described");
    EXPECT_EQ(DescribeConfig(again), DescribeConfig(c));
    EXPECT_NE(ErrorOf(std::string(kMinimal) + "plc: {modbus: {word_order: middle}}\n")
                  .find("plc.modbus.word_order"),
              std::string::npos);
    EXPECT_NE(ErrorOf(std::string(kMinimal) + "plc: {modbus: {enable: true}}\n")
                  .find("unknown key 'plc.modbus.enable'"),
              std::string::npos);
}

TEST(Config, EnumTablesAreComplete) {
    test::ExpectCompleteTable(kLossCauseNames, kLossCauses);
    test::ExpectCompleteTable(kPlatformInsertNames, kPlatformInsertCount);
    // By hand: the enumerators of each.
    test::ExpectCompleteTable(kLidarTransportNames, 2);
    test::ExpectCompleteTable(kScanModeNames, 2);
    test::ExpectCompleteTable(kScanTriggerNames, 2);
    test::ExpectCompleteTable(kPlatformSourceNames, 3);
    test::ExpectCompleteTable(kLogSinkNames, 2);
    test::ExpectCompleteTable(kControllerStateNames, 6);
    test::ExpectCompleteTable(plc::kWordOrderNames, 2);
    test::ExpectCompleteTable(kNotifyResultNames, 4);
    test::ExpectCompleteTable(web::kRingTriggerNames, 2);
    EXPECT_EQ(ToString(static_cast<NotifyResult>(4)), "unknown");
}

TEST(Config, EnumErrorsListTheTablesWords) {
    auto has = [](const std::string& text, const std::string& what) {
        const std::string e = ErrorOf(std::string(kMinimal) + text);
        EXPECT_NE(e.find(what), std::string::npos) << "for " << text << ": " << e;
    };
    has("world: {platform: {source: crane}}\n",
        "expected one of " + NamesOf(kPlatformSourceNames) + ", got 'crane'");
    has("world: {platform: {source: crane}}\n", "expected one of static, json, modbus");
    has("lidar: {returns: 3}\n", "expected one of 0, 1, 2, all, got '3'");
    has("pt: {registers: {signals: {pan_pos: {type: int64}}}}\n",
        "expected one of int16, uint16, int32, uint32, float32");
    has("log: {sink: syslog}\n", "expected one of stderr, journal");
}

}  // namespace
}  // namespace hatch::daemon
