#include "hatch/transform.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

namespace hatch {
namespace {

constexpr double kPi = std::numbers::pi;

TEST(RotationFromRpy, IsRzRyRx) {
    // Hand computation: roll 90° maps y to z; then pitch 0, yaw 90° maps x to y.
    const Eigen::Matrix3d R = RotationFromRpy(kPi / 2, 0.0, kPi / 2);
    const Eigen::Vector3d y = R * Eigen::Vector3d::UnitY();  // Rx: y→z; Rz keeps z
    EXPECT_NEAR(y.z(), 1.0, 1e-12);
    const Eigen::Vector3d x = R * Eigen::Vector3d::UnitX();  // Rx keeps x; Rz: x→y
    EXPECT_NEAR(x.y(), 1.0, 1e-12);
}

TEST(TransformPL, IdentityAtZeroAnglesWithIdentityMount) {
    const TransformPL T = TransformPL::At(PtMount{}, 0.0, 0.0);
    const Eigen::Vector3f p = T.Apply(Eigen::Vector3f(1.0F, 2.0F, 3.0F));
    EXPECT_FLOAT_EQ(p.x(), 1.0F);
    EXPECT_FLOAT_EQ(p.y(), 2.0F);
    EXPECT_FLOAT_EQ(p.z(), 3.0F);
}

// The sign check of docs/frames.md: with the default swipe mount (rpy [0, 90, 0]) the spin axis
// lies along x at tilt 0, so the scan plane is y-z; a positive tilt moves the footprint to +x,
// meeting depth D at x = D·tan β.
TEST(TransformPL, SwipeMountFootprintMovesTowardsPlusXWithTilt) {
    const PtMount mount = PtMount::FromXyzRpy({0, 0, 0}, {0, 90, 0});
    const Eigen::Vector3d spin_axis_T = mount.R_TL * Eigen::Vector3d::UnitZ();
    EXPECT_NEAR(std::abs(spin_axis_T.x()), 1.0, 1e-12);

    const double beta = 10.0 * kPi / 180.0;
    const TransformPL T = TransformPL::At(mount, 0.0, beta);
    // A beam in the L x-y plane (elevation 0) whose image in P points straight down at tilt 0:
    // find it, then check where it meets depth D at tilt β.
    const TransformPL T0 = TransformPL::At(mount, 0.0, 0.0);
    const Eigen::Vector3d down_L = T0.R_PL().cast<double>().transpose() * Eigen::Vector3d::UnitZ();
    EXPECT_NEAR(down_L.z(), 0.0, 1e-6);  // lies in the scan plane
    const Eigen::Vector3d dir_P = T.R_PL().cast<double>() * down_L;
    const double D = 30.0;
    const double x_at_D = dir_P.x() / dir_P.z() * D;
    EXPECT_NEAR(x_at_D, D * std::tan(beta), 1e-4);
}

TEST(TransformPL, TranslationsFollowTheChain) {
    // t_TL = (0, 0, 0.5) in T; t_BT = (0.1, 0, 0) in B; pan 90°, tilt 0:
    // p_P = Rz(90°)·(p_L + t_TL + t_BT); p_L = 0 → Rz(90°)·(0.1, 0, 0.5) = (0, 0.1, 0.5).
    PtMount m;
    m.t_TL_m = {0.0, 0.0, 0.5};
    m.t_BT_m = {0.1, 0.0, 0.0};
    const TransformPL T = TransformPL::At(m, kPi / 2, 0.0);
    const Eigen::Vector3f p = T.Apply(Eigen::Vector3f::Zero());
    EXPECT_NEAR(p.x(), 0.0F, 1e-6F);
    EXPECT_NEAR(p.y(), 0.1F, 1e-6F);
    EXPECT_NEAR(p.z(), 0.5F, 1e-6F);
}

TEST(TransformPL, TiltRotatesAboutBodyY) {
    // Ry(β)·(1, 0, 0) = (cos β, 0, −sin β).
    const double beta = 0.3;
    const TransformPL T = TransformPL::At(PtMount{}, 0.0, beta);
    const Eigen::Vector3f p = T.Apply(Eigen::Vector3f(1.0F, 0.0F, 0.0F));
    EXPECT_NEAR(p.x(), std::cos(beta), 1e-6);
    EXPECT_NEAR(p.z(), -std::sin(beta), 1e-6);
}

TEST(TransformWP, YawAndOffset) {
    TransformWP T;
    T.yaw_rad = kPi / 2;
    T.t_WP_m = {100.0, 50.0, 0.0};
    const Eigen::Vector2d w = T.Apply2({1.0, 0.0});
    EXPECT_NEAR(w.x(), 100.0, 1e-12);
    EXPECT_NEAR(w.y(), 51.0, 1e-12);
}

}  // namespace
}  // namespace hatch
