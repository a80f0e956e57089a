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

// The estimate, the safe outline (in P and W) with the margin stated, and per edge its
// uncertainty and the pixels it rests on.
TEST(CycleJson, FoundCycleCarriesTheSafeOutlineAndEdgeUncertainty) {
    const CycleResult r = FoundResult();  // PipelineConfig's defaults: refined, margin 0.10 m
    ASSERT_TRUE(r.found) << r.reason;
    ASSERT_TRUE(r.safe_valid);
    CycleContext c;
    c.T_W_P.yaw_rad = std::numbers::pi / 2;
    c.T_W_P.t_WP_m = {100.0, 50.0, 0.0};
    const nlohmann::json j = CycleToJson(r, c);
    EXPECT_EQ(j["edge_method"], "refined");
    EXPECT_DOUBLE_EQ(j["safety_margin_m"].get<double>(), 0.10);
    EXPECT_DOUBLE_EQ(j["margin_sigma_factor"].get<double>(), 2.0);
    ASSERT_EQ(j["corners_safe_p"].size(), 4U);
    ASSERT_EQ(j["corners_safe_w"].size(), 4U);
    for (std::size_t i = 0; i < 4; ++i) {
        const Eigen::Vector2d p = r.corners_safe[i].p_m;
        EXPECT_DOUBLE_EQ(j["corners_safe_p"][i][0].get<double>(), p.x());
        EXPECT_DOUBLE_EQ(j["corners_safe_p"][i][1].get<double>(), p.y());
        EXPECT_NEAR(j["corners_safe_w"][i][0].get<double>(), 100.0 - p.y(), 1e-9);
        EXPECT_NEAR(j["corners_safe_w"][i][1].get<double>(), 50.0 + p.x(), 1e-9);
        // Safe corner i is corner i moved inward: at least the margin closer to the centre.
        const Eigen::Vector2d e(j["corners_p"][i][0].get<double>(),
                                j["corners_p"][i][1].get<double>());
        const Eigen::Vector2d centre =
            0.25 * (r.corners[0].p_m + r.corners[1].p_m + r.corners[2].p_m + r.corners[3].p_m);
        EXPECT_LT((p - centre).norm(), (e - centre).norm() - 0.10);
    }
    for (Side s : {Side::kXMin, Side::kXMax, Side::kYMin, Side::kYMax}) {
        const nlohmann::json& e = j["edges"][SideName(s)];
        const EdgeFit& f = r.edge_fits[static_cast<std::size_t>(s)];
        EXPECT_TRUE(e["refined"]) << SideName(s);
        EXPECT_EQ(e["refine_status"], "ok");
        EXPECT_DOUBLE_EQ(e["sigma_rho_m"].get<double>(), f.sigma_rho_m);
        EXPECT_GT(e["sigma_rho_m"].get<double>(), 0.0);
        EXPECT_NEAR(e["sigma_theta_deg"].get<double>(),
                    f.sigma_theta_rad * 180.0 / std::numbers::pi, 1e-12);
        EXPECT_EQ(e["pixels"], f.pixels);
        EXPECT_GT(e["pixels"].get<uint32_t>(), 100U);
        EXPECT_DOUBLE_EQ(e["safe_offset_m"].get<double>(), 0.10 + 2.0 * f.sigma_rho_m);
        EXPECT_DOUBLE_EQ(e["hough_rho_m"].get<double>(), f.hough_line.rho_m);
    }
    EXPECT_EQ(j["lines"]["edges_refined"], 4);
    EXPECT_EQ(j["lines"]["refine_failed"]["no_face"], 0);
}

