#include "hatch/rectangle.hpp"

#include "hatch/edges.hpp"

#include <cmath>
#include <numbers>

namespace hatch {

namespace {

constexpr double kHalfPi = std::numbers::pi / 2;

bool IsXWall(std::size_t s) {
    return s == static_cast<std::size_t>(Side::kXMin) || s == static_cast<std::size_t>(Side::kXMax);
}

// The wall's normal angle under the shared orientation ψ.
double ThetaOf(std::size_t s, double yaw_rad) {
    return IsXWall(s) ? yaw_rad : yaw_rad + kHalfPi;
}

// The line with normal angle θ through p, moved by `offset` along its normal.
Line Through(const Eigen::Vector2d& p, double theta_rad, double offset_m) {
    return {p.x() * std::cos(theta_rad) + p.y() * std::sin(theta_rad) + offset_m, theta_rad};
}

}  // namespace

RectangleFit FitRectangle(const std::array<WallEvidence, 4>& walls) {
    RectangleFit fit;
    // ψ = Σ wᵢ (θᵢ − kᵢ·π/2) / Σ wᵢ, wᵢ = 1/σ_θᵢ²; the y walls' θ lies near π/2.
    double sum_w = 0.0, sum_wy = 0.0;
    for (std::size_t s = 0; s < 4; ++s) {
        const WallEvidence& w = walls[s];
        if (!w.present || !(w.sigma_theta_rad > 0.0) || !std::isfinite(w.sigma_theta_rad) ||
            !std::isfinite(w.line.theta_rad) || !std::isfinite(w.line.rho_m) ||
            !w.centroid_m.allFinite() || !std::isfinite(w.sigma_offset_m)) {
            return fit;
        }
        const double own_yaw = w.line.theta_rad - (IsXWall(s) ? 0.0 : kHalfPi);
        const double weight = 1.0 / (w.sigma_theta_rad * w.sigma_theta_rad);
        sum_w += weight;
        sum_wy += weight * own_yaw;
        fit.yaw_weight[s] = weight;
    }
    if (!(sum_w > 0.0) || !std::isfinite(sum_w)) {
        return fit;
    }
    fit.yaw_rad = sum_wy / sum_w;
    fit.sigma_yaw_rad = std::sqrt(1.0 / sum_w);
    for (std::size_t s = 0; s < 4; ++s) {
        fit.yaw_weight[s] /= sum_w;
        const WallEvidence& w = walls[s];
        fit.lines[s] = Through(w.centroid_m, ThetaOf(s, fit.yaw_rad), 0.0);
        // ρ = n(θ)·c: its error from the offset at c, and from θ through c's along-line
        // coordinate t·c (t = (−sin θ, cos θ)).
        const double theta = fit.lines[s].theta_rad;
        const double along =
            -std::sin(theta) * w.centroid_m.x() + std::cos(theta) * w.centroid_m.y();
        fit.sigma_rho_m[s] = std::sqrt(w.sigma_offset_m * w.sigma_offset_m +
                                       along * along * fit.sigma_yaw_rad * fit.sigma_yaw_rad);
    }
    fit.ok = true;
    return fit;
}

double CornerSigma(const std::array<WallEvidence, 4>& walls,
                   double yaw_rad,
                   double sigma_yaw_rad,
                   Side a,
                   Side b) {
    const auto ia = static_cast<std::size_t>(a), ib = static_cast<std::size_t>(b);
    auto corner = [&](double da, double db, double yaw) {
        return Intersect(Through(walls[ia].centroid_m, ThetaOf(ia, yaw), da),
                         Through(walls[ib].centroid_m, ThetaOf(ib, yaw), db));
    };
    const auto p0 = corner(0.0, 0.0, yaw_rad);
    if (!p0) {
        return 0.0;
    }
    // Numerical Jacobian of the corner in (d_a, d_b, ψ); the lines are near perpendicular, so
    // the intersection is smooth there. Σ = J diag(σ²) Jᵀ; its trace is Σ_k σ_k² |∂p/∂q_k|².
    const double h_m = 1e-4, h_rad = 1e-6;
    const auto pa = corner(h_m, 0.0, yaw_rad);
    const auto pb = corner(0.0, h_m, yaw_rad);
    const auto py = corner(0.0, 0.0, yaw_rad + h_rad);
    if (!pa || !pb || !py) {
        return 0.0;
    }
    const double sa = walls[ia].sigma_offset_m, sb = walls[ib].sigma_offset_m;
    const double trace = ((*pa - *p0) / h_m).squaredNorm() * sa * sa +
                         ((*pb - *p0) / h_m).squaredNorm() * sb * sb +
                         ((*py - *p0) / h_rad).squaredNorm() * sigma_yaw_rad * sigma_yaw_rad;
    return std::sqrt(trace);
}

}  // namespace hatch
