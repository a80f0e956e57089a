#include "cycle_json.hpp"

#include "../core/synthetic_hatch.hpp"
#include "hatch/pipeline.hpp"

#include <gtest/gtest.h>

#include <numbers>

namespace hatch::daemon {
namespace {

CycleResult FoundResult() {
    HatchPipeline p{PipelineConfig{}};
    p.Reset();
    p.AddPoints(test::SyntheticHatch{}.Points());
    return p.Finish();
}

TEST(CycleJson, FoundCycleCarriesCornersInPAndW) {
    const CycleResult r = FoundResult();
    ASSERT_TRUE(r.found) << r.reason;
    CycleContext c;
    c.seq = 7;
    c.scan_start_unix_s = 1700000000.0;
    c.scan_end_unix_s = 1700000012.5;
    c.T_W_P.yaw_rad = std::numbers::pi / 2;
    c.T_W_P.t_WP_m = {100.0, 50.0, 0.0};
    c.points_dropped["stale_pt"] = 3;
    const nlohmann::json j = CycleToJson(r, c);
    EXPECT_EQ(j["type"], "cycle");
    EXPECT_EQ(j["seq"], 7);
    EXPECT_TRUE(j["found"]);
    EXPECT_FALSE(j.contains("reason"));
    EXPECT_DOUBLE_EQ(j["scan"]["duration_s"].get<double>(), 12.5);
    ASSERT_EQ(j["corners_p"].size(), 4U);
    for (std::size_t i = 0; i < 4; ++i) {
        const Eigen::Vector2d p = r.corners[i].p_m;
        EXPECT_DOUBLE_EQ(j["corners_p"][i][0].get<double>(), p.x());
        // W = Rz(90°)·P + (100, 50): (x, y) → (100 − y, 50 + x).
        EXPECT_NEAR(j["corners_w"][i][0].get<double>(), 100.0 - p.y(), 1e-9);
        EXPECT_NEAR(j["corners_w"][i][1].get<double>(), 50.0 + p.x(), 1e-9);
    }
    EXPECT_EQ(j["corner_edges"][0], "x_min/y_min");
    EXPECT_NEAR(j["edges"]["y_max"]["theta_deg"].get<double>(), 90.0, 0.5);
    EXPECT_NEAR(j["edges"]["x_min"]["theta_deg"].get<double>(), 0.0, 0.5);
    EXPECT_EQ(j["points"]["dropped"]["stale_pt"], 3);
    EXPECT_EQ(j["size_m"].size(), 2U);
}

TEST(CycleJson, NotFoundCarriesTheReasonAndNoCorners) {
    HatchPipeline p{PipelineConfig{}};
    p.Reset();
    const CycleResult r = p.Finish();
    const nlohmann::json j = CycleToJson(r, {});
    EXPECT_FALSE(j["found"]);
    EXPECT_EQ(j["reason"], "no points inside the geofence");
    EXPECT_TRUE(j["corners_p"].is_null());
    EXPECT_TRUE(j["edges"]["x_min"].is_null());
}

TEST(CycleJson, IncompleteScanIsNeverFound) {
    const CycleResult r = FoundResult();
    CycleContext c;
    c.complete = false;
    c.incomplete_reason = "M8 stream gap of 13264 bytes";
    const nlohmann::json j = CycleToJson(r, c);
    EXPECT_FALSE(j["found"]);
    EXPECT_NE(j["reason"].get<std::string>().find("13264"), std::string::npos);
    EXPECT_TRUE(j["corners_p"].is_null());
    // The dump is one line: newline-delimited JSON.
    EXPECT_EQ(j.dump().find('\n'), std::string::npos);
}

}  // namespace
}  // namespace hatch::daemon
