#include "hatch/mount_fit.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Geometry>
#include <Eigen/LU>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <limits>
#include <numbers>
#include <stdexcept>
#include <vector>

namespace hatch {

namespace {

constexpr double kDegToRad = std::numbers::pi / 180.0;
constexpr double kRadToDeg = 180.0 / std::numbers::pi;

void Require(bool ok, const char* what) {
    if (!ok) {
        throw std::invalid_argument(std::string("mount fit: ") + what);
    }
}

Eigen::Matrix3d Exp(const Eigen::Vector3d& delta) {
    const double angle = delta.norm();
    if (angle < 1e-15) {
        return Eigen::Matrix3d::Identity();
    }
    return Eigen::AngleAxisd(angle, delta / angle).matrix();
}

Eigen::Vector3d Log(const Eigen::Matrix3d& R) {
    const Eigen::AngleAxisd aa(R);
    return aa.axis() * aa.angle();
}

double Percentile(std::vector<double> v, double q) {
    if (v.empty()) {
        return 0.0;
    }
    const auto k = static_cast<std::size_t>(q * static_cast<double>(v.size() - 1));
    std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(k), v.end());
    return v[k];
}

double RobustSigma(std::vector<double> residuals) {
    for (double& r : residuals) {
        r = std::abs(r);
    }
    return 1.4826 * Percentile(std::move(residuals), 0.5);
}

// One pan sees a slope of the surface and a tilt of the head alike (a plane turned about the
// sensor is a plane); a sweep from the pan 180° away turns the head's tilt around and leaves the
// slope as it is.
constexpr const char* kSlopeOrTilt =
    "the surface's slope and the head's tilt cannot be told apart from one pan: sweep it again "
    "from a pan 180° away, or assume the surface level";

// One sample's place in P with the mount R_TL, and the gradient of its depth with respect to a
// rotation δ in T applied before the mount: with u = R_TL·p_L,
//   z = e_zᵀ·(Ry(β)·(u + t_TL) + t_BT)          (Rz(α) keeps z),
//   ∂z/∂δ = e_zᵀ·Ry(β)·(−[u]×) = −(w × u)ᵀ,  w = Ry(β)ᵀ·e_z = (−sin β, 0, cos β).
struct Projected {
    Eigen::Vector3d p_P;
    Eigen::Vector3d dz_ddelta;
};

// The samples with their PT angles' sines and cosines, taken once: every Gauss–Newton pass
// projects every sample again, and only the mount changes between passes.
struct PosedSamples {
    struct Trig {
        double ca, sa, cb, sb;
    };
    std::span<const MountSample> samples;
    std::vector<Trig> trig;

    explicit PosedSamples(std::span<const MountSample> s) : samples(s) {
        trig.reserve(s.size());
        for (const MountSample& m : s) {
            const auto pan = static_cast<double>(m.pan_rad);
            const auto tilt = static_cast<double>(m.tilt_rad);
            trig.push_back({std::cos(pan), std::sin(pan), std::cos(tilt), std::sin(tilt)});
        }
    }
};

Projected Project(const PosedSamples& posed,
                  std::size_t i,
                  const PtMount& mount,
                  const Eigen::Matrix3d& R_TL) {
    const auto [ca, sa, cb, sb] = posed.trig[i];
    const Eigen::Vector3d u = R_TL * posed.samples[i].p_L.cast<double>();
    const Eigen::Vector3d q = u + mount.t_TL_m;
    // Ry(β)·q + t_BT, then Rz(α).
    const Eigen::Vector3d b(cb * q.x() + sb * q.z() + mount.t_BT_m.x(), q.y() + mount.t_BT_m.y(),
                            -sb * q.x() + cb * q.z() + mount.t_BT_m.z());
    Projected out;
    out.p_P = {ca * b.x() - sa * b.y(), sa * b.x() + ca * b.y(), b.z()};
    const Eigen::Vector3d w(-sb, 0.0, cb);
    out.dz_ddelta = -w.cross(u);
    return out;
}

// The parameters: δ about T's x, y, z, the surface's depth D under the PT, and its slopes a, b
// (depth per metre along P's x and y): the surface is z = D + a·x + b·y.
constexpr int kParams = 6;
using Vector6 = Eigen::Matrix<double, kParams, 1>;
using Matrix6 = Eigen::Matrix<double, kParams, kParams>;
constexpr int kDeltaZ = 2, kDepth = 3, kSlopeX = 4, kSlopeY = 5;

// Which parameters are fitted; the others are held (δz at 0 when its twist is not seen; a, b at 0
// for a surface known to be level).
struct Free {
    bool z = true;
    bool slope = false;
    bool operator()(int k) const {
        return k == kDeltaZ ? z : (k == kSlopeX || k == kSlopeY) ? slope : true;
    }
    int count() const { return 4 - (z ? 0 : 1) + (slope ? 2 : 0); }
};

// Normal equations of r = z − (D + a·x + b·y), row J = [∂z/∂δ, −1, −x, −y]. The slope's own
// dependence on δ (a·∂x/∂δ) is left out of J: it is a hundredth of ∂z/∂δ for a 1 % slope, and the
// solution, where the residuals vanish, is the same.
struct Normal {
    Matrix6 A = Matrix6::Zero();
    Vector6 b = Vector6::Zero();
    double rss = 0.0;
    std::size_t n = 0;

