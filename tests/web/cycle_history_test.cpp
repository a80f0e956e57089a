// The page's history: summaries of cycle objects, bounded, oldest first.
#include "cycle_history.hpp"

#include <gtest/gtest.h>

namespace hatch::daemon::web {
namespace {

using nlohmann::json;

json Cycle(int seq, double x_min) {
    return {{"seq", seq},
            {"found", true},
            {"size_m", {23.7, 15.3}},
            {"t2_ms", 0.3},
            {"end_known_after_ms", 110.0},
            {"scan", {{"end", 1000.0 + seq}}},
            {"result",
             {{"valid", true},
              {"reason", nullptr},
              {"size_m", {23.75, 15.3}},
              {"corners_p", {{1, 2}, {3, 4}, {5, 6}, {7, 8}}},
              {"corner_edges", {"x_min/y_min", "x_max/y_min", "x_max/y_max", "x_min/y_max"}},
              {"walls", {{"x_min", {{"rho_m", x_min}, {"state", "seen"}, {"sigma_m", 0.01}}}}}}}};
}

TEST(CycleHistoryTest, KeepsTheLastCyclesInBrief) {
    CycleHistory h(3);
    for (int i = 1; i <= 5; ++i) {
        h.Add(Cycle(i, -7.7 - 0.01 * i));
    }
    h.Add(json("not a cycle"));
    ASSERT_EQ(h.size(), 3U);
    const json all = h.Json();
    EXPECT_EQ(all[0]["seq"], 3);
    EXPECT_EQ(all[2]["seq"], 5);
    EXPECT_EQ(all[2]["walls"]["x_min"], (json{{"rho_m", -7.75}, {"state", "seen"}}));
    EXPECT_EQ(all[2]["size_m"], (json{23.75, 15.3}));
    EXPECT_EQ(all[2]["measured_size_m"], (json{23.7, 15.3}));
    EXPECT_EQ(all[2]["end"], 1005.0);
    EXPECT_EQ(all[2]["t2_ms"], 0.3);
    EXPECT_EQ(all[2]["corner_edges"][3], "x_min/y_max");
    // A cycle without an answer keeps its place, with nulls.
    const json s = CycleHistory::Summary(json{{"seq", 9}, {"found", false}});
    EXPECT_EQ(s["seq"], 9);
    EXPECT_TRUE(s["valid"].is_null());
    EXPECT_TRUE(s["walls"].empty());
}

}  // namespace
}  // namespace hatch::daemon::web
