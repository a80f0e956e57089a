// Scene YAML and validation (as for hatchd's config: unknown keys, wrong types and
// out-of-range values are errors that name the key and the line).
#include <filesystem>
#include <stdexcept>
#include <string>

#include <gtest/gtest.h>

#include "hatch/sim/scene.hpp"
#include "hatch/sim/world.hpp"

namespace hatch::sim {
namespace {

/// The message of the std::invalid_argument that parsing `yaml` throws ("" if none).
std::string ParseError(const std::string& yaml) {
    try {
        ParseSceneYaml(yaml, "test.yaml");
    } catch (const std::invalid_argument& e) {
        return e.what();
    }
    return "";
}

TEST(SimSceneTest, DefaultsAreValid) {
    EXPECT_NO_THROW(Validate(Scene{}));
    const Scene s = ParseSceneYaml("", "empty.yaml");  // empty input: every default
    EXPECT_DOUBLE_EQ(s.hatch.length_m, 23.75);
    EXPECT_DOUBLE_EQ(s.pt.mount_rpy_deg.y(), 90.0);  // the swipe mount of docs/frames.md
    EXPECT_DOUBLE_EQ(s.sensor.firing_rate_hz, 53828.0);
    EXPECT_NEAR(s.sensor.vertical_angles_deg[0], -18.249, 1e-3);  // docs/m8-wire.md "Geometry"
    EXPECT_NEAR(s.sensor.vertical_angles_deg[7], 3.197, 1e-3);
}

TEST(SimSceneTest, ParsesEveryGroup) {
    const Scene s = ParseSceneYaml(R"(
name: t
seed: 99
start_unix_s: 1600000000
hatch: {length_m: 14, width_m: 2.9, centre_xy_m: [1, -0.5], yaw_deg: -2.5, depth_m: 7,
        wall_thickness_m: 0.1, wall_depth_m: 3.5, deck_depth_m: 8, floor_depth_m: 9.5}
surround: {depth_m: 10.5, gap_m: 0}
cargo:
  level_depth_m: 9
  cell_m: 0.05
  piles: [{centre_xy_m: [1, 0], peak_depth_m: 6.5, repose_deg: 30}]
  craters: [{centre_xy_m: [-2, 0], radius_m: 1, depth_m: 0.4}]
sensor: {vertical_angles_deg: [-8, -6, -4, -2, 0, 2, 4, 6], spin_rate_hz: 10, packet_type: 0x04,
         return_id: 2, clock: free_running, drift_ppm: -25, dust_range_m: [0.5, 3]}
pt: {mount: {xyz_m: [0.1, 0, 0], rpy_deg: [0, 90, 1]}, tilt_axis_offset_m: [0, 0, 0.2],
     pattern: circular, sweep_from_deg: 0, sweep_to_deg: 180, speed_deg_s: 15, latency_s: 0.05}
cycles: {count: 4, period_s: 30, motion: {step_at_cycle: 2, step_xy_m: [0.5, 0],
         drift_xy_m_per_cycle: [0, 0.01]},
         grab: {enabled: true, size_m: [2, 2, 1.5], centre_xy_m: [0.5, 0], bottom_depth_m: 4,
                visible_from_s: -2, visible_to_s: 0.5}}
)");
    EXPECT_EQ(s.name, "t");
    EXPECT_EQ(s.seed, 99U);
    EXPECT_DOUBLE_EQ(s.hatch.centre_xy_m.y(), -0.5);
    EXPECT_DOUBLE_EQ(s.hatch.yaw_deg, -2.5);
    ASSERT_EQ(s.cargo.piles.size(), 1U);
    EXPECT_DOUBLE_EQ(s.cargo.piles[0].repose_deg, 30.0);
    ASSERT_EQ(s.cargo.craters.size(), 1U);
    EXPECT_DOUBLE_EQ(s.cargo.craters[0].depth_m, 0.4);
    EXPECT_DOUBLE_EQ(s.sensor.vertical_angles_deg[7], 6.0);
    EXPECT_EQ(s.sensor.packet_type, 4);
    EXPECT_EQ(s.sensor.clock, ClockSource::kFreeRunning);
    EXPECT_DOUBLE_EQ(s.sensor.drift_ppm, -25.0);
    EXPECT_EQ(s.pt.pattern, ScanPattern::kCircular);
    EXPECT_DOUBLE_EQ(s.pt.mount_rpy_deg.z(), 1.0);
    EXPECT_DOUBLE_EQ(s.pt.tilt_axis_offset_m.z(), 0.2);
    EXPECT_EQ(s.cycles.motion.step_at_cycle, 2);
    EXPECT_DOUBLE_EQ(s.cycles.motion.drift_xy_m_per_cycle.y(), 0.01);
    EXPECT_DOUBLE_EQ(SweepDurationS(s.pt), 12.0);
    EXPECT_TRUE(s.cycles.grab.enabled);
    EXPECT_DOUBLE_EQ(s.cycles.grab.bottom_depth_m, 4.0);
    EXPECT_DOUBLE_EQ(s.cycles.grab.visible_from_s, -2.0);
}

TEST(SimSceneTest, BidirectionalSweepsNeedNoReturnTime) {
    // 80° at 8 deg/s: a 10 s sweep, and 4 s back at the default 20 deg/s return speed.
    const std::string base = "pt: {sweep_from_deg: -40, sweep_to_deg: 40, speed_deg_s: 8";
    EXPECT_FALSE(ParseSceneYaml(base + "}").pt.bidirectional);
    const Scene s =
        ParseSceneYaml(base + ", bidirectional: true}\ncycles: {count: 3, period_s: 10}");
    EXPECT_TRUE(s.pt.bidirectional);
    EXPECT_DOUBLE_EQ(SweepDurationS(s.pt), 10.0);
    EXPECT_DOUBLE_EQ(ReturnDurationS(s.pt), 0.0);
    EXPECT_EQ(SweepDirection(s.pt, 0), 1);
    EXPECT_EQ(SweepDirection(s.pt, 1), -1);
    EXPECT_EQ(SweepDirection(s.pt, 2), 1);
    // One way only, the same period leaves no time for the return leg.
    EXPECT_NE(ParseError(base + "}\ncycles: {count: 3, period_s: 10}").find("'cycles.period_s'"),
              std::string::npos);
    EXPECT_NE(ParseError(base + ", bidirectional: 1.5}").find("'pt.bidirectional' (line 1)"),
              std::string::npos);
    // A sweep that runs towards lower angles reverses the other way.
    Scene down = s;
    std::swap(down.pt.sweep_from_deg, down.pt.sweep_to_deg);
    EXPECT_EQ(SweepDirection(down.pt, 0), -1);
    EXPECT_EQ(SweepDirection(down.pt, 1), 1);
    down.pt.bidirectional = false;
    EXPECT_EQ(SweepDirection(down.pt, 1), -1);
}

TEST(SimSceneTest, UnknownKeyNamesKeyAndLine) {
    const std::string e = ParseError("seed: 1\nhatch:\n  length_m: 10\n  lenght_m: 12\n");
    EXPECT_NE(e.find("'hatch.lenght_m'"), std::string::npos) << e;
    EXPECT_NE(e.find("line 4"), std::string::npos) << e;
    EXPECT_NE(e.find("unknown key"), std::string::npos) << e;

    const std::string top = ParseError("seeed: 1\n");
    EXPECT_NE(top.find("'seeed'"), std::string::npos) << top;
    EXPECT_NE(top.find("line 1"), std::string::npos) << top;
}

TEST(SimSceneTest, UnknownKeyInsideAListItem) {
    const std::string e = ParseError(R"(cargo:
  piles:
    - {centre_xy_m: [0, 0], peak_depth_m: 30}
    - centre_xy_m: [1, 1]
      peak_depht_m: 30
)");
    EXPECT_NE(e.find("'cargo.piles[1].peak_depht_m'"), std::string::npos) << e;
    EXPECT_NE(e.find("line 5"), std::string::npos) << e;
}

TEST(SimSceneTest, WrongTypesNameKeyAndLine) {
    std::string e = ParseError("hatch:\n  length_m: long\n");
    EXPECT_NE(e.find("'hatch.length_m' (line 2)"), std::string::npos) << e;
    EXPECT_NE(e.find("expected a number"), std::string::npos) << e;

    e = ParseError("hatch:\n  centre_xy_m: [1]\n");
    EXPECT_NE(e.find("'hatch.centre_xy_m' (line 2)"), std::string::npos) << e;

    e = ParseError("pt:\n  pattern: zigzag\n");
    EXPECT_NE(e.find("'pt.pattern' (line 2)"), std::string::npos) << e;
    EXPECT_NE(e.find("swipe"), std::string::npos) << e;

    e = ParseError("hatch: 3\n");
    EXPECT_NE(e.find("'hatch' (line 1)"), std::string::npos) << e;
    EXPECT_NE(e.find("expected a map"), std::string::npos) << e;

    e = ParseError("cycles:\n  grab:\n    enabled: maybe\n");
    EXPECT_NE(e.find("'cycles.grab.enabled' (line 3)"), std::string::npos) << e;
    EXPECT_NE(e.find("true or false"), std::string::npos) << e;

    e = ParseError("cycles:\n  count: 1.5\n");
    EXPECT_NE(e.find("'cycles.count' (line 2)"), std::string::npos) << e;
}

TEST(SimSceneTest, OutOfRangeNamesKeyAndLine) {
    EXPECT_DOUBLE_EQ(ParseSceneYaml("hatch:\n  yaw_deg: -5\n").hatch.yaw_deg, -5.0);
    std::string e = ParseError("name: x\nhatch:\n  yaw_deg: 5.5\n");
    EXPECT_NE(e.find("'hatch.yaw_deg' (line 3)"), std::string::npos) << e;
    EXPECT_NE(e.find("[-5, 5]"), std::string::npos) << e;

    e = ParseError("sensor:\n  dropout_probability: 1.5\n");
    EXPECT_NE(e.find("'sensor.dropout_probability' (line 2)"), std::string::npos) << e;

    e = ParseError("cargo:\n  piles:\n    - {peak_depth_m: -1}\n");
    EXPECT_NE(e.find("'cargo.piles[0].peak_depth_m' (line 3)"), std::string::npos) << e;

    e = ParseError("sensor:\n  packet_type: 2\n");
    EXPECT_NE(e.find("'sensor.packet_type' (line 2)"), std::string::npos) << e;
}

TEST(SimSceneTest, ParsesWorstCaseKeys) {
    const Scene s = ParseSceneYaml(R"(
pt: {latency_s: 0.04, reply_delay_ms: [2, 5], sample_point: reply}
capture: {tcp_segment_loss_probability: 0.001, udp_datagram_loss_probability: 0.004,
          ip_fragment_loss_probability: 0.002}
config_error: {pt_latency_ms: -3, mount_rpy_deg: [0.2, -0.3, 0.1]}
)");
    EXPECT_DOUBLE_EQ(s.pt.reply_delay_ms.x(), 2.0);
    EXPECT_DOUBLE_EQ(s.pt.reply_delay_ms.y(), 5.0);
    EXPECT_EQ(s.pt.sample_point, SamplePoint::kReply);
    EXPECT_DOUBLE_EQ(s.capture.tcp_segment_loss_probability, 0.001);
    EXPECT_DOUBLE_EQ(s.capture.udp_datagram_loss_probability, 0.004);
    EXPECT_DOUBLE_EQ(s.capture.ip_fragment_loss_probability, 0.002);
    EXPECT_DOUBLE_EQ(s.config_error.pt_latency_ms, -3.0);
    EXPECT_DOUBLE_EQ(s.config_error.mount_rpy_deg.y(), -0.3);
    // The defaults: what captures had before the keys (0.4 ms centred on the sample, no loss).
    const Scene d = ParseSceneYaml("");
    EXPECT_DOUBLE_EQ(d.pt.reply_delay_ms.x(), 0.4);
    EXPECT_DOUBLE_EQ(d.pt.reply_delay_ms.y(), 0.4);
    EXPECT_EQ(d.pt.sample_point, SamplePoint::kMidpoint);
    EXPECT_DOUBLE_EQ(d.capture.tcp_segment_loss_probability, 0.0);
    EXPECT_TRUE(d.config_error.mount_rpy_deg.isZero());
}

TEST(SimSceneTest, WorstCaseKeysAreCheckedByName) {
    std::string e = ParseError("pt:\n  reply_delay_ms: [5, 2]\n");
    EXPECT_NE(e.find("'pt.reply_delay_ms' (line 2)"), std::string::npos) << e;
    // 50 Hz polls are 20 ms apart: a reply must come before the next one.
    e = ParseError("pt:\n  poll_rate_hz: 50\n  reply_delay_ms: [1, 20]\n");
    EXPECT_NE(e.find("'pt.reply_delay_ms' (line 3)"), std::string::npos) << e;
    EXPECT_NE(e.find("poll period"), std::string::npos) << e;
    e = ParseError("pt:\n  sample_point: late\n");
    EXPECT_NE(e.find("'pt.sample_point' (line 2)"), std::string::npos) << e;
    EXPECT_NE(e.find("midpoint"), std::string::npos) << e;
    e = ParseError("capture:\n  tcp_segment_loss_probability: 0.6\n");
    EXPECT_NE(e.find("'capture.tcp_segment_loss_probability' (line 2)"), std::string::npos) << e;
    e = ParseError("capture:\n  ip_fragment_loss_probability: -0.1\n");
    EXPECT_NE(e.find("'capture.ip_fragment_loss_probability' (line 2)"), std::string::npos) << e;
    e = ParseError("capture:\n  udp_loss: 0.1\n");
    EXPECT_NE(e.find("'capture.udp_loss' (line 2)"), std::string::npos) << e;
    EXPECT_NE(e.find("unknown key"), std::string::npos) << e;
    // A latency error may not make the configured latency negative.
    e = ParseError("pt: {latency_s: 0.002}\nconfig_error:\n  pt_latency_ms: -3\n");
    EXPECT_NE(e.find("'config_error.pt_latency_ms' (line 3)"), std::string::npos) << e;
    EXPECT_NO_THROW(ParseSceneYaml("pt: {latency_s: 0.003}\nconfig_error: {pt_latency_ms: -3}\n"));
    e = ParseError("config_error:\n  mount_rpy_deg: [0, 12, 0]\n");
    EXPECT_NE(e.find("'config_error.mount_rpy_deg' (line 2)"), std::string::npos) << e;
    e = ParseError("config_error:\n  mount_rpy_deg: [0, 1]\n");
    EXPECT_NE(e.find("'config_error.mount_rpy_deg' (line 2)"), std::string::npos) << e;
}

TEST(SimSceneTest, CrossFieldRules) {
    // An outer surface above the coaming top must leave a gap, or it buries the edge.
    std::string e = ParseError("hatch: {depth_m: 28}\nsurround: {depth_m: 27, gap_m: 0}\n");
    EXPECT_NE(e.find("'surround.gap_m' (line 2)"), std::string::npos) << e;

    // A period shorter than sweep + return cannot be scripted.
    e = ParseError(
        "pt: {sweep_from_deg: -40, sweep_to_deg: 40, speed_deg_s: 8}\n"
        "cycles: {period_s: 10}\n");
    EXPECT_NE(e.find("'cycles.period_s' (line 2)"), std::string::npos) << e;

    // Too fine a height field is refused before anything is allocated.
    e = ParseError("cargo: {cell_m: 0.01}\nhatch: {length_m: 200, width_m: 200}\n");
    EXPECT_NE(e.find("'cargo.cell_m' (line 1)"), std::string::npos) << e;

    // A rule broken by defaults alone says so.
    Scene s;
    s.cycles.period_s = 1.0;
    EXPECT_THROW(Validate(s), std::invalid_argument);
}

TEST(SimSceneTest, MoveProfiles) {
    // No ramp: distance / speed.
    EXPECT_DOUBLE_EQ(MoveDurationS(80.0, 8.0, 0.0), 10.0);
    EXPECT_DOUBLE_EQ(MoveProgressDeg(80.0, 8.0, 0.0, 2.5), 20.0);
    // Trapezoid: 110° at 55 deg/s, ramps at 110 deg/s² of 0.5 s and 13.75° each: 2.5 s.
    EXPECT_DOUBLE_EQ(MoveDurationS(110.0, 55.0, 110.0), 2.5);
    EXPECT_DOUBLE_EQ(MoveProgressDeg(110.0, 55.0, 110.0, 0.25), 3.4375);    // ½·110·0.25²
    EXPECT_DOUBLE_EQ(MoveProgressDeg(110.0, 55.0, 110.0, 1.25), 55.0);      // halfway
    EXPECT_DOUBLE_EQ(MoveProgressDeg(110.0, 55.0, 110.0, 2.25), 106.5625);  // 110 − 3.4375
    EXPECT_DOUBLE_EQ(MoveProgressDeg(110.0, 55.0, 110.0, 9.0), 110.0);
    EXPECT_DOUBLE_EQ(MoveProgressDeg(110.0, 55.0, 110.0, -1.0), 0.0);
    // Triangle: 10° at 55 deg/s, 10 deg/s²: never at full speed, 2·√(10/10) = 2 s, peak at 1 s.
    EXPECT_DOUBLE_EQ(MoveDurationS(10.0, 55.0, 10.0), 2.0);
    EXPECT_DOUBLE_EQ(MoveProgressDeg(10.0, 55.0, 10.0, 1.0), 5.0);
    EXPECT_DOUBLE_EQ(MoveProgressDeg(10.0, 55.0, 10.0, 1.5), 8.75);
    // YAML: the ramp makes the period check stricter.
    const std::string e = ParseError(
        "pt: {sweep_from_deg: -40, sweep_to_deg: 40, speed_deg_s: 8, return_speed_deg_s: 20,\n"
        "     accel_deg_s2: 1}\ncycles: {period_s: 30}\n");
    EXPECT_NE(e.find("'cycles.period_s' (line 3)"), std::string::npos) << e;
}

TEST(SimSceneTest, SyntaxErrorsGiveTheLine) {
    const std::string e = ParseError("hatch:\n  length_m: [1, 2\n");
    EXPECT_NE(e.find("test.yaml: YAML error at line"), std::string::npos) << e;
}

TEST(SimSceneTest, MissingFileIsARuntimeError) {
    EXPECT_THROW(LoadSceneFile("/nonexistent/scene.yaml"), std::runtime_error);
}

// Every sample in config/scenes/ loads, and the four §4.1 scenarios are what their names say.
TEST(SimSceneTest, SamplesLoadAndCoverTheFourScenarios) {
    int count = 0;
    int scenarios[5] = {0, 0, 0, 0, 0};
    for (const auto& entry : std::filesystem::directory_iterator(HATCH_SCENES_DIR)) {
        if (entry.path().extension() != ".yaml") {
            continue;
        }
        SCOPED_TRACE(entry.path().string());
        const Scene s = LoadSceneFile(entry.path().string());
        ++count;
        const World world(s);
        const bool full = world.cargo().min_depth_m() < s.hatch.depth_m;  // h̄_i < h_e
        const bool low_surround = s.surround.depth_m > s.hatch.depth_m;   // h_o > h_e
        const int scenario = low_surround ? (full ? 2 : 1) : (full ? 4 : 3);
        const std::string name = entry.path().filename().string();
        for (int k = 1; k <= 4; ++k) {
            if (name.find("-s" + std::to_string(k) + "-") != std::string::npos) {
                EXPECT_EQ(scenario, k);
                ++scenarios[k];
            }
        }
    }
    EXPECT_GE(count, 6);
    for (int k = 1; k <= 4; ++k) {
        EXPECT_GE(scenarios[k], 1) << "no sample for scenario " << k;
    }
}

}  // namespace
}  // namespace hatch::sim
