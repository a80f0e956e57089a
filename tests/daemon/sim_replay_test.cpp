// End to end, offline: hatch-sim writes a scene's capture, truth and hatchd.yaml; hatchd's replay
// finds the corners the truth says, within the live tests' budget (0.15 m).
#include "config.hpp"
#include "hatch/sim/output.hpp"
#include "hatch/sim/scene.hpp"
#include "replay.hpp"
#include "truth_match.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <vector>

namespace hatch::daemon {
namespace {

namespace fs = std::filesystem;

struct SimReplay : ::testing::TestWithParam<const char*> {};

TEST_P(SimReplay, EveryCycleIsFoundWithinFifteenCentimetresOfTruth) {
    const fs::path dir = fs::temp_directory_path() /
                         ("hatchd_sim_replay_" + std::to_string(::getpid()) + "_" + GetParam());
    const std::string scene_path =
        std::string(HATCH_TEST_DATA_DIR) + "/../../config/scenes/" + GetParam() + ".yaml";
    sim::Scene scene = sim::LoadSceneFile(scene_path);
    scene.cycles.count = std::min(scene.cycles.count, 2);
    (void)sim::WriteSimulation(scene, dir, {});
    const DaemonConfig config = LoadConfig((dir / "hatchd.yaml").string());
    std::vector<nlohmann::json> cycles;
    (void)Replay(config, {(dir / "capture.pcapng").string()}, {},
                 [&](const nlohmann::json& j) { cycles.push_back(j); });
    std::ifstream in(dir / "truth.json");
    const nlohmann::json truth = nlohmann::json::parse(in);
    ASSERT_EQ(cycles.size(), truth["cycles"].size());
    for (std::size_t i = 0; i < cycles.size(); ++i) {
        const nlohmann::json& c = cycles[i];
        ASSERT_TRUE(c["found"]) << c.value("reason", "");
        const nlohmann::json& truth_corners = truth["cycles"][i]["corners_p"];
        for (const test::TruthCornerError& e : test::CornerErrors(c, truth_corners)) {
            EXPECT_LT(e.error_m, 0.15) << GetParam() << " cycle " << i << " " << e.edges;
        }
        // The tracked hatch rides along, and agrees with the truth as well.
        ASSERT_TRUE(c.contains("tracked")) << c.dump();
        for (const test::TruthCornerError& e : test::CornerErrors(c["tracked"], truth_corners)) {
            EXPECT_LT(e.error_m, 0.15) << GetParam() << " tracked, cycle " << i << " " << e.edges;
        }
    }
    fs::remove_all(dir);
}

// A capture that lost TCP segments (tcpdump's "dropped by kernel": the client's ACKs still cover
// them) costs only the M8 packets those bytes belonged to: every scan is still evaluated, the
// loss is counted to the firing, and the corners are those of the same scene without loss (the
// loss has its own random stream: the physics is the same).
TEST(SimReplayLoss, MissingTcpSegmentsCostOnlyTheirPackets) {
    const fs::path dir =
        fs::temp_directory_path() / ("hatchd_sim_replay_loss_" + std::to_string(::getpid()));
    sim::Scene scene = sim::LoadSceneFile(std::string(HATCH_TEST_DATA_DIR) +
                                          "/../../config/scenes/railcar-s1-empty.yaml");
    scene.cycles.count = 1;
    auto run = [&](double p, const fs::path& d) {
        scene.capture.tcp_segment_loss_probability = p;
        (void)sim::WriteSimulation(scene, d, {});
        std::vector<nlohmann::json> cycles;
        (void)Replay(LoadConfig((d / "hatchd.yaml").string()), {(d / "capture.pcapng").string()},
                     {}, [&](const nlohmann::json& j) { cycles.push_back(j); });
        return cycles;
    };
    const std::vector<nlohmann::json> clean = run(0.0, dir / "clean");
    const std::vector<nlohmann::json> lossy = run(0.003, dir / "lossy");
    ASSERT_EQ(clean.size(), 1U);
    ASSERT_EQ(lossy.size(), 1U);
    const nlohmann::json& l = lossy[0]["loss"];
    ASSERT_TRUE(l["evaluated"]) << l.dump();
    const uint64_t gaps = l["stream_gaps"].get<uint64_t>();
    const uint64_t lost = l["firings_lost"].get<uint64_t>();
    EXPECT_GT(gaps, 10U);
    // One lost segment breaks the packet it lay in, or two when it straddled their boundary.
    EXPECT_GE(lost, 50U * gaps);
    EXPECT_LE(lost, 100U * gaps);
    EXPECT_EQ(l["lost_by_cause"]["stream_gap"].get<uint64_t>(), lost);
    EXPECT_LT(l["largest_hole"]["s"].get<double>(), 3 * 50 / 53828.0);  // never the scan's end
    ASSERT_TRUE(lossy[0]["found"]) << lossy[0].dump();
    EXPECT_TRUE(lossy[0]["result"]["valid"]) << lossy[0]["result"].dump();
    const std::vector<test::TruthCornerError> shifts = test::CornerShifts(lossy[0], clean[0]);
    ASSERT_EQ(shifts.size(), 4U) << clean[0].dump();
    for (const test::TruthCornerError& e : shifts) {
        EXPECT_LT(e.error_m, 0.01) << e.edges;
    }
    fs::remove_all(dir);
}

INSTANTIATE_TEST_SUITE_P(Scenes,
                         SimReplay,
                         ::testing::Values("railcar-s1-empty", "railcar-s2-full", "ship-s3-empty"));

}  // namespace
}  // namespace hatch::daemon
