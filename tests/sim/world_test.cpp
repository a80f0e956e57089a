// Ray casting against the scene: hand-computed hits on each kind of
// surface, occlusion, misses, and an exact plane for the height-field intersection.
#include <cmath>
#include <limits>
#include <stdexcept>

#include <gtest/gtest.h>

#include "hatch/sim/rng.hpp"
#include "hatch/sim/world.hpp"

namespace hatch::sim {
namespace {

/// A 20 × 10 m opening centred on P's origin: coaming top 20 m down, 0.5 m plates reaching 10 m
/// down, the deck at 22 m adjoining the coaming, level cargo at 35 m, floor at 40 m.
Scene BoxScene() {
    Scene s;
    s.hatch.length_m = 20.0;
    s.hatch.width_m = 10.0;
    s.hatch.centre_xy_m = {0.0, 0.0};
    s.hatch.depth_m = 20.0;
    s.hatch.wall_thickness_m = 0.5;
    s.hatch.wall_depth_m = 10.0;
    s.hatch.deck_depth_m = 22.0;
    s.hatch.floor_depth_m = 40.0;
    s.surround.depth_m = 22.0;
    s.surround.gap_m = 0.0;
    s.cargo.level_depth_m = 35.0;
    s.cargo.cell_m = 0.1;
    return s;
}

RayHit CastTo(const World& w, const Eigen::Vector3d& target, double max_range = 200.0) {
    return w.Cast(Eigen::Vector3d::Zero(), target.normalized(), max_range);
}

TEST(SimWorldTest, StraightDownHitsTheLevelCargo) {
    const World w(BoxScene());
    const RayHit h = CastTo(w, {0, 0, 1});
    EXPECT_EQ(h.surface, Surface::kCargo);
    EXPECT_NEAR(h.distance_m, 35.0, 1e-9);
    EXPECT_NEAR(h.cos_incidence, 1.0, 1e-12);
}

TEST(SimWorldTest, CoamingTopInnerFaceAndDeck) {
    const World w(BoxScene());
    // The top face of the x_max plate, between x = 10 and 10.5.
    const Eigen::Vector3d top(10.25, 0.0, 20.0);
    RayHit h = CastTo(w, top);
    EXPECT_EQ(h.surface, Surface::kWall);
    EXPECT_NEAR(h.distance_m, top.norm(), 1e-9);
    EXPECT_NEAR(h.cos_incidence, top.z() / top.norm(), 1e-12);
    // The inner face of the x_max plate at 25 m: the ray passes inside the opening at 20 m.
    const Eigen::Vector3d face(10.0, 1.0, 25.0);
    h = CastTo(w, face);
    EXPECT_EQ(h.surface, Surface::kWall);
    EXPECT_NEAR(h.distance_m, face.norm(), 1e-9);
    EXPECT_NEAR(h.cos_incidence, face.x() / face.norm(), 1e-12);
    // The deck beyond the plate: the ray clears the plate's top (z < 20 there).
    const Eigen::Vector3d deck(15.0, 0.0, 22.0);
    h = CastTo(w, deck);
    EXPECT_EQ(h.surface, Surface::kSurround);
    EXPECT_NEAR(h.distance_m, deck.norm(), 1e-9);
    // The y_min plate's inner face.
    const Eigen::Vector3d yface(2.0, -5.0, 24.0);
    h = CastTo(w, yface);
    EXPECT_EQ(h.surface, Surface::kWall);
    EXPECT_NEAR(h.distance_m, yface.norm(), 1e-9);
}

// A quay draining 2 % along x and 1 % against y: the surround at (x, y) lies 22 + 0.02 x − 0.01 y
// down, hit where the beam meets that plane, with the incidence of its tilted normal.
TEST(SimWorldTest, ASlopedSurroundIsHitOnItsPlane) {
    Scene s = BoxScene();
    s.surround.depth_slope_xy = {0.02, -0.01};
    const World w(s);
    for (const Eigen::Vector2d& xy :
         {Eigen::Vector2d(15.0, 0.0), Eigen::Vector2d(-14.0, 8.0), Eigen::Vector2d(3.0, -9.0)}) {
        const Eigen::Vector3d on(xy.x(), xy.y(), 22.0 + 0.02 * xy.x() - 0.01 * xy.y());
        const RayHit h = CastTo(w, on);
        EXPECT_EQ(h.surface, Surface::kSurround) << xy.transpose();
        EXPECT_NEAR(h.distance_m, on.norm(), 1e-9) << xy.transpose();
        const Eigen::Vector3d n = Eigen::Vector3d(-0.02, 0.01, 1.0).normalized();
        EXPECT_NEAR(h.cos_incidence, std::abs(on.normalized().dot(n)), 1e-12);
    }
    // The level scene's surround is where it was: depth_m under every point.
    const World level(BoxScene());
    EXPECT_NEAR(CastTo(level, {15.0, 0.0, 22.0}).distance_m, std::hypot(15.0, 22.0), 1e-9);
}

TEST(SimWorldTest, MissesReturnNothing) {
    const World w(BoxScene());
    EXPECT_EQ(CastTo(w, {0, 0, -1}).surface, Surface::kNone);       // straight up
    EXPECT_EQ(CastTo(w, {1, 0, 0}).surface, Surface::kNone);        // horizontal
    EXPECT_EQ(CastTo(w, {0, 0, 1}, 30.0).surface, Surface::kNone);  // cargo beyond max range
    EXPECT_EQ(CastTo(w, {1000, 0, 22}).surface, Surface::kNone);    // deck hit ~1000 m away
}

TEST(SimWorldTest, NonFiniteRaysHitNothing) {
    const World w(BoxScene());
    const double nan = std::numeric_limits<double>::quiet_NaN();
    const double inf = std::numeric_limits<double>::infinity();
    EXPECT_EQ(w.Cast({nan, 0, 0}, {0, 0, 1}, 100.0).surface, Surface::kNone);
    EXPECT_EQ(w.Cast({0, 0, 0}, {nan, 0, 1}, 100.0).surface, Surface::kNone);
    EXPECT_EQ(w.Cast({inf, 0, 0}, {0, 0, 1}, 100.0).surface, Surface::kNone);
    EXPECT_EQ(w.Cast({0, 0, 0}, {0, 0, 1}, nan).surface, Surface::kNone);
    EXPECT_TRUE(std::isinf(w.CargoDepthAt(nan, 0.0)));
}

TEST(SimWorldTest, YawedHatchFaceIsWhereTheSceneSays) {
    Scene s = BoxScene();
    s.hatch.centre_xy_m = {2.0, 1.0};
    s.hatch.yaw_deg = 3.0;
    const World w(s);
    // H point (10, 0, 25) on the x_max inner face, by hand: c + Rz(3°)·(10, 0).
    const Eigen::Vector3d face(2.0 + 10.0 * 0.9986295348, 1.0 + 10.0 * 0.0523359562, 25.0);
    const RayHit h = CastTo(w, face);
    EXPECT_EQ(h.surface, Surface::kWall);
    EXPECT_NEAR(h.distance_m, face.norm(), 1e-6);
    const Eigen::Vector3d p_H = w.ToHatch(face);
    EXPECT_NEAR(p_H.x(), 10.0, 1e-6);
    EXPECT_NEAR(p_H.y(), 0.0, 1e-6);
}

TEST(SimWorldTest, ConicalPileOnTheNodeLine) {
    Scene s = BoxScene();
    s.cargo.piles = {{{0.0, 0.0}, 25.0, 45.0}};  // depth 25 + r, down to the level at r = 10
    const World w(s);
    EXPECT_NEAR(w.CargoDepthAt(3.0, 4.0), 30.0, 1e-9);  // a node: r = 5
    EXPECT_NEAR(w.CargoDepthAt(0.0, 0.0), 25.0, 1e-9);
    // Vertical ray at (3, 0): depth 28.
    RayHit h = w.Cast({3.0, 0.0, 0.0}, {0, 0, 1}, 100.0);
    EXPECT_EQ(h.surface, Surface::kCargo);
    EXPECT_NEAR(h.distance_m, 28.0, 1e-9);
    // Slanted ray from the origin at 10° from vertical in the x-z plane: z = x·cot φ meets
    // z = 25 + x at x = 25 / (cot φ − 1). Along y = 0 the interpolated cone is exact.
    const double phi = 10.0 * kDegToRad;
    const double x = 25.0 / (1.0 / std::tan(phi) - 1.0);
    h = CastTo(w, {std::sin(phi), 0.0, std::cos(phi)});
    EXPECT_EQ(h.surface, Surface::kCargo);
    EXPECT_NEAR(h.distance_m, std::hypot(x, 25.0 + x), 1e-9);
    // Normal (−1, 0, 1)/√2 against the ray (sin φ, 0, cos φ): cos(45° + φ); the triangles
    // beside the node line tilt it by ~1e-5.
    EXPECT_NEAR(h.cos_incidence, std::cos(45.0 * kDegToRad + phi), 1e-4);
}

TEST(SimWorldTest, CargoOccludesTheWallBehindIt) {
    Scene s = BoxScene();
    // A pile against the x_max plate, heaped above the coaming top there (depth 19 at x = 10).
    s.cargo.piles = {{{9.0, 0.0}, 18.0, 45.0}};
    const World w(s);
    ASSERT_LT(w.CargoDepthAt(9.95, 0.0), s.hatch.depth_m);
    // Aimed at the plate's inner face 25 m down: the cargo is in the way.
    const Eigen::Vector3d face(10.0, 0.0, 25.0);
    const RayHit h = CastTo(w, face);
    EXPECT_EQ(h.surface, Surface::kCargo);
    EXPECT_LT(h.distance_m, face.norm() - 1.0);
    // Without the pile the same ray reaches the face.
    EXPECT_EQ(CastTo(World(BoxScene()), face).surface, Surface::kWall);
}

TEST(SimWorldTest, CargoAboveTheCoamingIsHitOnItsSide) {
    Scene s = BoxScene();
    s.cargo.piles = {{{9.0, 0.0}, 18.0, 45.0}};  // depth 19 at x = 10
    const World w(s);
    // From outside the hatch, level over the plate's top (z = 19.5 < 20), towards −x.
    const Eigen::Vector3d o(15.0, 0.0, 19.5);
    const Eigen::Vector3d d = Eigen::Vector3d(-1.0, 0.0, 1e-6).normalized();
    const RayHit h = w.Cast(o, d, 100.0);
    EXPECT_EQ(h.surface, Surface::kCargo);
    EXPECT_NEAR(h.distance_m, 5.0, 1e-5);  // the side of the opening at x = 10
}

TEST(SimWorldTest, RaisedSurroundWithGapDeckAndHoleFace) {
    Scene s = BoxScene();
    s.surround.depth_m = 18.0;  // h_o < h_e: scenarios 3 and 4
    s.surround.gap_m = 3.0;     // its edge at x = 10 + 0.5 + 3 = 13.5
    s.hatch.deck_depth_m = 21.5;
    s.hatch.wall_depth_m = 2.0;
    const World w(s);
    // The deck in the gap, between the coaming (10.5) and the outer edge (13.5).
    const Eigen::Vector3d deck(12.0, 0.0, 21.5);
    RayHit h = CastTo(w, deck);
    EXPECT_EQ(h.surface, Surface::kDeck);
    EXPECT_NEAR(h.distance_m, deck.norm(), 1e-9);
    // The outer surface's vertical face, below its top (the ray is inside the hole at 18 m).
    const Eigen::Vector3d face(13.5, 0.0, 19.0);
    h = CastTo(w, face);
    EXPECT_EQ(h.surface, Surface::kSurround);
    EXPECT_NEAR(h.distance_m, face.norm(), 1e-9);
    EXPECT_NEAR(h.cos_incidence, face.x() / face.norm(), 1e-12);
    // Its top, beyond the edge.
    const Eigen::Vector3d top(15.0, 0.0, 18.0);
    h = CastTo(w, top);
    EXPECT_EQ(h.surface, Surface::kSurround);
    EXPECT_NEAR(h.distance_m, top.norm(), 1e-9);
}

TEST(SimWorldTest, FloorSeenUnderShortPlates) {
    Scene s = BoxScene();
    s.surround.depth_m = 18.0;
    s.surround.gap_m = 3.0;
    s.hatch.deck_depth_m = 20.0;  // the deck is level with the coaming top
    s.hatch.wall_depth_m = 0.5;
    s.cargo.level_depth_m = 40.0;  // empty hold: cargo on the floor
    const World w(s);
    const RayHit h = CastTo(w, {0.0, 0.0, 1.0});
    EXPECT_NEAR(h.distance_m, 40.0, 1e-9);
}

TEST(SimWorldTest, GroundBeyondAShallowFloorIsTheOuterSurface) {
    Scene s = BoxScene();
    s.hatch.floor_depth_m = 24.0;  // a car floor above the ground (h_o = 30)
    s.hatch.wall_depth_m = 10.0;
    s.surround.depth_m = 30.0;
    s.cargo.level_depth_m = 24.0;
    const World w(s);
    const Eigen::Vector3d ground(20.0, 0.0, 30.0);
    const RayHit h = CastTo(w, ground);
    EXPECT_EQ(h.surface, Surface::kSurround);
    EXPECT_NEAR(h.distance_m, ground.norm(), 1e-9);
}

TEST(SimWorldTest, GrabBoxHangsInPWhenVisible) {
    Scene s = BoxScene();
    s.hatch.yaw_deg = 3.0;  // the grab is placed in P, not in the (yawed) hatch frame
    s.cycles.grab.enabled = true;
    s.cycles.grab.size_m = {2.0, 2.0, 2.0};
    s.cycles.grab.centre_xy_m = {5.0, 0.0};
    s.cycles.grab.bottom_depth_m = 15.0;
    World w(s);
    const Eigen::Vector3d top(5.0, 0.5, 13.0);          // on the grab's top face
    EXPECT_NE(CastTo(w, top).surface, Surface::kGrab);  // hidden by default
    w.SetGrabVisible(true);
    const RayHit h = CastTo(w, top);
    EXPECT_EQ(h.surface, Surface::kGrab);
    EXPECT_NEAR(h.distance_m, top.norm(), 1e-9);
    // Its side face x = 4, seen from the origin below its top.
    const Eigen::Vector3d side(4.0, 0.0, 14.0);
    EXPECT_NEAR(CastTo(w, side).distance_m, side.norm(), 1e-9);
    w.SetGrabVisible(false);
    EXPECT_NE(CastTo(w, top).surface, Surface::kGrab);
}

// A planar height field is reproduced exactly by the triangles, so every hit must solve the
// plane equation: random rays from above, with a fixed seed.
TEST(SimWorldTest, HeightFieldHitsAPlaneExactly) {
    auto plane = [](double x, double y) { return 30.0 + 0.1 * x + 0.2 * y; };
    const HeightField hf(-10.0, -5.0, 10.0, 5.0, 0.13, plane);
    Rng rng(0xdeadbeef);
    int hits = 0;
    for (int k = 0; k < 2000; ++k) {
        const Eigen::Vector3d o(-5.0 + 10.0 * rng.Uniform(), -3.0 + 6.0 * rng.Uniform(), 0.0);
        const Eigen::Vector3d d =
            Eigen::Vector3d(-0.3 + 0.6 * rng.Uniform(), -0.2 + 0.4 * rng.Uniform(), 1.0)
                .normalized();
        const double t_exact =
            (30.0 + 0.1 * o.x() + 0.2 * o.y() - o.z()) / (d.z() - 0.1 * d.x() - 0.2 * d.y());
        const Eigen::Vector3d p = o + d * t_exact;
        double t = 0.0, c = 0.0;
        const bool hit = hf.Cast(o, d, 0.0, 100.0, t, c);
        const bool inside = std::abs(p.x()) < 10.0 && std::abs(p.y()) < 5.0;
        if (!inside) {
            continue;  // a ray leaving the domain first may legitimately enter through a side
        }
        ASSERT_TRUE(hit) << k;
        EXPECT_NEAR(t, t_exact, 1e-9) << k;
        const Eigen::Vector3d n = Eigen::Vector3d(-0.1, -0.2, 1.0).normalized();
        EXPECT_NEAR(c, std::abs(n.dot(d)), 1e-9) << k;
        ++hits;
    }
    EXPECT_GT(hits, 1000);
}

TEST(SimWorldTest, HeightFieldRefusesTooManyNodes) {
    auto flat = [](double, double) { return 10.0; };
    EXPECT_THROW(HeightField(0.0, 0.0, 1000.0, 1000.0, 0.01, flat), std::invalid_argument);
    EXPECT_THROW(HeightField(0.0, 0.0, 0.0, 1.0, 0.1, flat), std::invalid_argument);
    const HeightField hf(0.0, 0.0, 1.0, 1.0, 0.1, flat);
    double t0 = 0, c0 = 0;
    const double nan = std::numeric_limits<double>::quiet_NaN();
    EXPECT_FALSE(hf.Cast({nan, 0.5, 0}, {0, 0, 1}, 0.0, 100.0, t0, c0));
    EXPECT_FALSE(hf.Cast({0.5, 0.5, 0}, {0, 0, 1}, nan, 100.0, t0, c0));
    EXPECT_TRUE(hf.Cast({0.5, 0.5, 0}, {0, 0, 1}, 0.0, 100.0, t0, c0));
    EXPECT_NEAR(t0, 10.0, 1e-12);
    const HeightField empty;
    double t = 0, c = 0;
    EXPECT_FALSE(empty.Cast({0, 0, 0}, {0, 0, 1}, 0.0, 100.0, t, c));
}

TEST(SimWorldTest, CraterDeepensTheSurface) {
    CargoConfig c;
    c.level_depth_m = 30.0;
    c.craters = {{{1.0, 1.0}, 2.0, 1.0}};
    EXPECT_NEAR(CargoDepthAnalytic(c, 45.0, 1.0, 1.0), 31.0, 1e-12);
    EXPECT_NEAR(CargoDepthAnalytic(c, 45.0, 2.0, 1.0), 30.75, 1e-12);  // r/R = 0.5
    EXPECT_NEAR(CargoDepthAnalytic(c, 45.0, 3.5, 1.0), 30.0, 1e-12);
    EXPECT_NEAR(CargoDepthAnalytic(c, 30.5, 1.0, 1.0), 30.5, 1e-12);  // clamped to the floor
}

}  // namespace
}  // namespace hatch::sim
