#include "hatch/pipeline.hpp"

#include "synthetic_hatch.hpp"
#include "truth_corners.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <random>

namespace hatch {
namespace {

using test::SyntheticHatch;
constexpr double kCell = 0.05;
constexpr double kDeg = std::numbers::pi / 180.0;

CycleResult RunCycle(HatchPipeline& p, const std::vector<Eigen::Vector3f>& pts) {
    p.Reset();
    p.AddPoints(pts);
    return p.Finish();
}

// Distance of the edge's line from the truth line through the hatch-local side's mid-point,
// measured along the edge normal, and the angle difference.
void ExpectEdgeNear(const CycleResult& r, Side side, const SyntheticHatch& h, double tol_m) {
    const Edge& e = r.edges[static_cast<std::size_t>(side)];
    ASSERT_TRUE(e.valid) << SideName(side);
    const double hl = h.length_x_m / 2, hw = h.width_y_m / 2;
    Eigen::Vector3f mid = Eigen::Vector3f::Zero();
    switch (side) {
        case Side::kXMin:
            mid = h.ToP(-hl, 0, 0);
            break;
        case Side::kXMax:
            mid = h.ToP(hl, 0, 0);
            break;
        case Side::kYMin:
            mid = h.ToP(0, -hw, 0);
            break;
        case Side::kYMax:
            mid = h.ToP(0, hw, 0);
            break;
    }
    const double mx = static_cast<double>(mid.x()), my = static_cast<double>(mid.y());
    const double d =
        mx * std::cos(e.line.theta_rad) + my * std::sin(e.line.theta_rad) - e.line.rho_m;
    EXPECT_LT(std::abs(d), tol_m) << SideName(side) << " rho " << e.line.rho_m;
    const bool along_y = side == Side::kXMin || side == Side::kXMax;
    const double theta_truth = (along_y ? 0.0 : std::numbers::pi / 2) + h.yaw_rad;
    EXPECT_LT(std::abs(e.line.theta_rad - theta_truth), 0.004) << SideName(side);
}

void ExpectCornersNear(const CycleResult& r, const SyntheticHatch& h, double tol_m) {
    for (const test::CornerError& e : test::CornerErrorsOf(r.corners, h)) {
        EXPECT_LT(e.error_m, tol_m) << e.edges;
    }
}

class PipelineTest : public ::testing::Test {
  protected:
    PipelineConfig config_;
};

TEST_F(PipelineTest, EmptyHatchAxisAligned) {
    HatchPipeline p(config_);
    SyntheticHatch h;
    const CycleResult r = RunCycle(p, h.Points());
    ASSERT_TRUE(r.found) << r.reason;
    for (Side s : {Side::kXMin, Side::kXMax, Side::kYMin, Side::kYMax}) {
        ExpectEdgeNear(r, s, h, kCell);
    }
    ExpectCornersNear(r, h, kCell * std::sqrt(2.0));
    EXPECT_NEAR(r.size_m.x(), h.length_x_m, 2 * kCell);
    EXPECT_NEAR(r.size_m.y(), h.width_y_m, 2 * kCell);
    // c0 is the corner nearest the origin: here (x_min, y_min) at (−7.775, −5.45).
    EXPECT_EQ(r.corners[0].a, Side::kXMin);
    EXPECT_EQ(r.corners[0].b, Side::kYMin);
}

TEST_F(PipelineTest, FullHatchWithCargoJustBelowTheCoaming) {
    HatchPipeline p(config_);
    SyntheticHatch h;
    h.cargo_m = h.coaming_top_m + 1.0;  // 1 m of wall left visible
    h.outer_m = h.coaming_top_m - 0.5;  // outer surface above the edge (scenario 4)
    const CycleResult r = RunCycle(p, h.Points());
    ASSERT_TRUE(r.found) << r.reason;
    for (Side s : {Side::kXMin, Side::kXMax, Side::kYMin, Side::kYMax}) {
        ExpectEdgeNear(r, s, h, kCell);
    }
    ExpectCornersNear(r, h, kCell * std::sqrt(2.0));
}

TEST_F(PipelineTest, YawedTwoDegreesWithNoise) {
    HatchPipeline p(config_);
    SyntheticHatch h;
    h.yaw_rad = 2.0 * kDeg;
    h.noise_m = 0.02;
    const CycleResult r = RunCycle(p, h.Points(7));
    ASSERT_TRUE(r.found) << r.reason;
    for (Side s : {Side::kXMin, Side::kXMax, Side::kYMin, Side::kYMax}) {
        ExpectEdgeNear(r, s, h, kCell);
    }
    ExpectCornersNear(r, h, 2 * kCell);
}

TEST_F(PipelineTest, ResultDoesNotDependOnPointOrder) {
    HatchPipeline p(config_);
    SyntheticHatch h;
    h.yaw_rad = -1.5 * kDeg;
    auto pts = h.Points();
    const CycleResult a = RunCycle(p, pts);
    std::mt19937 rng(42);
    std::shuffle(pts.begin(), pts.end(), rng);
    const CycleResult b = RunCycle(p, pts);
    ASSERT_TRUE(a.found) << a.reason;
    ASSERT_TRUE(b.found) << b.reason;
    for (std::size_t i = 0; i < 4; ++i) {
        EXPECT_EQ(a.edges[i].line.rho_m, b.edges[i].line.rho_m);
        EXPECT_EQ(a.edges[i].line.theta_rad, b.edges[i].line.theta_rad);
        EXPECT_EQ(a.edges[i].votes, b.edges[i].votes);
        EXPECT_EQ(a.corners[i].p_m, b.corners[i].p_m);
    }
    EXPECT_EQ(a.counters.pixels_x, b.counters.pixels_x);
    EXPECT_EQ(a.counters.voxels_set, b.counters.voxels_set);
}

TEST_F(PipelineTest, MissingWallIsNotFoundAndNamesTheSide) {
    HatchPipeline p(config_);
    SyntheticHatch h;
    h.walls[3] = false;  // y_max wall hidden (e.g. by the grab)
    const CycleResult r = RunCycle(p, h.Points());
    EXPECT_FALSE(r.found);
    EXPECT_EQ(r.reason_code, NotFound::kMissingEdge);
    EXPECT_NE(r.reason.find("y_max"), std::string::npos) << r.reason;
}

TEST_F(PipelineTest, TooShortWallIsNotFound) {
    HatchPipeline p(config_);
    SyntheticHatch h;
    h.wall_extent_m[0] = 3.0;  // only 3 m of the x_min wall, under the 5 m minimum
    const CycleResult r = RunCycle(p, h.Points());
    EXPECT_FALSE(r.found);
    EXPECT_NE(r.reason.find("x_min"), std::string::npos) << r.reason;
    // With the minimum lowered below what is there, the same wall is accepted.
    PipelineConfig c = config_;
    c.min_edge_length_y_m = 2.5;
    HatchPipeline p2(c);
    const CycleResult r2 = RunCycle(p2, h.Points());
    EXPECT_TRUE(r2.found) << r2.reason;
}

TEST_F(PipelineTest, EmptyInputIsNoPoints) {
    HatchPipeline p(config_);
    p.Reset();
    const CycleResult r = p.Finish();
    EXPECT_FALSE(r.found);
    EXPECT_EQ(r.reason_code, NotFound::kNoPoints);
    EXPECT_EQ(r.counters.points_offered, 0U);
}

TEST_F(PipelineTest, PointsOutsideTheGeofenceAndNaNAreCountedAndIgnored) {
    HatchPipeline p(config_);
    p.Reset();
    const float nan = std::numeric_limits<float>::quiet_NaN();
    const std::vector<Eigen::Vector3f> pts = {
        {0, 0, 10},   // above the geofence
        {25, 0, 30},  // beyond x_max
        {nan, 0, 30},
        {0, nan, 30},
        {0, 0, nan},
        {static_cast<float>(config_.geofence.x_min_m), 0,
         30},        // on the boundary: Eq. (1) is strict
        {0, 0, 30},  // inside
    };
    p.AddPoints(pts);
    EXPECT_EQ(p.counters().points_offered, 7U);
    EXPECT_EQ(p.counters().points_outside, 6U);
    EXPECT_EQ(p.counters().voxels_set, 1U);
}

TEST_F(PipelineTest, ResetClearsOnlyWhatWasTouchedButClearsAllOfIt) {
    // Cycle A then B on one pipeline must equal B on a fresh pipeline.
    HatchPipeline reused(config_);
    SyntheticHatch a;
    a.centre_m = {-3.0, 1.0};
    SyntheticHatch b;
    b.centre_m = {2.5, -1.5};
    b.yaw_rad = 1.0 * kDeg;
    (void)RunCycle(reused, a.Points());
    const CycleResult rb = RunCycle(reused, b.Points());
    HatchPipeline fresh(config_);
    const CycleResult fb = RunCycle(fresh, b.Points());
    ASSERT_TRUE(rb.found) << rb.reason;
    for (std::size_t i = 0; i < 4; ++i) {
        EXPECT_EQ(rb.edges[i].line.rho_m, fb.edges[i].line.rho_m);
        EXPECT_EQ(rb.edges[i].votes, fb.edges[i].votes);
    }
    EXPECT_EQ(rb.counters.voxels_set, fb.counters.voxels_set);
    EXPECT_EQ(rb.counters.pixels_y, fb.counters.pixels_y);
    // A small cycle after a large one exercises the partial clear (under half the pillars).
    HatchPipeline small_reused(config_);
    SyntheticHatch big;
    big.outer_ring_m = 0.5;
    SyntheticHatch tiny;
    tiny.length_x_m = 8;
    tiny.width_y_m = 6;
    tiny.centre_m = {0.5, 0.5};
    tiny.outer_ring_m = 0.5;
    (void)RunCycle(small_reused, tiny.Points());
    const CycleResult t1 = RunCycle(small_reused, big.Points());
    HatchPipeline fresh2(config_);
    const CycleResult t2 = RunCycle(fresh2, big.Points());
    EXPECT_EQ(t1.counters.voxels_set, t2.counters.voxels_set);
    EXPECT_EQ(t1.counters.pixels_x, t2.counters.pixels_x);
}

TEST_F(PipelineTest, SizeOverTheUpperBoundIsNotFound) {
    PipelineConfig c = config_;
    c.max_length_x_m = 20.0;  // the hatch is 23.75 m long
    HatchPipeline p(c);
    SyntheticHatch h;
    const CycleResult r = RunCycle(p, h.Points());
    EXPECT_FALSE(r.found);
    EXPECT_EQ(r.reason_code, NotFound::kSizeOutOfBounds) << r.reason;
}

TEST_F(PipelineTest, RailCarWithPerOrientationMinimumLength) {
    // A rail car, ~14 × 2.9 m, 6 m below the PT: the 5 m minimum cannot serve its short ends.
    PipelineConfig c;
    c.geofence = {-10, 10, -4, 4, 3, 11};
    c.min_edge_length_x_m = 5.0;
    c.min_edge_length_y_m = 2.0;
    c.max_length_x_m = 16.0;
    c.max_width_y_m = 3.5;
    SyntheticHatch h;
    h.length_x_m = 14.0;
    h.width_y_m = 2.9;
    h.centre_m = {0.8, 0.2};
    h.coaming_top_m = 5.0;
    h.cargo_m = 7.5;
    h.outer_m = 9.0;
    h.coaming_width_m = 0.1;
    h.outer_ring_m = 0.6;
    HatchPipeline p(c);
    const CycleResult r = RunCycle(p, h.Points());
    ASSERT_TRUE(r.found) << r.reason;
    ExpectCornersNear(r, h, kCell * std::sqrt(2.0));
    HatchPipeline paper_default(PipelineConfig{.geofence = c.geofence});
    EXPECT_FALSE(RunCycle(paper_default, h.Points()).found);
}

// A hatch filled to 0.4 m below its coaming: every inner face is shorter than b_e (0.5 m), so
// the paper's images hold no wall, and the shallow pair (0.3 m) holds all four.
SyntheticHatch FilledToFortyCentimetres() {
    SyntheticHatch h;
    h.cargo_m = h.coaming_top_m + 0.4;
    return h;
}

TEST_F(PipelineTest, WallsShallowerThanBeAreOnlyInTheShallowImages) {
    HatchPipeline p(config_);
    ASSERT_TRUE(p.has_shallow_tier());
    const SyntheticHatch h = FilledToFortyCentimetres();
    const CycleResult deep = RunCycle(p, h.Points());
    EXPECT_FALSE(deep.found);
    EXPECT_EQ(deep.reason_code, NotFound::kMissingEdge) << deep.reason;
    const CycleResult r = p.EdgesFromLines(p.FindLines(nullptr, WallTier::kShallow));
    ASSERT_TRUE(r.found) << r.reason;
    EXPECT_EQ(r.wall_tier, WallTier::kShallow);
    for (Side s : {Side::kXMin, Side::kXMax, Side::kYMin, Side::kYMax}) {
        ExpectEdgeNear(r, s, h, kCell);
    }
    ExpectCornersNear(r, h, kCell * std::sqrt(2.0));
    // Every deep pixel is a shallow one (the lower threshold), and the walls add more.
    EXPECT_GT(r.counters.pixels_shallow_x, r.counters.pixels_x);
    EXPECT_GT(r.counters.pixels_shallow_y, r.counters.pixels_y);
}

TEST_F(PipelineTest, WithoutTheShallowPairThereIsNothingToSearch) {
    config_.shallow_wall_depth_m = 0.0;
    HatchPipeline p(config_);
    EXPECT_FALSE(p.has_shallow_tier());
    (void)RunCycle(p, FilledToFortyCentimetres().Points());
    EXPECT_TRUE(p.FindLines(nullptr, WallTier::kShallow).empty());
    EXPECT_EQ(p.counters().pixels_shallow_x, 0U);
    EXPECT_LT(HatchPipeline::MemoryFor(config_), HatchPipeline::MemoryFor(PipelineConfig{}));
}

TEST_F(PipelineTest, TheShallowPairLeavesTheDeepResultAsItWas) {
    PipelineConfig off = config_;
    off.shallow_wall_depth_m = 0.0;
    HatchPipeline with(config_), without(off);
    SyntheticHatch h;
    h.yaw_rad = 1.5 * kDeg;
    h.noise_m = 0.02;
    const CycleResult a = RunCycle(with, h.Points());
    const CycleResult b = RunCycle(without, h.Points());
    ASSERT_TRUE(a.found) << a.reason;
    ASSERT_TRUE(b.found) << b.reason;
    EXPECT_EQ(a.wall_tier, WallTier::kDeep);
    EXPECT_EQ(a.counters.pixels_x, b.counters.pixels_x);
    EXPECT_EQ(a.counters.pixels_y, b.counters.pixels_y);
    for (std::size_t i = 0; i < 4; ++i) {
        EXPECT_EQ(a.corners[i].p_m, b.corners[i].p_m) << i;  // bit for bit
    }
}

TEST(PipelineConfig, ImpossibleParametersNameTheField) {
    auto expect_throw = [](PipelineConfig c, const std::string& field) {
        try {
            HatchPipeline p(c);
            FAIL() << "expected a throw naming " << field;
        } catch (const std::invalid_argument& e) {
            EXPECT_NE(std::string(e.what()).find(field), std::string::npos) << e.what();
        }
    };
    PipelineConfig c;
    c.cell_size_m = 0.0;
    expect_throw(c, "cell_size_m");
    c = {};
    c.cell_size_m = -0.05;
    expect_throw(c, "cell_size_m");
    c = {};
    c.geofence.x_max_m = c.geofence.x_min_m;
    expect_throw(c, "geofence");
    c = {};
    c.hough_half_range_deg = 45.0;
    expect_throw(c, "hough_half_range_deg");
    c = {};
    c.hough_half_range_deg = 0.0;
    expect_throw(c, "hough_half_range_deg");
    c = {};
    c.cell_size_m = 0.02;  // 2000 × 1500 × 800 cells: far over 64 MiB
    expect_throw(c, "memory_budget_bytes");
    c = {};
    c.gap_cells = 64;
    expect_throw(c, "gap_cells");
    c = {};
    c.shallow_wall_depth_m = -0.1;
    expect_throw(c, "shallow_wall_depth_m");
    // No lower than b_e in whole cells: nothing to add, so no pair (an old config that set
    // wall_depth_m to 0.2 m keeps working as it did).
    for (const double shallow : {c.wall_depth_m, c.wall_depth_m - 0.01, 0.6}) {
        c = {};
        c.shallow_wall_depth_m = shallow;
        EXPECT_FALSE(HatchPipeline(c).has_shallow_tier()) << shallow;
    }
    c = {};
    c.wall_depth_m = 0.2;
    EXPECT_FALSE(HatchPipeline(c).has_shallow_tier());
    c.shallow_wall_depth_m = 0.1;
    EXPECT_TRUE(HatchPipeline(c).has_shallow_tier());
    c = {};
    EXPECT_NO_THROW(HatchPipeline{c});
    EXPECT_LE(HatchPipeline::MemoryFor(c), c.memory_budget_bytes);
}

// At a ship's depth the beams cross a wall's inner face with one or two firings each, so the
// face's own pillars top out where those firings fell, often tenths of a metre below the top;
// the top face beyond it holds the top. Here every wall's face lacks its top 0.25 m (the top
// face is whole): each wall must still top out at the coaming, within a cell.
TEST_F(PipelineTest, AWallTopsOutAtItsTopFaceWhenTheFaceLacksItsTop) {
    SyntheticHatch h;
    h.cargo_m = h.coaming_top_m + 1.0;
    h.coaming_width_m = 0.25;
    const double hl = h.length_x_m / 2, hw = h.width_y_m / 2;
    std::vector<Eigen::Vector3f> pts;
    for (const Eigen::Vector3f& q : h.Points()) {
        const double u = static_cast<double>(q.x()) - h.centre_m.x();
        const double v = static_cast<double>(q.y()) - h.centre_m.y();
        const double z = static_cast<double>(q.z());
        const bool on_face = std::abs(std::abs(u) - hl) < 0.02 || std::abs(std::abs(v) - hw) < 0.02;
        if (on_face && z < h.coaming_top_m + 0.25) {
            continue;
        }
        pts.push_back(q);
    }
    HatchPipeline p(config_);
    p.Reset();
    p.AddPoints(pts);
    (void)p.Finish();
    std::vector<LineCandidate> lines = p.FindLines(nullptr, WallTier::kDeep);
    const std::array<double, 4> truth_rho = {h.centre_m.x() - hl, h.centre_m.x() + hl,
                                             h.centre_m.y() - hw, h.centre_m.y() + hw};
    for (std::size_t s = 0; s < 4; ++s) {
        const Family fam = s < 2 ? Family::kAlongY : Family::kAlongX;
        LineCandidate* wall = nullptr;
        for (LineCandidate& c : lines) {
            if (c.family == fam && std::abs(c.line.rho_m - truth_rho[s]) < 2 * kCell &&
                (wall == nullptr || c.segment_length_m > wall->segment_length_m)) {
                wall = &c;
            }
        }
        ASSERT_NE(wall, nullptr) << SideName(static_cast<Side>(s));
        const std::optional<double> top = p.WallTopDepth(*wall);
        ASSERT_TRUE(top.has_value()) << SideName(static_cast<Side>(s));
        EXPECT_NEAR(*top, h.coaming_top_m, kCell) << SideName(static_cast<Side>(s));
    }
}

// The walls' common top: the median of those measured (the calibration's depth, and the
// surround-above-coaming decision both use it).
TEST(MedianWallTop, IsTheMedianOfTheMeasuredTopsAndNothingWithoutOne) {
    CycleResult r;
    EXPECT_FALSE(MedianWallTop(r).has_value());
    r.edge_fits[0].top_depth_m = 12.0;
    r.edge_fits[1].top_depth_m = 10.0;
    r.edge_fits[2].top_depth_m = std::numeric_limits<double>::quiet_NaN();  // not measured
    r.edge_fits[3].top_depth_m = 11.0;
    EXPECT_DOUBLE_EQ(*MedianWallTop(r), 11.0);
    r.edge_fits[2].top_depth_m = 10.4;
    EXPECT_DOUBLE_EQ(*MedianWallTop(r), 0.5 * (10.4 + 11.0));  // the middle two of four
}

}  // namespace
}  // namespace hatch
