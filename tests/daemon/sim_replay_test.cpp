// End to end, offline: hatch-sim writes a scene's capture, truth and hatchd.yaml; hatchd's replay
// finds the corners the truth says, within the budget of issue 8 (0.15 m).
#include "config.hpp"
#include "hatch/sim/output.hpp"
#include "hatch/sim/scene.hpp"
#include "replay.hpp"
#include "truth_match.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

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
        const std::vector<double> e = test::CornerErrors(c, truth_corners);
        for (std::size_t k = 0; k < 4; ++k) {
            EXPECT_LT(e[k], 0.15) << GetParam() << " cycle " << i << " " << c["corner_edges"][k];
        }
        // The tracked hatch rides along, and agrees with the truth as well (issue 5).
        ASSERT_TRUE(c.contains("tracked")) << c.dump();
        const nlohmann::json& tr = c["tracked"];
        const std::vector<double> et = test::CornerErrors(tr, truth_corners);
        for (std::size_t k = 0; k < 4; ++k) {
            EXPECT_LT(et[k], 0.15)
                << GetParam() << " tracked, cycle " << i << " " << tr["corner_edges"][k];
        }
    }
    fs::remove_all(dir);
}

INSTANTIATE_TEST_SUITE_P(Scenes,
                         SimReplay,
                         ::testing::Values("railcar-s1-empty", "railcar-s2-full", "ship-s3-empty"));

}  // namespace
}  // namespace hatch::daemon