    void Add(const Eigen::Vector3d& dz, const Eigen::Vector3d& p_P, double r) {
        Vector6 J;
        J << dz.x(), dz.y(), dz.z(), -1.0, -p_P.x(), -p_P.y();
        A.noalias() += J * J.transpose();
        b.noalias() += J * r;
        rss += r * r;
        ++n;
    }
    Normal& operator-=(const Normal& o) {
        A -= o.A;
        b -= o.b;
        rss -= o.rss;
        n -= o.n;
        return *this;
    }
};

// The free parameters' sub-system, with `index` mapping its rows to kParams.
struct Reduced {
    Eigen::MatrixXd A;
    Eigen::VectorXd b;
    std::vector<int> index;
};

Reduced Reduce(const Normal& ne, const Free& free) {
    Reduced r;
    for (int k = 0; k < kParams; ++k) {
        if (free(k)) {
            r.index.push_back(k);
        }
    }
    const auto m = static_cast<Eigen::Index>(r.index.size());
    r.A.resize(m, m);
    r.b.resize(m);
    for (Eigen::Index i = 0; i < m; ++i) {
        r.b(i) = ne.b(r.index[static_cast<std::size_t>(i)]);
        for (Eigen::Index j = 0; j < m; ++j) {
            r.A(i, j) =
                ne.A(r.index[static_cast<std::size_t>(i)], r.index[static_cast<std::size_t>(j)]);
        }
    }
    return r;
}

// The Gauss–Newton step −A⁻¹·b in the free parameters (held ones stay 0).
std::optional<Vector6> Step(const Normal& ne, const Free& free) {
    const Reduced r = Reduce(ne, free);
    const Eigen::LDLT<Eigen::MatrixXd> ldlt(r.A);
    if (ldlt.info() != Eigen::Success || !ldlt.isPositive()) {
        return std::nullopt;
    }
    const Eigen::VectorXd x = -ldlt.solve(r.b);
    Vector6 step = Vector6::Zero();
    for (std::size_t i = 0; i < r.index.size(); ++i) {
        step(r.index[i]) = x(static_cast<Eigen::Index>(i));
    }
    if (!step.allFinite()) {
        return std::nullopt;
    }
    return step;
}

// The formal σ, √(s²·(A⁻¹)_kk), of δ's three components; 0 where held, infinite where the system
// is singular.
Eigen::Vector3d FormalSigma(const Normal& ne, const Free& free) {
    const int p = free.count();
    const Eigen::Vector3d none = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
    if (ne.n <= static_cast<std::size_t>(p)) {
        return none;
    }
    const double s2 = ne.rss / static_cast<double>(ne.n - static_cast<std::size_t>(p));
    const Reduced r = Reduce(ne, free);
    const Eigen::FullPivLU<Eigen::MatrixXd> lu(r.A);
    if (!lu.isInvertible()) {
        return none;
    }
    const Eigen::MatrixXd cov = s2 * lu.inverse();
    Eigen::Vector3d sigma = Eigen::Vector3d::Zero();
    for (std::size_t i = 0; i < r.index.size(); ++i) {
        if (r.index[i] < 3) {
            const auto k = static_cast<Eigen::Index>(i);
            sigma(r.index[i]) = std::sqrt(std::max(0.0, cov(k, k)));
        }
    }
    return sigma;
}

struct Fit {
    bool ok = false;
    std::string reason;
    Eigen::Matrix3d R_TL;
    double depth_m = 0.0;
    Eigen::Vector2d slope = Eigen::Vector2d::Zero();
    std::vector<std::size_t> inliers;  // indices into the candidates
    Normal normal;                     // at the solution
    int iterations = 0;

