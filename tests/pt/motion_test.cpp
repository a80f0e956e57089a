// Motion profile: closed-form trapezoid and triangle against hand computations.
#include "hatch/pt/motion.hpp"

#include <gtest/gtest.h>

namespace hatch::pt {
namespace {

TEST(MotionProfile, TrapezoidFromRest) {
    // 0 → 10 at 8/s, 16/s²: accelerate 0.5 s (2 units), cruise 0.75 s (6), brake 0.5 s (2).
    const MotionProfile m = MotionProfile::Plan(1.0, 0.0, 0.0, 10.0, 8.0, 16.0);
    EXPECT_NEAR(m.end_time_s(), 2.75, 1e-12);
    EXPECT_NEAR(m.At(1.0).pos, 0.0, 1e-12);
    EXPECT_NEAR(m.At(1.25).pos, 0.5, 1e-12);  // ½·16·0.25²
    EXPECT_NEAR(m.At(1.5).pos, 2.0, 1e-12);
    EXPECT_NEAR(m.At(1.5).vel, 8.0, 1e-12);
    EXPECT_NEAR(m.At(2.0).pos, 6.0, 1e-12);
    EXPECT_NEAR(m.At(2.5).pos, 9.5, 1e-12);
    EXPECT_FALSE(m.At(2.7).done);
    EXPECT_TRUE(m.At(2.75).done);
    EXPECT_DOUBLE_EQ(m.At(9.0).pos, 10.0);
    EXPECT_DOUBLE_EQ(m.At(0.0).pos, 0.0);  // before the start: the start state
}

TEST(MotionProfile, TriangleAndNegativeDirection) {
    // 0 → −1 at 8/s, 4/s²: peak sqrt(4·1) = 2 < 8, 0.5 s each way.
    const MotionProfile m = MotionProfile::Plan(0.0, 0.0, 0.0, -1.0, 8.0, 4.0);
    EXPECT_NEAR(m.end_time_s(), 1.0, 1e-12);
    EXPECT_NEAR(m.At(0.5).pos, -0.5, 1e-12);
    EXPECT_NEAR(m.At(0.5).vel, -2.0, 1e-12);
}

TEST(MotionProfile, TurnRoundWhenMovingAway) {
    // At 0 moving +4/s, target −2, accel 4: brake 1 s to +2, then triangle 2 → −2 (4 units,
    // peak 4, 1 s + 1 s). Ends at t = 3.
    const MotionProfile m = MotionProfile::Plan(0.0, 0.0, 4.0, -2.0, 10.0, 4.0);
    EXPECT_NEAR(m.At(1.0).pos, 2.0, 1e-12);
    EXPECT_NEAR(m.At(1.0).vel, 0.0, 1e-12);
    EXPECT_NEAR(m.end_time_s(), 3.0, 1e-12);
    EXPECT_NEAR(m.At(2.0).pos, 0.0, 1e-12);
    EXPECT_DOUBLE_EQ(m.At(3.5).pos, -2.0);
}

TEST(MotionProfile, SlowDownToNewSpeedLimit) {
    // Moving at 10/s, new limit 2/s, accel 8: slow down 1 s (6 units), cruise, brake 0.25 s.
    const MotionProfile m = MotionProfile::Plan(0.0, 0.0, 10.0, 20.0, 2.0, 8.0);
    EXPECT_NEAR(m.At(1.0).pos, 6.0, 1e-12);
    EXPECT_NEAR(m.At(1.0).vel, 2.0, 1e-12);
    EXPECT_NEAR(m.At(m.end_time_s()).pos, 20.0, 1e-12);
    EXPECT_NEAR(m.end_time_s(), 1.0 + (20.0 - 6.0 - 0.25) / 2.0 + 0.25, 1e-12);
}

TEST(MotionProfile, DegenerateInputsHold) {
    const MotionProfile m = MotionProfile::Plan(0.0, 3.0, 0.0, 5.0, 0.0, 1.0);
    EXPECT_DOUBLE_EQ(m.At(10.0).pos, 3.0);
    EXPECT_TRUE(m.At(10.0).done);
    const MotionProfile z = MotionProfile::Plan(0.0, 3.0, 0.0, 3.0, 1.0, 1.0);
    EXPECT_TRUE(z.At(0.0).done);
}

TEST(PtKinematics, SweepAtConstantSpeedAfterRamp) {
    PtKinematics k({30.0, 60.0}, {30.0, 60.0}, 0.0, -20.0);
    k.Command(0.0, 0.0, 20.0, 8.0, 8.0);
    // Ramp 8/60 s; then 8 deg/s; total 40/8 + 8/60 s.
    EXPECT_NEAR(k.Tilt(1.0).vel, 8.0, 1e-12);
    EXPECT_NEAR(k.Tilt(2.0).pos - k.Tilt(1.0).pos, 8.0, 1e-12);
    EXPECT_TRUE(k.Tilt(5.2).done);
    EXPECT_TRUE(k.Pan(0.0).done);
    k.Command(1.0, 0.0, -100.0, 100.0, 100.0);  // speed clamped to 30
    EXPECT_NEAR(k.Tilt(3.0).vel, -30.0, 1e-12);
}

}  // namespace
}  // namespace hatch::pt
