// Acceptance relative to what is expected (acceptance.hpp): hand-made candidates against a
// predicted or a known-size wall.
#include "hatch/acceptance.hpp"

#include <gtest/gtest.h>

#include <numbers>

namespace hatch {
namespace {

constexpr double kC = 0.05;  // cell size

// A candidate of x_min's family (PM^y, θ ≈ 0) at x = rho, its segment from y0 to y1.
LineCandidate XWall(double rho, double y0, double y1, double theta = 0.0, bool accepted = false) {
    LineCandidate c;
    c.family = Family::kAlongY;
    c.line = {rho, theta};
    c.segment_start_m = {rho, y0};
    c.segment_end_m = {rho, y1};
    c.segment_length_m = y1 - y0;
    c.accepted = accepted;
    c.acceptance = accepted ? Acceptance::kAbsolute : Acceptance::kNone;
    return c;
}

// A rail car 14 × 2.9 m centred at (1, 0.3) as a confident track predicts it.
PredictedWalls RailCar(double confidence = 0.9) {
    PredictedWalls p;
    p.lines = {Line{-6.0, 0.0}, Line{8.0, 0.0}, Line{-1.15, std::numbers::pi / 2},
               Line{1.75, std::numbers::pi / 2}};
    p.sigma_rho_m.fill(0.005);
    p.sigma_theta_rad.fill(0.001);
    p.size_m = {14.0, 2.9};
    p.confidence = confidence;
    return p;
}

TEST(Acceptance, NothingIsExpectedFromAnUnconfidentTrack) {
    const AcceptanceConfig cfg;
    for (const ExpectedWall& e : ExpectedFromPrediction(RailCar(0.4), cfg)) {
        EXPECT_FALSE(e.known);
    }
    const ExpectedWalls e = ExpectedFromPrediction(RailCar(), cfg);
    EXPECT_TRUE(e[0].known);
    EXPECT_DOUBLE_EQ(e[0].length_m, 2.9);  // an x wall is as long as the hatch is wide
    EXPECT_DOUBLE_EQ(e[2].length_m, 14.0);
}

TEST(Acceptance, AShortSegmentAtTheExpectedWallIsAccepted) {
    // The car's x_max end is under cargo but for 1.0 m; min_edge_length would want 2 m. The
    // length needed: max(min_segment_m 0.6 m, 0.2 · 2.9 m) = 0.6 m.
    std::vector<LineCandidate> c = {
        XWall(8.02, -0.8, 0.2),  // at the wall (2 cm off), 1.0 m: accepted
        XWall(7.60, -1.0, 1.5),  // a longer line 0.4 m inside (a cargo face): outside the gate
        XWall(8.00, 1.05, 1.6),  // 0.55 m at the wall: shorter than 0.6 m
        XWall(-6.0, -1.1, 1.7, 0.0, true),  // x_min, accepted by the absolute rule
    };
    const AcceptanceConfig cfg;
    EXPECT_EQ(AcceptExpected(c, ExpectedFromPrediction(RailCar(), cfg), cfg, kC), 1);
    EXPECT_TRUE(c[0].accepted);
    EXPECT_EQ(c[0].acceptance, Acceptance::kExpected);
    EXPECT_FALSE(c[1].accepted);
    EXPECT_FALSE(c[2].accepted);
    EXPECT_EQ(c[3].acceptance, Acceptance::kAbsolute);  // untouched
}

TEST(Acceptance, ASideWithAWallByTheAbsoluteRuleIsLeftToEq7) {
    std::vector<LineCandidate> c = {XWall(8.01, -0.8, 0.2), XWall(7.9, -1.1, 1.7, 0.0, true)};
    const AcceptanceConfig cfg;
    EXPECT_EQ(AcceptExpected(c, ExpectedFromPrediction(RailCar(), cfg), cfg, kC), 0);
    EXPECT_FALSE(c[0].accepted);
}

TEST(Acceptance, TheNearestToTheExpectationWinsAndTurnedLinesAreGated) {
    std::vector<LineCandidate> c = {
        XWall(8.06, -1.0, 0.5),        // 6 cm off
        XWall(8.01, 0.0, 1.4),         // 1 cm off: wins
        XWall(8.00, -1.0, 0.5, 0.05),  // turned 2.9°: more than 0.01 rad + c / 1.5 m
    };
    const AcceptanceConfig cfg;
    EXPECT_EQ(AcceptExpected(c, ExpectedFromPrediction(RailCar(), cfg), cfg, kC), 1);
    EXPECT_FALSE(c[0].accepted);
    EXPECT_TRUE(c[1].accepted);
    EXPECT_FALSE(c[2].accepted);
}

TEST(Acceptance, TheKnownSizeExpectsTheWallOppositeASeenOne) {
    // x_min seen at −6.0; the drawings say 14 × 2.9 m: x_max is expected at +8.0.
    std::vector<LineCandidate> c = {XWall(-6.0, -1.1, 1.7, 0.0, true), XWall(8.05, -0.5, 0.5),
                                    XWall(7.4, -1.0, 1.0)};
    const ExpectedWalls e = ExpectedFromKnownSize(c, {14.0, 2.9}, 0.15);
    ASSERT_TRUE(e[1].known);
    EXPECT_NEAR(e[1].line.rho_m, 8.0, 1e-12);
    EXPECT_FALSE(e[0].known);
    EXPECT_FALSE(e[2].known);  // no y wall seen: nothing to expect the other from
    AcceptanceConfig cfg;
    EXPECT_EQ(AcceptExpected(c, e, cfg, kC), 1);
    EXPECT_TRUE(c[1].accepted);
    EXPECT_FALSE(c[2].accepted);
    // Off: the paper's absolute minimum only.
    std::vector<LineCandidate> d = {XWall(-6.0, -1.1, 1.7, 0.0, true), XWall(8.05, -0.5, 0.5)};
    cfg.enabled = false;
    EXPECT_EQ(AcceptExpected(d, ExpectedFromKnownSize(d, {14.0, 2.9}, 0.15), cfg, kC), 0);
    EXPECT_FALSE(d[1].accepted);
}

TEST(Acceptance, ConfigIsValidated) {
    AcceptanceConfig c;
    c.min_expected_fraction = 0.0;
    EXPECT_THROW(c.Validate(), std::invalid_argument);
    c = {};
    c.gate_floor_m = -1.0;
    EXPECT_THROW(c.Validate(), std::invalid_argument);
    c = {};
    // The last wall's fraction relaxes the usual one; above it, it would tighten it instead.
    c.last_wall_fraction = c.min_expected_fraction + 0.05;
    EXPECT_THROW(c.Validate(), std::invalid_argument);
    c = {};
    c.max_overrun_m = 0.0;
    EXPECT_THROW(c.Validate(), std::invalid_argument);
    c = {};
    EXPECT_NO_THROW(c.Validate());
}

}  // namespace
}  // namespace hatch