    double Residual(const Eigen::Vector3d& p_P) const {
        return p_P.z() - (depth_m + slope.x() * p_P.x() + slope.y() * p_P.y());
    }
};

// Gauss–Newton from the config's mount, starting from the points of the first pass; each pass
// re-selects the surface's points by their residual under the mount so far.
Fit RunFit(const PosedSamples& samples,
           const std::vector<std::size_t>& candidates,
           std::vector<std::size_t> inliers,
           const PtMount& mount,
           const MountFitConfig& config,
           const Free& free) {
    Fit fit;
    fit.R_TL = mount.R_TL;
    for (const std::size_t i : inliers) {
        fit.depth_m += Project(samples, i, mount, fit.R_TL).p_P.z();
    }
    fit.depth_m /= static_cast<double>(inliers.size());
    std::vector<double> residuals, all;
    for (int it = 0; it < config.iterations; ++it) {
        Normal ne;
        for (const std::size_t i : inliers) {
            const Projected pr = Project(samples, i, mount, fit.R_TL);
            ne.Add(pr.dz_ddelta, pr.p_P, fit.Residual(pr.p_P));
        }
        const std::optional<Vector6> step = Step(ne, free);
        if (!step) {
            fit.reason = free.slope ? kSlopeOrTilt
                                    : "the surface's points do not determine the tilt (singular "
                                      "normal equations)";
            return fit;
        }
        fit.R_TL = Exp(step->head<3>()) * fit.R_TL;
        fit.depth_m += (*step)(kDepth);
        fit.slope += Eigen::Vector2d((*step)(kSlopeX), (*step)(kSlopeY));
        fit.iterations = it + 1;
        // Re-select: the corrected mount flattens the surface, so the gate tightens to its own
        // scatter and the points the tilt had pushed out of the window come back. One pass over
        // the candidates gives every residual; the inliers (a subset, in the same order) give
        // the scatter.
        all.clear();
        residuals.clear();
        std::size_t next = 0;
        for (const std::size_t i : candidates) {
            all.push_back(fit.Residual(Project(samples, i, mount, fit.R_TL).p_P));
            if (next < inliers.size() && inliers[next] == i) {
                residuals.push_back(all.back());
                ++next;
            }
        }
        const double gate =
            std::max(config.min_gate_m,
                     std::min(config.window_m, config.gate_sigmas * RobustSigma(residuals)));
        inliers.clear();
        for (std::size_t k = 0; k < candidates.size(); ++k) {
            if (std::abs(all[k]) <= gate) {
                inliers.push_back(candidates[k]);
            }
        }
        if (inliers.size() < config.min_points) {
            fit.reason = "only " + std::to_string(inliers.size()) +
                         " points stay on the reference surface (at least " +
                         std::to_string(config.min_points) + " needed)";
            return fit;
        }
        if (step->head<3>().norm() < 1e-10) {
            break;
        }
    }
    for (const std::size_t i : inliers) {
        const Projected pr = Project(samples, i, mount, fit.R_TL);
        fit.normal.Add(pr.dz_ddelta, pr.p_P, fit.Residual(pr.p_P));
    }
    fit.inliers = std::move(inliers);
    fit.ok = true;
    return fit;
}

// Delete-one-block jackknife of the step from the solution: the data without block k, linearised
// at the solution, would move δ by Δ_k; the scatter of the Δ_k is δ's σ from the surface's
// unevenness between blocks (blocks × blocks cells over the inliers' x-y percentile spans).
Eigen::Vector3d JackknifeSigma(const PosedSamples& samples,
                               const Fit& fit,
                               const PtMount& mount,
                               const MountFitConfig& config,
                               const Free& free,
                               const std::vector<double>& xs,
                               const std::vector<double>& ys) {
    const auto edges = [&](const std::vector<double>& v) {
        std::vector<double> e;
        for (int k = 1; k < config.blocks; ++k) {
            e.push_back(Percentile(v, static_cast<double>(k) / config.blocks));
        }
        return e;
    };
    const std::vector<double> ex = edges(xs), ey = edges(ys);
    const auto cell = [](const std::vector<double>& e, double v) {
        return static_cast<std::size_t>(std::upper_bound(e.begin(), e.end(), v) - e.begin());
    };
    const auto nb = static_cast<std::size_t>(config.blocks);
    std::vector<Normal> block(nb * nb);
    for (std::size_t k = 0; k < fit.inliers.size(); ++k) {
        const Projected pr = Project(samples, fit.inliers[k], mount, fit.R_TL);
        block[cell(ex, xs[k]) * nb + cell(ey, ys[k])].Add(pr.dz_ddelta, pr.p_P,
                                                          fit.Residual(pr.p_P));
    }
    std::vector<Eigen::Vector3d> deltas;
    for (const Normal& b : block) {
        if (b.n == 0) {
            continue;
        }
        Normal rest = fit.normal;
        rest -= b;
        if (const std::optional<Vector6> step = Step(rest, free)) {
            deltas.push_back(step->head<3>());
        }
    }
    if (deltas.size() < 2) {
        return Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
    }
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    for (const Eigen::Vector3d& d : deltas) {
        mean += d;
    }
    mean /= static_cast<double>(deltas.size());
    Eigen::Vector3d var = Eigen::Vector3d::Zero();
    for (const Eigen::Vector3d& d : deltas) {
        var += (d - mean).cwiseAbs2();
    }
    const double k = static_cast<double>(deltas.size());
    return (var * (k - 1.0) / k).cwiseSqrt();
}

}  // namespace