TEST(CycleJson, NearestMethodSaysSoAndLeavesSigmaNull) {
    PipelineConfig config;
    config.edge_method = EdgeMethod::kNearest;
    HatchPipeline p{config};
    p.Reset();
    p.AddPoints(test::SyntheticHatch{}.Points());
    const CycleResult r = p.Finish();
    ASSERT_TRUE(r.found) << r.reason;
    const nlohmann::json j = CycleToJson(r, {});
    EXPECT_EQ(j["edge_method"], "nearest");
    EXPECT_TRUE(j["edges"]["x_min"]["sigma_rho_m"].is_null());
    EXPECT_TRUE(j["edges"]["x_min"]["sigma_theta_deg"].is_null());
    EXPECT_FALSE(j["edges"]["x_min"]["refined"]);
    EXPECT_EQ(j["edges"]["x_min"]["refine_status"], "not_run");
    EXPECT_DOUBLE_EQ(j["edges"]["x_min"]["rho_m"].get<double>(),
                     j["edges"]["x_min"]["hough_rho_m"].get<double>());
    // The margin alone: 0.10 m inside on both axes at the axis-aligned c0 (x_min/y_min).
    EXPECT_NEAR(j["corners_safe_p"][0][0].get<double>(), j["corners_p"][0][0].get<double>() + 0.10,
                1e-9);
    EXPECT_NEAR(j["corners_safe_p"][0][1].get<double>(), j["corners_p"][0][1].get<double>() + 0.10,
                1e-9);
}

TEST(CycleJson, NotFoundCarriesTheReasonAndNoCorners) {
    HatchPipeline p{PipelineConfig{}};
    p.Reset();
    const CycleResult r = p.Finish();
    const nlohmann::json j = CycleToJson(r, {});
    EXPECT_FALSE(j["found"]);
    EXPECT_EQ(j["reason"], "no points inside the geofence");
    EXPECT_TRUE(j["corners_p"].is_null());
    EXPECT_TRUE(j["corners_safe_p"].is_null());
    EXPECT_TRUE(j["corners_safe_w"].is_null());
    EXPECT_TRUE(j["edges"]["x_min"].is_null());
}

TEST(CycleJson, LossIsReportedAndAScanNotEvaluatedIsNotFound) {
    // The estimator marks a scan the loss policy refused as not found, with the figures first.
    CycleResult r = FoundResult();
    r.found = false;
    r.reason = "scan not evaluated: a hole of 3.1 deg of the sweep (0.39 s, stream_gap)";
    CycleContext c;
    c.complete = false;
    c.incomplete_reason = "20000 firings lost (3.1 %)";
    c.loss.evaluated = false;
    c.loss.reason = "a hole of 3.1 deg of the sweep (0.39 s, stream_gap)";
    c.loss.firings_received = 620000;
    c.loss.firings_lost = 20000;
    c.loss.fraction = 20000.0 / 640000.0;
    c.loss.lost_by_cause[static_cast<std::size_t>(LossCause::kStreamGap)] = 20000;
    c.loss.largest_hole = {0.39, 3.1, 10.0, 13.1, LossCause::kStreamGap};
    c.loss.max_fraction = 0.05;
    c.loss.max_hole_deg = 2.0;
    const nlohmann::json j = CycleToJson(r, c);
    EXPECT_FALSE(j["found"]);
    EXPECT_NE(j["reason"].get<std::string>().find("3.1 deg"), std::string::npos);
    EXPECT_TRUE(j["corners_p"].is_null());
    EXPECT_TRUE(j["corners_safe_p"].is_null());
    EXPECT_FALSE(j["scan"]["complete"]);
    const nlohmann::json& l = j["loss"];
    EXPECT_FALSE(l["evaluated"]);
    EXPECT_EQ(l["firings_lost"], 20000);
    EXPECT_EQ(l["lost_by_cause"]["stream_gap"], 20000);
    EXPECT_EQ(l["lost_by_cause"]["packet_loss"], 0);
    EXPECT_EQ(l["largest_hole"]["cause"], "stream_gap");
    EXPECT_DOUBLE_EQ(l["largest_hole"]["deg"].get<double>(), 3.1);
    EXPECT_DOUBLE_EQ(l["fraction"].get<double>(), 20000.0 / 640000.0);
    EXPECT_NE(l["reason"].get<std::string>().find("hole"), std::string::npos);
    // No answer was given to the cycle: the result object says so, never absent.
    EXPECT_FALSE(j["result"]["valid"]);
    EXPECT_EQ(j["result"]["source"], "none");
    EXPECT_TRUE(j["result"]["corners_p"].is_null());
    // The dump is one line: newline-delimited JSON.
    EXPECT_EQ(j.dump().find('\n'), std::string::npos);
}

