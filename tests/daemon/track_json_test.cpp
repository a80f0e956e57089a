// The "tracked" and "full_hatch" objects (track_json.hpp), and the tracker run over a real
// replay of the suite's ship-moving scene (tests/data/track/, hatch-sim → hatchd replay).
#include "track_json.hpp"

#include "hatch/edges.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <numbers>
#include <string>
#include <vector>

namespace hatch::daemon {
namespace {

constexpr double kHalfPi = std::numbers::pi / 2;
constexpr std::array<Side, 4> kSides = {Side::kXMin, Side::kXMax, Side::kYMin, Side::kYMax};

// The §6.2 hatch, axis-aligned: walls at x = −7.775, 15.975 and y = −5.45, 9.85.
CycleResult AxisAlignedCycle(double dx = 0.0) {
    CycleResult r;
    const std::array<Line, 4> lines = {Line{-7.775 + dx, 0.0}, Line{15.975 + dx, 0.0},
                                       Line{-5.45, kHalfPi}, Line{9.85, kHalfPi}};
    for (const Side s : kSides) {
        r.edges[static_cast<std::size_t>(s)] = {true, lines[static_cast<std::size_t>(s)], 300,
                                                15.0};
    }
    r.corners = *CornersFromEdges(r.edges);
    r.found = true;
    return r;
}

TEST(TrackJson, NoTrack) {
    HatchTracker tracker{TrackerConfig{}};
    const nlohmann::json j = TrackToJson(tracker.Update(CycleResult{}, 0.0));
    EXPECT_EQ(j["valid"], false);
    EXPECT_EQ(j["status"], "no_track");
    EXPECT_NE(j["note"].get<std::string>().find("0 of 4 walls"), std::string::npos);
    EXPECT_FALSE(j.contains("corners_p"));
}

TEST(TrackJson, StartedTrackHasCornersSigmaAndObservedEdges) {
    HatchTracker tracker{TrackerConfig{}};
    TransformWP wp;
    wp.t_WP_m = {100.0, 200.0, 0.0};
    const nlohmann::json j = TrackToJson(tracker.Update(AxisAlignedCycle(), 10.0), &wp);
    EXPECT_EQ(j["valid"], true);
    EXPECT_EQ(j["status"], "started");
    EXPECT_EQ(j["track_id"], 1);
    EXPECT_NEAR(j["centre_m"][0].get<double>(), 4.1, 1e-6);
    EXPECT_NEAR(j["centre_m"][1].get<double>(), 2.2, 1e-6);
    EXPECT_NEAR(j["size_m"][0].get<double>(), 23.75, 1e-6);
    EXPECT_NEAR(j["yaw_deg"].get<double>(), 0.0, 1e-9);
    ASSERT_EQ(j["corners_p"].size(), 4U);
    // c0 = x_min/y_min, nearest the origin; corners_w = corners_p + the platform offset.
    EXPECT_EQ(j["corner_edges"][0], "x_min/y_min");
    EXPECT_NEAR(j["corners_p"][0][0].get<double>(), -7.775, 1e-6);
    EXPECT_NEAR(j["corners_p"][0][1].get<double>(), -5.45, 1e-6);
    EXPECT_NEAR(j["corners_w"][0][0].get<double>(), 92.225, 1e-6);
    EXPECT_NEAR(j["corners_w"][0][1].get<double>(), 194.55, 1e-6);
    EXPECT_GT(j["sigma"]["edges_m"]["x_min"].get<double>(), 0.0);
    EXPECT_LT(j["sigma"]["edges_m"]["x_min"].get<double>(), 0.05);
    EXPECT_EQ(j["velocity_m_s"].size(), 2U);
    EXPECT_EQ(j["edges_observed"], 4);
    for (const char* s : {"x_min", "x_max", "y_min", "y_max"}) {
        EXPECT_EQ(j["edges"][s]["observed"], true) << s;
        EXPECT_EQ(j["edges"][s]["state"], "observed") << s;
        EXPECT_EQ(j["edges"][s]["carried"], false) << s;
        EXPECT_TRUE(j["edges"][s].contains("measured")) << s;
    }
    EXPECT_NEAR(j["edges"]["y_max"]["theta_deg"].get<double>(), 90.0, 1e-9);
    const double conf = j["confidence"].get<double>();
    EXPECT_GT(conf, 0.0);
    EXPECT_LE(conf, 1.0);
}

TEST(TrackJson, CarriedAndGatedWallsSaySo) {
    HatchTracker tracker{TrackerConfig{}};
    for (int k = 0; k < 6; ++k) {
        tracker.Update(AxisAlignedCycle(), 30.0 * k);
    }
    CycleResult c = AxisAlignedCycle();
    c.edges[static_cast<std::size_t>(Side::kYMax)] = Edge{};           // hidden
    c.edges[static_cast<std::size_t>(Side::kXMax)].line.rho_m += 0.4;  // cargo
    c.found = false;
    const nlohmann::json j = TrackToJson(tracker.Update(c, 180.0));
    const nlohmann::json& y_max = j["edges"]["y_max"];
    EXPECT_EQ(y_max["observed"], false);
    EXPECT_EQ(y_max["carried"], true);
    EXPECT_EQ(y_max["state"], "missing");
    EXPECT_FALSE(y_max.contains("measured"));
    EXPECT_EQ(y_max["note"], "y_max carried from the track (size 15.30 m, 1 cycles old)");
    EXPECT_NEAR(y_max["rho_m"].get<double>(), 9.85, 0.01);
    const nlohmann::json& x_max = j["edges"]["x_max"];
    EXPECT_EQ(x_max["state"], "gated");
    EXPECT_EQ(x_max["observed"], false);
    EXPECT_NEAR(x_max["measured"]["rho_m"].get<double>(), 16.375, 1e-9);
    EXPECT_NEAR(x_max["measured"]["innovation_m"].get<double>(), 0.4, 0.01);
    EXPECT_NEAR(x_max["rho_m"].get<double>(), 15.975, 0.01);
    EXPECT_NE(x_max["note"].get<std::string>().find("gated out"), std::string::npos);
    EXPECT_EQ(j["edges_observed"], 2);
    EXPECT_EQ(j["cycles_since_full_observation"], 1);
}

TEST(TrackJson, FullHatchFitWithInferredWall) {
    CycleResult r;
    auto add = [&](Family f, double rho, bool accepted) {
        LineCandidate c;
        c.family = f;
        c.line = {rho, f == Family::kAlongX ? kHalfPi : 0.0};
        c.segment_length_m = 10.0;
        c.segment_hits = 200;
        c.accepted = accepted;
        c.segment_start_m =
            f == Family::kAlongX ? Eigen::Vector2d(-1, rho) : Eigen::Vector2d(rho, -1);
        c.segment_end_m = f == Family::kAlongX ? Eigen::Vector2d(9, rho) : Eigen::Vector2d(rho, 9);
        r.candidates.push_back(c);
    };
    add(Family::kAlongY, -7.775, true);
    add(Family::kAlongX, -5.45, true);
    add(Family::kAlongX, 9.85, true);
    const FullHatchFit fit =
        FitFullHatch(r, KnownSizeFromConfig(Eigen::Vector2d(23.75, 15.3)), FullHatchConfig{});
    const nlohmann::json j = FullHatchToJson(fit);
    EXPECT_EQ(j["found"], true);
    EXPECT_EQ(j["walls_observed"], 3);
    EXPECT_EQ(j["walls"]["x_max"]["source"], "inferred");
    EXPECT_EQ(j["walls"]["x_max"]["observed"], false);
    EXPECT_FALSE(j["walls"]["x_max"].contains("fill"));
    EXPECT_NEAR(j["walls"]["x_max"]["rho_m"].get<double>(), 15.975, 1e-9);
    EXPECT_EQ(j["walls"]["x_min"]["source"], "accepted");
    EXPECT_EQ(j["walls"]["x_min"]["steel"], true);
    EXPECT_NEAR(j["size_m"][0].get<double>(), 23.75, 1e-9);
    EXPECT_EQ(j["corners_p"].size(), 4U);
}

}  // namespace
}  // namespace hatch::daemon
