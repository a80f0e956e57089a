// The walls as one rectangle (rectangle.hpp): the shared orientation against hand computations
// and against a short wall whose own θ is off.
#include "hatch/rectangle.hpp"

#include "hatch/edges.hpp"

#include "truth_corners.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

namespace hatch {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

// The four walls of a length × width rectangle centred at `c`, turned by `yaw`, each with its
// centroid at the middle of its side and the given σ's.
std::array<WallEvidence, 4> Rectangle(Eigen::Vector2d c,
                                      double length,
                                      double width,
                                      double yaw,
                                      std::array<double, 4> sigma_theta = {1e-3, 1e-3, 1e-3,
                                                                           1e-3}) {
    const Eigen::Vector2d ux(std::cos(yaw), std::sin(yaw)), uy(-std::sin(yaw), std::cos(yaw));
    const std::array<Eigen::Vector2d, 4> mids = {c - 0.5 * length * ux, c + 0.5 * length * ux,
                                                 c - 0.5 * width * uy, c + 0.5 * width * uy};
    std::array<WallEvidence, 4> w;
    for (std::size_t s = 0; s < 4; ++s) {
        const double theta = s < 2 ? yaw : yaw + std::numbers::pi / 2;
        w[s] = {true,
                {mids[s].x() * std::cos(theta) + mids[s].y() * std::sin(theta), theta},
                mids[s],
                0.005,
                sigma_theta[s]};
    }
    return w;
}

// Turns wall s about its centroid by dtheta (its own θ off, its position at the centroid right).
void Tilt(WallEvidence& w, double dtheta) {
    w.line.theta_rad += dtheta;
    w.line.rho_m = w.centroid_m.x() * std::cos(w.line.theta_rad) +
                   w.centroid_m.y() * std::sin(w.line.theta_rad);
}

std::array<Edge, 4> EdgesOf(const std::array<Line, 4>& lines) {
    std::array<Edge, 4> e;
    for (std::size_t s = 0; s < 4; ++s) {
        e[s] = {true, lines[s], 0U, 0.0};
    }
    return e;
}

TEST(Rectangle, EqualWeightsGiveTheMeanOrientation) {
    std::array<WallEvidence, 4> w = Rectangle({4, 2}, 20, 12, 0.0);
    const std::array<double, 4> own = {0.002, 0.004, -0.001, 0.003};
    for (std::size_t s = 0; s < 4; ++s) {
        Tilt(w[s], own[s]);
    }
    const RectangleFit fit = FitRectangle(w);
    ASSERT_TRUE(fit.ok);
    EXPECT_NEAR(fit.yaw_rad, (0.002 + 0.004 - 0.001 + 0.003) / 4, 1e-12);
    // σ_ψ = 1 / √(Σ 1/σ²) = σ / 2 with four equal σ's.
    EXPECT_NEAR(fit.sigma_yaw_rad, 0.5e-3, 1e-12);
    for (std::size_t s = 0; s < 4; ++s) {
        EXPECT_NEAR(fit.yaw_weight[s], 0.25, 1e-12);
        // Every wall keeps its centroid.
        const Line& l = fit.lines[s];
        EXPECT_NEAR(w[s].centroid_m.x() * std::cos(l.theta_rad) +
                        w[s].centroid_m.y() * std::sin(l.theta_rad),
                    l.rho_m, 1e-12);
    }
    EXPECT_NEAR(fit.lines[2].theta_rad - fit.lines[0].theta_rad, std::numbers::pi / 2, 1e-12);
}

TEST(Rectangle, AShortWallNoLongerSetsItsOwnOrientation) {
    // The paper's ship hatch at 1.5° yaw. y_max is seen over 6.6 m of its 23.75 m (cargo over
    // the rest) and its own θ is 0.26° off: its σ_θ, from 6.6 m of pixels, is ~12× a long wall's.
    const double yaw = 1.5 * kDeg;
    std::array<WallEvidence, 4> w =
        Rectangle({4.0, 2.0}, 23.75, 15.3, yaw, {4e-4, 4e-4, 1.5e-4, 1.8e-3});
    // Its evidence is centred 8.5 m from the middle of the side, where the visible part is.
    const Eigen::Vector2d ux(std::cos(yaw), std::sin(yaw));
    w[3].centroid_m += 8.5 * ux;
    Tilt(w[3], 0.26 * kDeg);
    const std::array<Line, 4> truth_lines = {Rectangle({4.0, 2.0}, 23.75, 15.3, yaw)[0].line,
                                             Rectangle({4.0, 2.0}, 23.75, 15.3, yaw)[1].line,
                                             Rectangle({4.0, 2.0}, 23.75, 15.3, yaw)[2].line,
                                             Rectangle({4.0, 2.0}, 23.75, 15.3, yaw)[3].line};
    const auto truth = CornersFromEdges(EdgesOf(truth_lines));
    ASSERT_TRUE(truth);
    std::array<Line, 4> own;
    for (std::size_t s = 0; s < 4; ++s) {
        own[s] = w[s].line;
    }
    const auto before = CornersFromEdges(EdgesOf(own));
    const RectangleFit fit = FitRectangle(w);
    ASSERT_TRUE(fit.ok);
    const auto after = CornersFromEdges(EdgesOf(fit.lines));
    ASSERT_TRUE(before && after);
    const double worst_before = test::WorstCornerError(*before, *truth);
    const double worst_after = test::WorstCornerError(*after, *truth);
    EXPECT_GT(worst_before, 0.05);  // its own θ put a far corner 5+ cm off ...
    EXPECT_LT(worst_after, 0.01);   // ... the shared one puts every corner within 1 cm
    EXPECT_NEAR(fit.yaw_rad, yaw, 0.01 * kDeg);
    EXPECT_LT(fit.yaw_weight[3], 0.02);
}

TEST(Rectangle, CornerSigmaByHand) {
    // Axis-aligned: the x_min/y_min corner moves with x_min's offset along x, y_min's along y,
    // and with ψ by (−(y_b − y_ca), x_a − x_cb) (each line turns about its own centroid).
    std::array<WallEvidence, 4> w = Rectangle({0, 0}, 20, 10, 0.0);
    w[0].sigma_offset_m = 0.01;  // x_min, centroid (−10, 0)
    w[2].sigma_offset_m = 0.02;  // y_min, centroid (0, −5)
    const double sy = 1e-3;
    const double s = CornerSigma(w, 0.0, sy, Side::kXMin, Side::kYMin);
    const double dpsi2 = 5.0 * 5.0 + 10.0 * 10.0;  // corner (−10, −5)
    EXPECT_NEAR(s, std::sqrt(0.01 * 0.01 + 0.02 * 0.02 + sy * sy * dpsi2), 1e-6);
}

TEST(Rectangle, MissingOrBadEvidenceIsNoFit) {
    std::array<WallEvidence, 4> w = Rectangle({0, 0}, 20, 10, 0.0);
    w[1].present = false;
    EXPECT_FALSE(FitRectangle(w).ok);
    w = Rectangle({0, 0}, 20, 10, 0.0);
    w[2].sigma_theta_rad = 0.0;
    EXPECT_FALSE(FitRectangle(w).ok);
    w = Rectangle({0, 0}, 20, 10, 0.0);
    w[3].centroid_m.x() = std::nan("");
    EXPECT_FALSE(FitRectangle(w).ok);
}

}  // namespace
}  // namespace hatch