void MountFitConfig::Validate() const {
    Require(!min_depth_m || std::isfinite(*min_depth_m), "min_depth_m must be finite");
    Require(!max_depth_m || std::isfinite(*max_depth_m), "max_depth_m must be finite");
    Require(!min_depth_m || !max_depth_m || *min_depth_m < *max_depth_m,
            "min_depth_m must be below max_depth_m");
    Require(bin_m > 0.0 && std::isfinite(bin_m), "bin_m must be > 0");
    Require(window_m > 0.0 && std::isfinite(window_m), "window_m must be > 0");
    Require(gate_sigmas > 0.0 && std::isfinite(gate_sigmas), "gate_sigmas must be > 0");
    Require(min_gate_m > 0.0 && std::isfinite(min_gate_m), "min_gate_m must be > 0");
    Require(iterations >= 1 && iterations <= 100, "iterations must be in [1, 100]");
    Require(min_points >= 10, "min_points must be at least 10");
    Require(min_extent_m > 0.0 && std::isfinite(min_extent_m), "min_extent_m must be > 0");
    Require(max_sigma_z_deg > 0.0 && std::isfinite(max_sigma_z_deg), "max_sigma_z_deg must be > 0");
    Require(blocks >= 2 && blocks <= 16, "blocks must be in [2, 16]");
    Require(max_sigma_tilt_deg > 0.0 && std::isfinite(max_sigma_tilt_deg),
            "max_sigma_tilt_deg must be > 0");
}

