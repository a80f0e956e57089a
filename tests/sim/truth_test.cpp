// Truth corners and edges (docs/frames.md "Edges", "Corners"), hand-computed, and truth.json.
#include <cmath>
#include <cstddef>
#include <filesystem>
#include <fstream>
#include <stdexcept>

#include <unistd.h>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "hatch/sim/truth.hpp"
#include "hatch/sim/world.hpp"

#include "../core/enum_table_check.hpp"

namespace hatch::sim {
namespace {

HatchConfig Hatch20x10() {
    HatchConfig h;
    h.length_m = 20.0;
    h.width_m = 10.0;
    return h;
}

void ExpectCorner(const CornerTruth& c, double x, double y, EdgeName a, EdgeName b) {
    EXPECT_NEAR(c.xy_m.x(), x, 1e-6);
    EXPECT_NEAR(c.xy_m.y(), y, 1e-6);
    EXPECT_EQ(c.edge_a, a);
    EXPECT_EQ(c.edge_b, b);
}

TEST(SimTruthTest, AxisAlignedHatch) {
    const CycleTruth t = ComputeHatchTruth(Hatch20x10(), {{2.0, 1.0}, 0.0});
    // Corners (−8, −4), (12, −4), (12, 6), (−8, 6); the first is nearest the origin (√80), and
    // atan2 about the centre (2, 1) increases through the others in that order.
    ExpectCorner(t.corners[0], -8.0, -4.0, EdgeName::kXMin, EdgeName::kYMin);
    ExpectCorner(t.corners[1], 12.0, -4.0, EdgeName::kXMax, EdgeName::kYMin);
    ExpectCorner(t.corners[2], 12.0, 6.0, EdgeName::kXMax, EdgeName::kYMax);
    ExpectCorner(t.corners[3], -8.0, 6.0, EdgeName::kXMin, EdgeName::kYMax);
    EXPECT_EQ(t.edges[0].name, EdgeName::kXMin);
    EXPECT_NEAR(t.edges[0].rho_m, -8.0, 1e-12);
    EXPECT_NEAR(t.edges[0].theta_rad, 0.0, 1e-12);
    EXPECT_NEAR(t.edges[1].rho_m, 12.0, 1e-12);
    EXPECT_NEAR(t.edges[2].rho_m, -4.0, 1e-12);
    EXPECT_NEAR(t.edges[2].theta_rad, std::numbers::pi / 2, 1e-12);
    EXPECT_NEAR(t.edges[3].rho_m, 6.0, 1e-12);
    EXPECT_DOUBLE_EQ(t.edges[0].length_m, 10.0);
    EXPECT_DOUBLE_EQ(t.edges[2].length_m, 20.0);
    EXPECT_DOUBLE_EQ(t.size_m.x(), 20.0);
    EXPECT_DOUBLE_EQ(t.size_m.y(), 10.0);
}

// Yaw 3°, centre (2, 1): by hand with cos 3° = 0.99862953, sin 3° = 0.05233596,
// ex = (cos, sin), ey = (−sin, cos), corner = c ± 10·ex ± 5·ey.
TEST(SimTruthTest, YawedHatchByHand) {
    const CycleTruth t = ComputeHatchTruth(Hatch20x10(), {{2.0, 1.0}, 3.0 * kDegToRad});
    ExpectCorner(t.corners[0], -7.7246155, -4.5165073, EdgeName::kXMin, EdgeName::kYMin);
    ExpectCorner(t.corners[1], 12.2479751, -3.4697881, EdgeName::kXMax, EdgeName::kYMin);
    ExpectCorner(t.corners[2], 11.7246155, 6.5165073, EdgeName::kXMax, EdgeName::kYMax);
    ExpectCorner(t.corners[3], -8.2479751, 5.4697881, EdgeName::kXMin, EdgeName::kYMax);
    // ρ = ex·c ∓ 10 = 2.04959502 ∓ 10, θ = 3°; ρ = ey·c ∓ 5 = 0.89395761 ∓ 5, θ = 93°.
    EXPECT_NEAR(t.edges[0].rho_m, -7.95040498, 1e-6);
    EXPECT_NEAR(t.edges[1].rho_m, 12.04959502, 1e-6);
    EXPECT_NEAR(t.edges[2].rho_m, -4.10604239, 1e-6);
    EXPECT_NEAR(t.edges[3].rho_m, 5.89395761, 1e-6);
    EXPECT_NEAR(t.edges[0].theta_rad * kRadToDeg, 3.0, 1e-12);
    EXPECT_NEAR(t.edges[2].theta_rad * kRadToDeg, 93.0, 1e-12);
    // Each corner lies on the two edges it names.
    for (const CornerTruth& c : t.corners) {
        for (const EdgeName name : {c.edge_a, c.edge_b}) {
            const EdgeTruth& e = t.edges[static_cast<std::size_t>(name)];
            EXPECT_NEAR(c.xy_m.x() * std::cos(e.theta_rad) + c.xy_m.y() * std::sin(e.theta_rad),
                        e.rho_m, 1e-9);
        }
    }
}

TEST(SimTruthTest, OrderStartsNearestTheOriginWhereverThatIs) {
    // Centre (−2, −1): the nearest corner is (8, 4), [x_max, y_max]; then increasing atan2
    // about the centre wraps through +180°.
    const CycleTruth t = ComputeHatchTruth(Hatch20x10(), {{-2.0, -1.0}, 0.0});
    ExpectCorner(t.corners[0], 8.0, 4.0, EdgeName::kXMax, EdgeName::kYMax);
    ExpectCorner(t.corners[1], -12.0, 4.0, EdgeName::kXMin, EdgeName::kYMax);
    ExpectCorner(t.corners[2], -12.0, -6.0, EdgeName::kXMin, EdgeName::kYMin);
    ExpectCorner(t.corners[3], 8.0, -6.0, EdgeName::kXMax, EdgeName::kYMin);
}

TEST(SimTruthTest, OrderCornersIsIndependentOfInputOrder) {
    const CycleTruth t = ComputeHatchTruth(Hatch20x10(), {{3.0, -2.0}, -2.0 * kDegToRad});
    std::array<CornerTruth, 4> shuffled = {t.corners[2], t.corners[0], t.corners[3], t.corners[1]};
    const auto again = OrderCorners(shuffled, {3.0, -2.0});
    for (std::size_t k = 0; k < 4; ++k) {
        EXPECT_EQ(again[k].xy_m, t.corners[k].xy_m);
    }
}

TEST(SimTruthTest, JsonCarriesCornersEdgesTimesAndTheScene) {
    Scene scene;
    scene.name = "json";
    scene.hatch.yaw_deg = 1.5;
    CycleTruth t = ComputeHatchTruth(scene.hatch, {{4.0, 2.0}, 1.5 * kDegToRad});
    t.index = 0;
    t.scan_start_ns = 1'700'000'000'500'000'000;
    t.scan_end_ns = 1'700'000'008'000'000'000;
    const nlohmann::json j = TruthToJson(scene, {t});
    EXPECT_EQ(j["scene"]["name"], "json");
    EXPECT_DOUBLE_EQ(j["scene"]["hatch"]["length_m"].get<double>(), 23.75);
    EXPECT_EQ(j["scene"]["pt"]["pattern"], "swipe");
    ASSERT_EQ(j["cycles"].size(), 1U);
    const nlohmann::json& c = j["cycles"][0];
    EXPECT_NEAR(c["scan"]["start"].get<double>(), 1700000000.5, 1e-6);
    EXPECT_NEAR(c["scan"]["duration_s"].get<double>(), 7.5, 1e-9);
    ASSERT_EQ(c["corners_p"].size(), 4U);
    EXPECT_NEAR(c["corners_p"][0]["xy_m"][0].get<double>(), t.corners[0].xy_m.x(), 1e-12);
    EXPECT_EQ(c["corners_p"][0]["edges"][0], EdgeNameString(t.corners[0].edge_a));
    EXPECT_NEAR(c["edges"]["y_max"]["theta_deg"].get<double>(), 91.5, 1e-9);
    EXPECT_NEAR(c["edges"]["x_min"]["rho_m"].get<double>(), t.edges[0].rho_m, 1e-12);
    EXPECT_NEAR(c["size_m"][1].get<double>(), 15.3, 1e-12);
}

TEST(SimTruthTest, DirectionAndBidirectionalOnlyWhenTheSceneSweepsBothWays) {
    Scene scene;
    CycleTruth a = ComputeHatchTruth(scene.hatch, {{4.0, 2.0}, 0.0});
    CycleTruth b = a;
    b.index = 1;
    b.direction = -1;
    // One way (every scene from before the option): neither key, so their bytes do not change.
    nlohmann::json j = TruthToJson(scene, {a});
    EXPECT_FALSE(j["scene"]["pt"].contains("bidirectional"));
    EXPECT_FALSE(j["cycles"][0]["scan"].contains("direction"));
    scene.pt.bidirectional = true;
    j = TruthToJson(scene, {a, b});
    EXPECT_EQ(j["scene"]["pt"]["bidirectional"], true);
    EXPECT_EQ(j["cycles"][0]["scan"]["direction"], 1);
    EXPECT_EQ(j["cycles"][1]["scan"]["direction"], -1);
}

TEST(SimTruthTest, WriteTruthJsonRoundTripsAndReportsFailure) {
    Scene scene;
    const CycleTruth t = ComputeHatchTruth(scene.hatch, {{4.0, 2.0}, 0.0});
    const std::filesystem::path path = std::filesystem::temp_directory_path() /
                                       ("sim_truth_test_" + std::to_string(::getpid()) + ".json");
    WriteTruthJson(path.string(), scene, {t});
    std::ifstream in(path);
    const nlohmann::json back = nlohmann::json::parse(in);
    EXPECT_EQ(back, TruthToJson(scene, {t}));
    std::filesystem::remove(path);
    EXPECT_THROW(WriteTruthJson("/nonexistent/dir/truth.json", scene, {t}), std::runtime_error);
}

TEST(SimTruthTest, NameTablesAreComplete) {
    test::ExpectCompleteTable(kSurfaceNames, static_cast<std::size_t>(kSurfaceCount));
    // By hand: the enumerators of each.
    test::ExpectCompleteTable(kEdgeNameNames, 4);
    test::ExpectCompleteTable(kClockSourceNames, 2);
    test::ExpectCompleteTable(kScanPatternNames, 2);
    test::ExpectCompleteTable(kSamplePointNames, 3);
    // What the name functions gave for a value no enumerator has.
    EXPECT_STREQ(SurfaceName(static_cast<Surface>(kSurfaceCount)), "none");
    EXPECT_STREQ(EdgeNameString(static_cast<EdgeName>(4)), "x_min");
}

}  // namespace
}  // namespace hatch::sim
