#include "hatch/mount_fit.hpp"

#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include <cmath>
#include <numbers>
#include <random>
#include <stdexcept>
#include <vector>

namespace hatch {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

Eigen::Matrix3d Exp(const Eigen::Vector3d& d) {
    return d.norm() < 1e-15 ? Eigen::Matrix3d::Identity()
                            : Eigen::AngleAxisd(d.norm(), d.normalized()).matrix();
}

struct Ground {
    double depth_m = 25.0;
    double half_x = 20.0, half_y = 12.0;
    double box_height_m = 0.0;
    Eigen::Vector2d slope = Eigen::Vector2d::Zero();  // depth per metre along x, y
    double pan_deg = 0.0;
};

// What a swipe sweep sees of a scene: the M8's eight beams (the vendor's elevations), every
// degree of its spin, every degree of tilt over ±40° at one pan, cast with the TRUE mount against
// ground at `depth_m` (plus its slope) over |x| ≤ half_x, |y| ≤ half_y, and a box (a rail car's
// walls, off the surface) standing `box_height_m` above it over |x| ≤ 6, |y| ≤ 1.5 when that is
// > 0. The samples carry what the M8 measured: the point in L (range noise σ 0.02 m) and the PT
// angles.
std::vector<MountSample> Sweep(const Eigen::Matrix3d& R_TL_true, const Ground& g) {
    const std::array<double, 8> elevation_deg = {-18.249, -15.424, -12.491, -9.465,
                                                 -6.360,  -3.197,  0.0,     3.197};
    std::mt19937 rng(7);
    std::normal_distribution<double> noise(0.0, 0.02);
    std::vector<MountSample> out;
    for (int t = -40; t <= 40; ++t) {
        const double beta = t * kDeg;
        const Eigen::Matrix3d R_PT =
            Eigen::AngleAxisd(g.pan_deg * kDeg, Eigen::Vector3d::UnitZ()).matrix() *
            Eigen::AngleAxisd(beta, Eigen::Vector3d::UnitY()).matrix();
        for (int h = 0; h < 360; ++h) {
            for (const double v_deg : elevation_deg) {
                const double v = v_deg * kDeg, hr = h * kDeg;
                const Eigen::Vector3d d_L(std::cos(v) * std::cos(hr), std::cos(v) * std::sin(hr),
                                          std::sin(v));
                const Eigen::Vector3d d_P = R_PT * R_TL_true * d_L;
                if (d_P.z() <= 0.05) {
                    continue;
                }
                // The ground z = D + a·x + b·y along the ray t·d_P.
                const double across = d_P.z() - g.slope.x() * d_P.x() - g.slope.y() * d_P.y();
                if (across <= 0.05) {
                    continue;
                }
                double range = g.depth_m / across;
                Eigen::Vector3d p = range * d_P;
                if (g.box_height_m > 0.0) {
                    const double top = g.depth_m - g.box_height_m;
                    const Eigen::Vector3d q = top / d_P.z() * d_P;
                    if (std::abs(q.x()) <= 6.0 && std::abs(q.y()) <= 1.5) {
                        range = top / d_P.z();
                        p = q;
                    }
                }
                if (std::abs(p.x()) > g.half_x || std::abs(p.y()) > g.half_y) {
                    continue;
                }
                range += noise(rng);
                MountSample s;
                s.p_L = (range * d_L).cast<float>();
                s.pan_rad = static_cast<float>(g.pan_deg * kDeg);
                s.tilt_rad = static_cast<float>(beta);
                out.push_back(s);
            }
        }
    }
    return out;
}

std::vector<MountSample> Sweep(const Eigen::Matrix3d& R_TL_true,
                               double depth_m,
                               double half_x,
                               double half_y,
                               double box_height_m = 0.0) {
    Ground g;
    g.depth_m = depth_m;
    g.half_x = half_x;
    g.half_y = half_y;
    g.box_height_m = box_height_m;
    return Sweep(R_TL_true, g);
}

const Eigen::Vector3d kSwipeRpy(0.0, 90.0, 0.0);

MountFitResult FitWithError(const Eigen::Vector3d& error_deg, double box_height_m = 0.0) {
    const PtMount config = PtMount::FromXyzRpy({0, 0, 0}, kSwipeRpy);
    const Eigen::Matrix3d R_true = Exp(error_deg * kDeg) * config.R_TL;
    const std::vector<MountSample> samples = Sweep(R_true, 25.0, 20.0, 12.0, box_height_m);
    return FitMountToLevelSurface(samples, config, kSwipeRpy);
}

// A mount 0.25° off about the tilt axis tilts level ground by 0.25° along x: 0.087 m over ±10 m,
// which is also the 0.11 m every corner of a hatch 25 m down would be moved. The fit must give
// the error back to a small part of it, and its σ must cover what is left.
TEST(MountFit, RecoversAnErrorAboutTheTiltAxis) {
    const Eigen::Vector3d error_deg(0.0, 0.25, 0.0);
    const MountFitResult r = FitWithError(error_deg);
    ASSERT_TRUE(r.ok) << r.reason;
    for (int i = 0; i < 3; ++i) {
        EXPECT_NEAR(r.delta_rad(i) / kDeg, error_deg(i), 0.01) << "axis " << i;
    }
    EXPECT_LT(std::abs(r.delta_rad.y() / kDeg - 0.25), 4.0 * r.sigma_rad.y() / kDeg + 1e-4);
    EXPECT_NEAR(r.depth_m, 25.0, 0.01);
    EXPECT_LT(r.rms_after_m, r.rms_before_m);
    EXPECT_NEAR(r.rms_after_m, 0.02, 0.01);  // the range noise, nothing of the tilt left
}

// About T's x (the spin axis of the swipe mount) the error tilts the ground across the sweep;
// about T's z it twists it with the tilt angle. Both at once, with a box standing on the ground
// (its top is not the reference and must be left out).
TEST(MountFit, RecoversErrorsAboutTheSpinAxisAndTheVerticalBesideABox) {
    const Eigen::Vector3d error_deg(-0.2, 0.1, 0.15);
    const MountFitResult r = FitWithError(error_deg, 2.5);
    ASSERT_TRUE(r.ok) << r.reason;
    ASSERT_TRUE(r.z_fitted);
    EXPECT_NEAR(r.delta_rad.x() / kDeg, -0.2, 0.01);
    EXPECT_NEAR(r.delta_rad.y() / kDeg, 0.1, 0.01);
    EXPECT_NEAR(r.delta_rad.z() / kDeg, 0.15, 0.03);
    EXPECT_NEAR(r.depth_m, 25.0, 0.01);
    // The corrected mount is the true one, and its rpy give it back through docs/frames.md's chain.
    const Eigen::Matrix3d R_true =
        Exp(error_deg * kDeg) * PtMount::FromXyzRpy({0, 0, 0}, kSwipeRpy).R_TL;
    EXPECT_LT((r.R_TL - R_true).norm(), 0.001);
    const Eigen::Matrix3d R_rpy = PtMount::FromXyzRpy({0, 0, 0}, r.rpy_deg).R_TL;
    EXPECT_LT((R_rpy - r.R_TL).norm(), 1e-9);
}

TEST(MountFit, AnExactMountStaysAsItIs) {
    const MountFitResult r = FitWithError(Eigen::Vector3d::Zero());
    ASSERT_TRUE(r.ok) << r.reason;
    EXPECT_LT(r.delta_rad.head<2>().norm() / kDeg, 0.005);
    EXPECT_NEAR(r.rpy_deg.y(), 90.0, 0.005);
}

// A strip of ground 1.5 m wide cannot tell the tilt across it: no estimate, and the reason says
// how wide the surface was.
TEST(MountFit, ANarrowSurfaceGivesNoEstimate) {
    const PtMount config = PtMount::FromXyzRpy({0, 0, 0}, kSwipeRpy);
    const std::vector<MountSample> samples = Sweep(config.R_TL, 25.0, 20.0, 0.75);
    MountFitConfig fit;
    fit.min_points = 500;  // enough points: only the width is short
    ASSERT_GT(samples.size(), fit.min_points);
    const MountFitResult r = FitMountToLevelSurface(samples, config, kSwipeRpy, fit);
    EXPECT_FALSE(r.ok);
    EXPECT_NE(r.reason.find("spans"), std::string::npos) << r.reason;
}

TEST(MountFit, TooFewPointsGiveNoEstimate) {
    const PtMount config = PtMount::FromXyzRpy({0, 0, 0}, kSwipeRpy);
    std::vector<MountSample> samples = Sweep(config.R_TL, 25.0, 20.0, 12.0);
    samples.resize(500);
    const MountFitResult r = FitMountToLevelSurface(samples, config, kSwipeRpy);
    EXPECT_FALSE(r.ok);
    EXPECT_NE(r.reason.find("needed"), std::string::npos) << r.reason;
}

// Ground sloping 1 % along x and 0.5 % along y (a quay's drainage) under a head 0.2° off about
// the tilt axis and 0.1° about T's x and z. At pan 180° the head's tilt turns around with it and
// the ground's slope does not (the reversal): with the slope fitted from sweeps at both pans the
// head's error comes back and the slope with it. From one pan the two cannot be told apart, and
// the fit says so.
TEST(MountFit, TheReversalTellsASlopingSurfaceFromTheHeadsTilt) {
    const PtMount config = PtMount::FromXyzRpy({0, 0, 0}, kSwipeRpy);
    const Eigen::Vector3d error_deg(0.1, 0.2, 0.1);
    const Eigen::Matrix3d R_true = Exp(error_deg * kDeg) * config.R_TL;
    Ground g;
    g.slope = {0.01, 0.005};
    std::vector<MountSample> samples = Sweep(R_true, g);
    const std::size_t one_pan = samples.size();
    g.pan_deg = 180.0;
    const std::vector<MountSample> turned = Sweep(R_true, g);
    samples.insert(samples.end(), turned.begin(), turned.end());

    // Assumed level from one pan, the slope is taken for a tilt of the head (0.57° about the tilt
    // axis); from both pans it averages out, as the reversal makes it.
    const std::span<const MountSample> first(samples.data(), one_pan);
    const MountFitResult level_one = FitMountToLevelSurface(first, config, kSwipeRpy);
    ASSERT_TRUE(level_one.ok) << level_one.reason;
    EXPECT_GT(std::abs(level_one.delta_rad.y() / kDeg - 0.2), 0.4);
    const MountFitResult level_both = FitMountToLevelSurface(samples, config, kSwipeRpy);
    ASSERT_TRUE(level_both.ok) << level_both.reason;
    EXPECT_NEAR(level_both.delta_rad.y() / kDeg, 0.2, 0.02);

    MountFitConfig sloped;
    sloped.fit_slope = true;
    const MountFitResult r = FitMountToLevelSurface(samples, config, kSwipeRpy, sloped);
    ASSERT_TRUE(r.ok) << r.reason;
    EXPECT_TRUE(r.slope_fitted);
    EXPECT_NEAR(r.delta_rad.x() / kDeg, 0.1, 0.01);
    EXPECT_NEAR(r.delta_rad.y() / kDeg, 0.2, 0.01);
    EXPECT_NEAR(r.slope.x(), 0.01, 2e-4);
    EXPECT_NEAR(r.slope.y(), 0.005, 2e-4);
    EXPECT_LT(std::abs(r.delta_rad.y() / kDeg - 0.2), 4.0 * r.sigma_rad.y() / kDeg + 0.002);

    const MountFitResult one = FitMountToLevelSurface(first, config, kSwipeRpy, sloped);
    EXPECT_FALSE(one.ok);
    EXPECT_NE(one.reason.find("180"), std::string::npos) << one.reason;
}

TEST(MountFit, ConfigIsValidated) {
    MountFitConfig c;
    c.window_m = 0.0;
    EXPECT_THROW(c.Validate(), std::invalid_argument);
    c = {};
    c.min_depth_m = 30.0;
    c.max_depth_m = 20.0;
    EXPECT_THROW(c.Validate(), std::invalid_argument);
    c = {};
    c.blocks = 1;
    EXPECT_THROW(c.Validate(), std::invalid_argument);
    EXPECT_NO_THROW(MountFitConfig{}.Validate());
}

// Two triples name each rotation; the one nearest the configured mount is given, so a swipe mount
// 0.25° past 90° pitch reads [0, 90.25, 0], not [180, 89.75, 180].
TEST(RpyFromRotation, GivesTheTripleNearestTheConfiguredOne) {
    const Eigen::Matrix3d R = PtMount::FromXyzRpy({0, 0, 0}, {0.0, 90.25, 0.0}).R_TL;
    const Eigen::Vector3d rpy = RpyFromRotation(R, kSwipeRpy);
    EXPECT_NEAR(rpy.x(), 0.0, 1e-9);
    EXPECT_NEAR(rpy.y(), 90.25, 1e-9);
    EXPECT_NEAR(rpy.z(), 0.0, 1e-9);
    const Eigen::Vector3d other = RpyFromRotation(R, {180.0, 89.0, 180.0});
    EXPECT_NEAR(other.y(), 89.75, 1e-9);
    EXPECT_NEAR(std::abs(other.x()), 180.0, 1e-9);
}

// At pitch 90° roll and yaw trade against each other: a head turned 0.25° about the tilt axis and
// 0.2° about T's z, with a rotation about the spin axis far below what matters (1e-7 rad), reads
// as the configured roll with pitch and yaw moved, not as large roll and yaw that cancel.
TEST(RpyFromRotation, ASwipeMountNearGimbalLockKeepsItsRoll) {
    const Eigen::Matrix3d R = Exp(Eigen::Vector3d(1e-7, 0.25 * kDeg, 0.2 * kDeg)) *
                              PtMount::FromXyzRpy({0, 0, 0}, kSwipeRpy).R_TL;
    const Eigen::Vector3d rpy = RpyFromRotation(R, kSwipeRpy);
    EXPECT_NEAR(rpy.x(), 0.0, 1e-9);
    EXPECT_NEAR(rpy.y(), 90.25, 1e-4);
    EXPECT_NEAR(rpy.z(), 0.2, 1e-4);
    EXPECT_LT((PtMount::FromXyzRpy({0, 0, 0}, rpy).R_TL - R).norm(), 2e-5);
}

TEST(RpyFromRotation, RoundTripsThroughFramesRotation) {
    for (const Eigen::Vector3d& rpy :
         {Eigen::Vector3d(10.0, -20.0, 30.0), Eigen::Vector3d(-170.0, 45.0, 100.0),
          Eigen::Vector3d(0.0, 90.0, 0.0), Eigen::Vector3d(5.0, -90.0, 0.0)}) {
        const Eigen::Matrix3d R = PtMount::FromXyzRpy({0, 0, 0}, rpy).R_TL;
        const Eigen::Vector3d back = RpyFromRotation(R, rpy);
        EXPECT_LT((PtMount::FromXyzRpy({0, 0, 0}, back).R_TL - R).norm(), 1e-9) << rpy.transpose();
        EXPECT_LT((back - rpy).norm(), 1e-6) << rpy.transpose();
    }
}

}  // namespace
}  // namespace hatch