Eigen::Vector3d RpyFromRotation(const Eigen::Matrix3d& R, const Eigen::Vector3d& near_rpy_deg) {
    // R = Rz(y)·Ry(p)·Rx(r): R(2,0) = −sin p, R(2,1) = cos p·sin r, R(2,2) = cos p·cos r,
    // R(1,0) = sin y·cos p, R(0,0) = cos y·cos p. The two triples are (r, p, y) and
    // (r + π, π − p, y + π).
    const auto wrap = [](double deg) { return std::remainder(deg, 360.0); };
    const auto distance = [&](const Eigen::Vector3d& a) {
        const Eigen::Vector3d d(wrap(a.x() - near_rpy_deg.x()), wrap(a.y() - near_rpy_deg.y()),
                                wrap(a.z() - near_rpy_deg.z()));
        return d.squaredNorm();
    };
    const auto nearest_turn = [&](Eigen::Vector3d deg) {
        for (int i = 0; i < 3; ++i) {
            deg(i) = near_rpy_deg(i) + wrap(deg(i) - near_rpy_deg(i));
        }
        return deg;
    };
    // Near pitch ±90° roll and yaw trade against each other, and a tiny rotation about the spin
    // axis makes both large. Keeping the given roll, R·Rx(−r) = Rz(y)·Ry(p) gives p and y from
    // well-conditioned entries; that triple is taken when it reproduces R to 1e-5 rad (0.3 mm at
    // 30 m), so a corrected swipe mount reads [0, 90.25, 0.2], not [−2.7, 90.25, −2.5].
    {
        const double r = near_rpy_deg.x() * kDegToRad;
        const Eigen::Matrix3d M = R * Eigen::AngleAxisd(-r, Eigen::Vector3d::UnitX()).matrix();
        const double p = std::atan2(-M(2, 0), M(2, 2));
        const double y = std::atan2(-M(0, 1), M(1, 1));
        const Eigen::Matrix3d back = Eigen::AngleAxisd(y, Eigen::Vector3d::UnitZ()).matrix() *
                                     Eigen::AngleAxisd(p, Eigen::Vector3d::UnitY()).matrix() *
                                     Eigen::AngleAxisd(r, Eigen::Vector3d::UnitX()).matrix();
        if (Eigen::AngleAxisd(back.transpose() * R).angle() < 1e-5) {
            return nearest_turn(Eigen::Vector3d(r, p, y) * kRadToDeg);
        }
    }
    const double sp = std::clamp(-R(2, 0), -1.0, 1.0);
    const double p1 = std::asin(sp);
    std::vector<Eigen::Vector3d> candidates;
    for (const double p : {p1, std::numbers::pi - p1}) {
        const double cp = std::cos(p);
        if (std::abs(cp) < 1e-12) {
            // Pitch ±90°: only r − y (sin p = 1) or r + y (sin p = −1) is defined; keep the given
            // roll.
            const double r = near_rpy_deg.x() * kDegToRad;
            const double y =
                sp > 0.0 ? r - std::atan2(R(0, 1), R(0, 2)) : std::atan2(-R(0, 1), -R(0, 2)) - r;
            candidates.emplace_back(r, p, y);
            continue;
        }
        candidates.emplace_back(std::atan2(R(2, 1) / cp, R(2, 2) / cp), p,
                                std::atan2(R(1, 0) / cp, R(0, 0) / cp));
    }
    Eigen::Vector3d best = Eigen::Vector3d::Zero();
    double best_distance = std::numeric_limits<double>::infinity();
    for (const Eigen::Vector3d& c : candidates) {
        // Each angle as near the given one as a whole turn allows.
        const Eigen::Vector3d deg = nearest_turn(c * kRadToDeg);
        const double d = distance(deg);
        if (d < best_distance) {
            best_distance = d;
            best = deg;
        }
    }
    return best;
}

