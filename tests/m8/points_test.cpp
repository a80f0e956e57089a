// Point stage tests: the hand-made packet's x, y, z (to 1e-6), the "all" duplicate rule, the range
// gate, L → P through TransformPL and the geofence, and a caller buffer that is too small.
#include "hatch/m8/points.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <random>

#include "hatch/m8/codec.hpp"
#include "test_packets.hpp"

namespace hatch::m8 {
namespace {

DecodedPacket WorkedExample() {
    DecodedPacket d;
    const auto bytes = testing::Encode(testing::WorkedExampleSpec());
    EXPECT_EQ(DecodePacket(bytes, {}, d), Reject::kNone);
    return d;
}

TEST(M8Points, WorkedExampleReturn0) {
    const DecodedPacket d = WorkedExample();
    PointProjector proj;  // return 0, [0, 500] m, default vertical table
    std::array<LPoint, PointProjector::kMaxPointsPerFiring> out;
    PointCounters c;
    const std::size_t n = proj.FiringToL(d, d.firings[0], out, c);
    ASSERT_EQ(n, 3u);
    EXPECT_EQ(c.invalid, 5u);  // rings 1-5
    EXPECT_EQ(c.emitted, 3u);
    struct Want {
        int laser;
        double x, y, z;
        int intensity;
    };
    const Want want[] = {{0, 3.357713, 3.357713, -1.565735, 100},
                         {6, 7.071068, 7.071068, 0.0, 200},
                         {7, 1.765016, 1.765016, 0.139423, 255}};
    for (std::size_t i = 0; i < 3; ++i) {
        EXPECT_EQ(out[i].laser, want[i].laser);
        EXPECT_EQ(out[i].return_index, 0);
        EXPECT_NEAR(out[i].x_m, want[i].x, 1e-6);
        EXPECT_NEAR(out[i].y_m, want[i].y, 1e-6);
        EXPECT_NEAR(out[i].z_m, want[i].z, 1e-6);
        EXPECT_EQ(out[i].intensity, want[i].intensity);
    }
    EXPECT_NEAR(out[0].range_m, 5.0, 1e-12);
}

TEST(M8Points, WorkedExampleAllModeDropsDuplicate) {
    const DecodedPacket d = WorkedExample();
    PointConfig cfg;
    cfg.return_selection = ReturnSelection::kAll;
    PointProjector proj(cfg);
    std::array<LPoint, PointProjector::kMaxPointsPerFiring> out;
    PointCounters c;
    const std::size_t n = proj.FiringToL(d, d.firings[0], out, c);
    // Laser 0 and 7: return 0 only; laser 6: return 0 dropped (equals return 2), 1 and 2 kept.
    ASSERT_EQ(n, 4u);
    EXPECT_EQ(c.duplicate, 1u);
    const LPoint* l6r1 = nullptr;
    const LPoint* l6r2 = nullptr;
    for (std::size_t i = 0; i < n; ++i) {
        if (out[i].laser == 6 && out[i].return_index == 1)
            l6r1 = &out[i];
        if (out[i].laser == 6 && out[i].return_index == 2)
            l6r2 = &out[i];
        EXPECT_FALSE(out[i].laser == 6 && out[i].return_index == 0);
    }
    ASSERT_NE(l6r1, nullptr);
    ASSERT_NE(l6r2, nullptr);
    EXPECT_NEAR(l6r1->x_m, 5.656854, 1e-6);
    EXPECT_NEAR(l6r1->y_m, 5.656854, 1e-6);
    EXPECT_NEAR(l6r1->z_m, 0.0, 1e-12);
    EXPECT_EQ(l6r1->intensity, 50);
    EXPECT_NEAR(l6r2->x_m, 7.071068, 1e-6);
    EXPECT_EQ(l6r2->intensity, 200);
}

TEST(M8Points, VerticalAngleTableAndOverride) {
    PointProjector def;
    EXPECT_DOUBLE_EQ(def.config().vertical_angles_rad[0], -0.318505);
    EXPECT_DOUBLE_EQ(def.config().vertical_angles_rad[7], 0.0557982);
    EXPECT_NEAR(def.CosH(2600), 0.0, 1e-12);
    EXPECT_NEAR(def.SinH(2600), 1.0, 1e-12);
    EXPECT_NEAR(def.CosH(5200), -1.0, 1e-12);
    // A per-unit table replaces the default: laser 0 at +0.1 rad.
    PointConfig cfg;
    cfg.vertical_angles_rad[0] = 0.1;
    PointProjector proj(cfg);
    const DecodedPacket d = WorkedExample();
    std::array<LPoint, 24> out;
    PointCounters c;
    ASSERT_EQ(proj.FiringToL(d, d.firings[0], out, c), 3u);
    EXPECT_NEAR(out[0].z_m, 5.0 * std::sin(0.1), 1e-12);
    cfg.vertical_angles_rad[3] = std::nan("");
    EXPECT_THROW(PointProjector{cfg}, std::invalid_argument);
}

TEST(M8Points, RangeGateInclusive) {
    DecodedPacket d = WorkedExample();
    PointConfig cfg;
    cfg.min_range_m = 2.5;  // laser 7 is exactly 2.5 m: kept
    cfg.max_range_m = 5.0;  // laser 0 exactly 5 m: kept; laser 6 at 10 m: out
    PointProjector proj(cfg);
    std::array<LPoint, 24> out;
    PointCounters c;
    EXPECT_EQ(proj.FiringToL(d, d.firings[0], out, c), 2u);
    EXPECT_EQ(c.out_of_range, 1u);
    cfg.min_range_m = 6;
    cfg.max_range_m = 5;
    EXPECT_THROW(PointProjector{cfg}, std::invalid_argument);
}

TEST(M8Points, OldBodyVersionUsesCentimetres) {
    auto spec = testing::WorkedExampleSpec();
    spec.body_version = 4;
    spec.firings[0].distance_raw[0][6] = 1234;  // 12.34 m at 10 mm units
    DecodedPacket d;
    ASSERT_EQ(DecodePacket(testing::Encode(spec), {}, d), Reject::kNone);
    PointConfig cfg;
    cfg.max_range_m = 10000;
    PointProjector proj(cfg);
    std::array<LPoint, 24> out;
    PointCounters c;
    ASSERT_EQ(proj.FiringToL(d, d.firings[0], out, c), 3u);
    EXPECT_NEAR(out[1].range_m, 12.34, 1e-9);
    EXPECT_NEAR(out[0].range_m, 5000.0, 1e-9);  // 500 000 × 1 cm
}

TEST(M8Points, PFrameMatchesTransformOfLPoints) {
    std::mt19937 rng(42);
    const auto spec = testing::RandomSpec(rng, kTypeM8Full, 5, 0, 100, 2);
    DecodedPacket d;
    ASSERT_EQ(DecodePacket(testing::Encode(spec), {}, d), Reject::kNone);
    PointConfig cfg;
    cfg.return_selection = ReturnSelection::kAll;
    PointProjector proj(cfg);
    const PtMount mount = PtMount::FromXyzRpy({0.1, 0.0, -0.2}, {0, 90, 0});
    const TransformPL T = TransformPL::At(mount, 0.3, -0.2);
    Geofence everything{-1e4, 1e4, -1e4, 1e4, -1e4, 1e4};
    for (std::size_t k = 0; k < 50; ++k) {
        std::array<LPoint, 24> lp;
        std::array<Eigen::Vector3f, 24> pp;
        PointCounters cl, cp;
        const std::size_t nl = proj.FiringToL(d, d.firings[k], lp, cl);
        const std::size_t np = proj.FiringToP(d, d.firings[k], T, everything, pp, cp);
        ASSERT_EQ(nl, np);
        for (std::size_t i = 0; i < nl; ++i) {
            const Eigen::Vector3d want = T.ApplyD({lp[i].x_m, lp[i].y_m, lp[i].z_m});
            // float path: relative 1e-6 of ranges up to 200 m, plus the rotation in float
            EXPECT_NEAR(pp[i].x(), want.x(), 1e-4 + 1e-6 * lp[i].range_m);
            EXPECT_NEAR(pp[i].y(), want.y(), 1e-4 + 1e-6 * lp[i].range_m);
            EXPECT_NEAR(pp[i].z(), want.z(), 1e-4 + 1e-6 * lp[i].range_m);
        }
    }
}

TEST(M8Points, GeofenceAndNoRoomCounted) {
    const DecodedPacket d = WorkedExample();
    PointProjector proj;
    const TransformPL identity;
    // Only laser 6 (7.07, 7.07, 0) falls inside this fence.
    Geofence fence{5, 8, 5, 8, -1, 1};
    std::array<Eigen::Vector3f, 24> pp;
    PointCounters c;
    ASSERT_EQ(proj.FiringToP(d, d.firings[0], identity, fence, pp, c), 1u);
    EXPECT_NEAR(pp[0].x(), 7.071068f, 1e-5f);
    EXPECT_EQ(c.out_of_fence, 2u);
    EXPECT_EQ(c.invalid, 5u);
    // A buffer of one slot with an open fence: one written, two counted, nothing overrun.
    Geofence open{-100, 100, -100, 100, -100, 100};
    std::array<Eigen::Vector3f, 1> one;
    PointCounters c2;
    EXPECT_EQ(proj.FiringToP(d, d.firings[0], identity, open, one, c2), 1u);
    EXPECT_EQ(c2.no_room, 2u);
    std::array<LPoint, 0> none;
    PointCounters c3;
    EXPECT_EQ(proj.FiringToL(d, d.firings[0], none, c3), 0u);
    EXPECT_EQ(c3.no_room, 3u);
}

TEST(M8Points, EmptyFiringGivesNothing) {
    DecodedPacket d;
    ASSERT_EQ(DecodePacket(testing::Encode(PacketSpec{}), {}, d), Reject::kNone);
    PointProjector proj;
    std::array<LPoint, 24> out;
    PointCounters c;
    EXPECT_EQ(proj.FiringToL(d, d.firings[3], out, c), 0u);
    EXPECT_EQ(c.invalid, 8u);
}

}  // namespace
}  // namespace hatch::m8
