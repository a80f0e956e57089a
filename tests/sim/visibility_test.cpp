// Wall visibility for truth.json against geometry worked out by hand: a fan reduced to one
// plane (docs/frames.md: at tilt β it meets depth D at x = D·tan β), a cone of cargo over a known
// stretch of a wall, cargo over every wall, a heap in the line of sight.
#include "hatch/sim/visibility.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <utility>

#include <nlohmann/json.hpp>

#include "hatch/sim/simulator.hpp"

namespace hatch::sim {
namespace {

constexpr std::size_t kXMin = 0, kXMax = 1, kYMin = 2, kYMax = 3;

/// A 20 × 8 m opening centred under the PT, its top 10 m down, the cargo far below it.
Scene Car() {
    Scene s;
    s.hatch.length_m = 20.0;
    s.hatch.width_m = 8.0;
    s.hatch.centre_xy_m = {0.0, 0.0};
    s.hatch.depth_m = 10.0;
    s.hatch.wall_thickness_m = 0.2;
    s.hatch.wall_depth_m = 3.0;
    s.hatch.floor_depth_m = 20.0;
    s.surround.depth_m = 11.0;
    s.cargo.level_depth_m = 15.0;
    s.cargo.cell_m = 0.05;
    s.pt.sweep_from_deg = -60.0;
    s.pt.sweep_to_deg = 60.0;
    return s;
}

std::array<WallVisibility, 4> Visibility(const Scene& s) {
    World world(s);
    const PtMount mount =
        PtMount::FromXyzRpy(s.pt.mount_xyz_m, s.pt.mount_rpy_deg, s.pt.tilt_axis_offset_m);
    return ComputeWallVisibility(s, mount, {s.hatch.centre_xy_m, s.hatch.yaw_deg * kDegToRad},
                                 world);
}

TEST(SimVisibilityTest, AnOpenHatchInsideTheSweepIsSeenWhole) {
    for (const WallVisibility& w : Visibility(Car())) {
        EXPECT_DOUBLE_EQ(w.fraction, 1.0);
        EXPECT_TRUE(w.in_view);
    }
    const auto v = Visibility(Car());
    EXPECT_NEAR(v[kXMin].longest_m, 8.0, 1e-9);
    EXPECT_NEAR(v[kYMin].longest_m, 20.0, 1e-9);
}

TEST(SimVisibilityTest, TheSweepEndsWhereItsPlaneMeetsTheTopEdge) {
    // Every beam in the spin plane: the sweep's last tilt atan(5 / 10) reaches x = 5 m at the
    // coaming's depth, so the long walls are seen from x = −10 to 5 (3/4 of them) and x_max,
    // at x = 10, not at all.
    Scene s = Car();
    s.sensor.vertical_angles_deg.fill(0.0);
    s.pt.sweep_to_deg = std::atan(0.5) * kRadToDeg;
    const auto v = Visibility(s);
    EXPECT_DOUBLE_EQ(v[kXMin].fraction, 1.0);
    EXPECT_DOUBLE_EQ(v[kXMax].fraction, 0.0);
    EXPECT_FALSE(v[kXMax].in_view);
    for (const std::size_t side : {kYMin, kYMax}) {
        EXPECT_NEAR(v[side].fraction, 0.75, 0.003);
        EXPECT_NEAR(v[side].longest_m, 15.0, 0.06);
        EXPECT_TRUE(v[side].in_view);
    }
    // The same sweep turned the other way round sees the other end.
    s.pt.sweep_from_deg = -std::atan(0.5) * kRadToDeg;
    s.pt.sweep_to_deg = 60.0;
    const auto w = Visibility(s);
    EXPECT_DOUBLE_EQ(w[kXMin].fraction, 0.0);
    EXPECT_DOUBLE_EQ(w[kXMax].fraction, 1.0);
    EXPECT_NEAR(w[kYMin].fraction, 0.75, 0.003);
}

TEST(SimVisibilityTest, TheBeamsTheSweepCarriesOverAWallAreCounted) {
    // Beams 1° apart, elevations −7° … 0°. In the x–z plane a beam of elevation e at tilt β
    // points φ = β + e from the vertical (docs/frames.md sign check), and the middle of x_max's top
    // face (x = 10.1 m, 10 m down; the opening is 0.8 m wide, so y barely matters) is at
    // φ = 45.28°: a sweep to 47.8° carries the beams e ≥ −2.5° over it (three), one to 49.8°
    // e ≥ −4.5° (five), one to 44.8° none.
    Scene s = Car();
    s.hatch.width_m = 0.8;
    s.sensor.vertical_angles_deg = {-7, -6, -5, -4, -3, -2, -1, 0};
    s.pt.sweep_to_deg = 47.8;
    EXPECT_DOUBLE_EQ(Visibility(s)[kXMax].fraction, 1.0);  // one beam is enough by default
    s.pt.sweep_to_deg = 44.8;
    EXPECT_DOUBLE_EQ(Visibility(s)[kXMax].fraction, 0.0);
    EXPECT_DOUBLE_EQ(Visibility(s)[kXMin].fraction, 1.0);  // −45.28° − e: inside for every e
    // Asking for four beams.
    World world(s);
    const PtMount mount = PtMount::FromXyzRpy(s.pt.mount_xyz_m, s.pt.mount_rpy_deg, {});
    VisibilityConfig four;
    four.min_beams = 4;
    for (const auto& [to_deg, fraction] : {std::pair{47.8, 0.0}, std::pair{49.8, 1.0}}) {
        s.pt.sweep_to_deg = to_deg;
        EXPECT_DOUBLE_EQ(
            ComputeWallVisibility(s, mount, {s.hatch.centre_xy_m, 0.0}, world, four)[kXMax]
                .fraction,
            fraction)
            << to_deg;
    }
}

TEST(SimVisibilityTest, TheFaceIsWhatTheCargoLeavesOfTheWallAboveIt) {
    Scene s = Car();
    EXPECT_DOUBLE_EQ(Visibility(s)[kYMin].face_m, 3.0);  // 5 m to the cargo, the plate 3 m deep
    s.cargo.level_depth_m = 10.3;
    for (const WallVisibility& w : Visibility(s)) {
        EXPECT_NEAR(w.face_m, 0.3, 1e-9);
    }
    s.cargo.level_depth_m = 9.0;  // above the top: nothing left, nothing visible
    EXPECT_DOUBLE_EQ(Visibility(s)[kYMin].face_m, 0.0);
}

TEST(SimVisibilityTest, ACargoConeOverAWallHidesTheStretchItCovers) {
    // A 45° cone whose apex is 1 m above the coaming top, centred on the y_max edge: above the
    // top within 1 m of its centre, so 2 m of the 20 m wall are buried.
    Scene s = Car();
    s.cargo.piles.push_back({{0.0, 4.0}, 9.0, 45.0});
    const auto v = Visibility(s);
    EXPECT_NEAR(v[kYMax].fraction, 0.9, 0.006);
    EXPECT_NEAR(v[kYMax].longest_m, 9.0, 0.06);
    EXPECT_TRUE(v[kYMax].in_view);
    EXPECT_DOUBLE_EQ(v[kYMin].fraction, 1.0);
    EXPECT_DOUBLE_EQ(v[kXMin].fraction, 1.0);
    // The same cone against the 8 m end wall, in its middle: 2 m of 8.
    s.cargo.piles = {{{-10.0, 0.0}, 9.0, 45.0}};
    const auto e = Visibility(s);
    EXPECT_NEAR(e[kXMin].fraction, 0.75, 0.007);
    EXPECT_NEAR(e[kXMin].longest_m, 3.0, 0.06);
    // Buried but for 0.8 m in one piece: less than a line can be drawn through, out of view.
    s.cargo.piles = {{{-10.0, 0.0}, 6.8, 45.0}};  // 3.2 m above the top: covers y ∈ ±3.2
    const auto b = Visibility(s);
    EXPECT_NEAR(b[kXMin].longest_m, 0.8, 0.06);
    EXPECT_FALSE(b[kXMin].in_view);
}

TEST(SimVisibilityTest, CargoAboveTheTopEverywhereHidesEveryWall) {
    Scene s = Car();
    s.cargo.level_depth_m = 9.5;
    for (const WallVisibility& w : Visibility(s)) {
        EXPECT_DOUBLE_EQ(w.fraction, 0.0);
        EXPECT_FALSE(w.in_view);
    }
}

TEST(SimVisibilityTest, AHeapInTheLineOfSightHidesAWallItDoesNotCover) {
    // A steep heap 3 m inside the x_max wall rising 5 m above the top: no cargo reaches the
    // coaming top at the wall (the flank is 13 m down there), but the sight lines from the PT
    // to the middle of that wall pass through it.
    Scene s = Car();
    s.cargo.piles.push_back({{7.0, 0.0}, 5.0, 70.0});
    World world(s);
    EXPECT_GT(world.CargoDepthAt(9.99, 0.0), s.hatch.depth_m);
    const auto v = Visibility(s);
    EXPECT_LT(v[kXMax].fraction, 0.9);
    EXPECT_GT(v[kXMax].fraction, 0.0);
    EXPECT_DOUBLE_EQ(v[kXMin].fraction, 1.0);
}

TEST(SimVisibilityTest, TruthCarriesItPerCycleAndFollowsTheHatch) {
    // The hatch steps 6 m along +x after the first cycle, and the sweep (one plane again) ends
    // at x = 12 m: cycle 0's x_max wall (x = 10 m) is in it, cycle 1's (x = 16 m) is not.
    Scene s = Car();
    s.sensor.vertical_angles_deg.fill(0.0);
    s.pt.sweep_to_deg = std::atan(1.2) * kRadToDeg;  // x = 12 m
    s.pt.speed_deg_s = 60.0;
    s.pt.return_speed_deg_s = 120.0;
    s.cycles.count = 2;
    s.cycles.period_s = 5.0;
    s.cycles.motion.step_at_cycle = 1;
    s.cycles.motion.step_xy_m = {6.0, 0.0};
    const Simulator sim(s);
    ASSERT_EQ(sim.truth().size(), 2U);
    ASSERT_TRUE(sim.truth()[0].walls.has_value());
    EXPECT_DOUBLE_EQ((*sim.truth()[0].walls)[kXMax].fraction, 1.0);
    EXPECT_DOUBLE_EQ((*sim.truth()[1].walls)[kXMax].fraction, 0.0);  // at x = 16 m
    // Cycle 1's long walls run from x = −4 to 16: seen up to 12, 16 of 20 m.
    EXPECT_NEAR((*sim.truth()[1].walls)[kYMin].fraction, 0.8, 0.003);
    const nlohmann::json j = TruthToJson(sim.scene(), sim.truth());
    const nlohmann::json& c1 = j["cycles"][1];
    EXPECT_EQ(c1["walls_visible"]["x_max"], false);
    EXPECT_EQ(c1["walls_visible"]["x_min"], true);
    EXPECT_NEAR(c1["walls_visible_fraction"]["y_min"].get<double>(), 0.8, 0.003);
    EXPECT_NEAR(c1["walls_visible_longest_m"]["y_min"].get<double>(), 16.0, 0.06);
    EXPECT_NEAR(c1["walls_face_m"]["x_min"].get<double>(), 3.0, 1e-9);
    // Truth made without the simulator says nothing about visibility.
    EXPECT_FALSE(ComputeHatchTruth(s.hatch, {}).walls.has_value());
    EXPECT_FALSE(
        TruthToJson(s, {ComputeHatchTruth(s.hatch, {})})["cycles"][0].contains("walls_visible"));
}

}  // namespace
}  // namespace hatch::sim