TEST(CycleJson, ResultCarriesTheAnswerWithWallStatesAndW) {
    const CycleResult r = FoundResult();
    CycleContext c;
    c.T_W_P.t_WP_m = {100.0, 200.0, 0.0};
    HatchResult a;
    a.valid = false;
    a.reason = "x_min not seen for 4 cycles (limit 3)";
    a.source = ResultSource::kTrack;
    a.has_corners = true;
    a.corners = r.corners;
    a.corner_sigma_m = {0.01, 0.02, 0.03, 0.04};
    a.safe_valid = true;
    a.corners_safe = r.corners;
    a.size_m = {12.0, 8.0};
    a.walls[0] = {WallState::kCarried, 4U, {-6.0, 0.0}, 0.02};
    a.walls[1] = {WallState::kSeen, 0U, {6.0, 0.0}, 0.01};
    a.walls[2] = {WallState::kInferred, 2U, {-4.0, 1.5707963}, 0.03};
    a.walls[3] = {WallState::kSeen, 0U, {4.0, 1.5707963}, 0.01};
    a.walls_seen = 2;
    a.age_cycles = 4;
    a.track_id = 7;
    c.result = a;
    const nlohmann::json j = CycleToJson(r, c)["result"];
    EXPECT_FALSE(j["valid"]);
    EXPECT_EQ(j["reason"], "x_min not seen for 4 cycles (limit 3)");
    EXPECT_EQ(j["source"], "track");
    EXPECT_EQ(j["walls"]["x_min"]["state"], "carried");
    EXPECT_EQ(j["walls"]["x_min"]["cycles_since_seen"], 4);
    EXPECT_EQ(j["walls"]["y_min"]["state"], "inferred");
    EXPECT_EQ(j["walls"]["x_max"]["state"], "seen");
    EXPECT_EQ(j["walls_seen"], 2);
    EXPECT_EQ(j["track_id"], 7);
    ASSERT_EQ(j["corners_p"].size(), 4U);
    for (std::size_t i = 0; i < 4; ++i) {
        const Eigen::Vector2d p = r.corners[i].p_m;
        EXPECT_DOUBLE_EQ(j["corners_p"][i][0].get<double>(), p.x());
        EXPECT_DOUBLE_EQ(j["corners_w"][i][0].get<double>(), p.x() + 100.0);
        EXPECT_DOUBLE_EQ(j["corners_w"][i][1].get<double>(), p.y() + 200.0);
        EXPECT_DOUBLE_EQ(j["corner_sigma_m"][i].get<double>(), 0.01 * static_cast<double>(i + 1));
        EXPECT_EQ(j["corner_edges"][i],
                  std::string(SideName(r.corners[i].a)) + "/" + SideName(r.corners[i].b));
    }
    // An unknown platform position: no W at all, never a guessed one.
    c.platform = PlatformAtScan{};
    c.platform->known = false;
    const nlohmann::json k = CycleToJson(r, c)["result"];
    EXPECT_TRUE(k["corners_w"].is_null());
    EXPECT_TRUE(k["corners_safe_w"].is_null());
    EXPECT_FALSE(k["corners_p"].is_null());
}

// How the line search ran, and why a narrowed search was not kept.
TEST(CycleJson, HoughWindowSaysHowTheLinesWereSearched) {
    const CycleResult r = FoundResult();
    CycleContext c;
    EXPECT_EQ(CycleToJson(r, c)["hough_window"], "full");
    EXPECT_FALSE(CycleToJson(r, c).contains("hough_window_fallback"));
    c.hough_window = HoughWindowUse::kTrack;
    c.hough_window_fallback = "ignored unless track_fallback";
    EXPECT_EQ(CycleToJson(r, c)["hough_window"], "track");
    EXPECT_FALSE(CycleToJson(r, c).contains("hough_window_fallback"));
    c.hough_window = HoughWindowUse::kTrackFallback;
    c.hough_window_fallback = "narrowed search: no edge found for x_min";
    const nlohmann::json j = CycleToJson(r, c);
    EXPECT_EQ(j["hough_window"], "track_fallback");
    EXPECT_EQ(j["hough_window_fallback"], "narrowed search: no edge found for x_min");
}

}  // namespace
}  // namespace hatch::daemon