MountFitResult FitMountToLevelSurface(std::span<const MountSample> samples,
                                      const PtMount& mount,
                                      const Eigen::Vector3d& mount_rpy_deg,
                                      const MountFitConfig& config) {
    config.Validate();
    const PosedSamples posed(samples);
    MountFitResult result;
    result.points = samples.size();
    result.R_TL = mount.R_TL;
    result.rpy_deg = mount_rpy_deg;

    // The candidates (depth range) and the most populated depth bin among them, config mount.
    std::vector<std::size_t> candidates;
    std::vector<double> depth;
    for (std::size_t i = 0; i < samples.size(); ++i) {
        const double z = Project(posed, i, mount, mount.R_TL).p_P.z();
        if (!std::isfinite(z) || (config.min_depth_m && z < *config.min_depth_m) ||
            (config.max_depth_m && z > *config.max_depth_m)) {
            continue;
        }
        candidates.push_back(i);
        depth.push_back(z);
    }
    if (candidates.size() < config.min_points) {
        result.reason = std::to_string(candidates.size()) +
                        " points in the depth range (at least " +
                        std::to_string(config.min_points) + " needed)";
        return result;
    }
    const auto [lo, hi] = std::minmax_element(depth.begin(), depth.end());
    const double z0 = *lo;
    const auto bins = static_cast<std::size_t>((*hi - z0) / config.bin_m) + 1;
    std::vector<std::size_t> count(bins, 0);
    for (const double z : depth) {
        ++count[std::min(bins - 1, static_cast<std::size_t>((z - z0) / config.bin_m))];
    }
    const auto mode =
        static_cast<std::size_t>(std::max_element(count.begin(), count.end()) - count.begin());
    const double z_mode = z0 + (static_cast<double>(mode) + 0.5) * config.bin_m;
    std::vector<std::size_t> first;
    for (std::size_t k = 0; k < candidates.size(); ++k) {
        if (std::abs(depth[k] - z_mode) <= config.window_m) {
            first.push_back(candidates[k]);
        }
    }
    if (first.size() < config.min_points) {
        result.reason = "only " + std::to_string(first.size()) + " points near the surface at " +
                        std::to_string(z_mode) + " m (at least " +
                        std::to_string(config.min_points) + " needed)";
        return result;
    }

    // The surface must be wide both ways, or one of the two tilts is not measured.
    std::vector<double> xs, ys;
    const auto spans = [&](const std::vector<std::size_t>& pts, const Eigen::Matrix3d& R_TL) {
        xs.clear();
        ys.clear();
        for (const std::size_t i : pts) {
            const Eigen::Vector3d p = Project(posed, i, mount, R_TL).p_P;
            xs.push_back(p.x());
            ys.push_back(p.y());
        }
        result.extent_x_m = Percentile(xs, 0.95) - Percentile(xs, 0.05);
        result.extent_y_m = Percentile(ys, 0.95) - Percentile(ys, 0.05);
        return result.extent_x_m >= config.min_extent_m && result.extent_y_m >= config.min_extent_m;
    };
    const auto too_small = [&] {
        char buf[160];
        std::snprintf(buf, sizeof buf,
                      "the reference surface spans %.2f × %.2f m (x × y); at least %.2f m each "
                      "way is needed for both tilts",
                      result.extent_x_m, result.extent_y_m, config.min_extent_m);
        return std::string(buf);
    };
    if (!spans(first, mount.R_TL)) {
        result.reason = too_small();
        return result;
    }

    Free free;
    free.slope = config.fit_slope;
    Fit fit = RunFit(posed, candidates, first, mount, config, free);
    if (fit.ok && FormalSigma(fit.normal, free).z() > config.max_sigma_z_deg * kDegToRad) {
        free.z = false;
        fit = RunFit(posed, candidates, first, mount, config, free);
    }
    result.iterations = fit.iterations;
    if (!fit.ok) {
        result.reason = fit.reason;
        return result;
    }
    if (!spans(fit.inliers, fit.R_TL)) {
        result.reason = too_small();
        return result;
    }

    const Eigen::Vector3d formal = FormalSigma(fit.normal, free);
    if (config.fit_slope && formal.head<2>().maxCoeff() > config.max_sigma_tilt_deg * kDegToRad) {
        result.reason = kSlopeOrTilt;
        return result;
    }
    result.ok = true;
    result.z_fitted = free.z;
    result.slope_fitted = config.fit_slope;
    result.slope = fit.slope;
    result.R_TL = fit.R_TL;
    result.delta_rad = Log(fit.R_TL * mount.R_TL.transpose());
    result.rpy_deg = RpyFromRotation(fit.R_TL, mount_rpy_deg);
    result.depth_m = fit.depth_m;
    result.inliers = fit.inliers.size();
    result.sigma_rad = formal.cwiseMax(JackknifeSigma(posed, fit, mount, config, free, xs, ys));
    if (!free.z) {
        result.sigma_rad.z() = 0.0;
    }
    double mean = 0.0, mean2 = 0.0;
    for (const std::size_t i : fit.inliers) {
        const double z = Project(posed, i, mount, mount.R_TL).p_P.z();
        mean += z;
        mean2 += z * z;
    }
    const auto n = static_cast<double>(fit.inliers.size());
    mean /= n;
    result.rms_before_m = std::sqrt(std::max(0.0, mean2 / n - mean * mean));
    result.rms_after_m = std::sqrt(fit.normal.rss / n);
    return result;
}

}  // namespace hatch
