#include "hatch/tracker.hpp"

#include "hatch/edges.hpp"

#include <Eigen/Dense>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <optional>
#include <stdexcept>

namespace hatch {

namespace {

using State = HatchTracker::State;
using Covariance = HatchTracker::Covariance;
using Row2 = Eigen::Matrix<double, 2, HatchTracker::kStateSize>;

// State indices (tracker.hpp).
constexpr int kCx = 0, kCy = 1, kVx = 2, kVy = 3, kYaw = 4, kLen = 5, kWid = 6;

constexpr std::array<Side, 4> kSides = {Side::kXMin, Side::kXMax, Side::kYMin, Side::kYMax};

std::size_t Idx(Side s) {
    return static_cast<std::size_t>(s);
}
bool IsXEdge(Side s) {
    return s == Side::kXMin || s == Side::kXMax;
}
bool IsNegative(Side s) {
    return s == Side::kXMin || s == Side::kYMin;
}
Side Opposite(Side s) {
    switch (s) {
        case Side::kXMin:
            return Side::kXMax;
        case Side::kXMax:
            return Side::kXMin;
        case Side::kYMin:
            return Side::kYMax;
        case Side::kYMax:
            return Side::kYMin;
    }
    return Side::kXMin;
}
std::size_t Axis(Side s) {
    return IsXEdge(s) ? 0U : 1U;
}

// The measurement model of one edge (tracker.hpp): z = [ρ, θ] and its Jacobian at x.
void EdgeModel(const State& x, Side s, Eigen::Vector2d& h, Row2& jac) {
    const double c = std::cos(x(kYaw)), sn = std::sin(x(kYaw));
    const double d_x = x(kCx) * c + x(kCy) * sn;   // centre along the hatch's x normal
    const double d_y = -x(kCx) * sn + x(kCy) * c;  // and along its y normal
    const double half_sign = IsNegative(s) ? -0.5 : 0.5;
    jac.setZero();
    jac(1, kYaw) = 1.0;
    if (IsXEdge(s)) {
        h = {d_x + half_sign * x(kLen), x(kYaw)};
        jac(0, kCx) = c;
        jac(0, kCy) = sn;
        jac(0, kYaw) = d_y;
        jac(0, kLen) = half_sign;
    } else {
        h = {d_y + half_sign * x(kWid), x(kYaw) + std::numbers::pi / 2};
        jac(0, kCx) = -sn;
        jac(0, kCy) = c;
        jac(0, kYaw) = -d_x;
        jac(0, kWid) = half_sign;
    }
}

// Along-line coordinate t·p of a point, t = (−sin θ, cos θ): where on the line the evidence sits.
double AlongLine(const Line& l, const Eigen::Vector2d& p) {
    return -std::sin(l.theta_rad) * p.x() + std::cos(l.theta_rad) * p.y();
}

struct Innovation {
    Eigen::Vector2d nu = Eigen::Vector2d::Zero();
    Eigen::Matrix2d s = Eigen::Matrix2d::Identity();
    Eigen::Matrix2d r = Eigen::Matrix2d::Identity();
    Row2 jac = Row2::Zero();
    double d2 = 0.0;
    double offset_m = 0.0;  // ν across the line at the segment midpoint
    bool ok = false;
};

Innovation ComputeInnovation(const TrackerConfig& cfg,
                             const State& x,
                             const Covariance& p,
                             Side s,
                             const EdgeObservation& o) {
    Innovation in;
    Eigen::Vector2d h;
    EdgeModel(x, s, h, in.jac);
    in.nu = Eigen::Vector2d(o.line.rho_m, o.line.theta_rad) - h;
    in.nu(1) = std::remainder(in.nu(1), 2.0 * std::numbers::pi);
    // R: the wall is known to σ_d across the line at its evidence's midpoint and to σ_θ in
    // direction; ρ = n(θ)·p_mid couples the two through the midpoint's along-line coordinate.
    const double sigma_d =
        o.sigma_m > 0.0 ? std::max(o.sigma_m, cfg.edge_sigma_floor_m) : cfg.edge_sigma_m;
    const double sigma_t = o.sigma_theta_rad > 0.0
                               ? std::max(o.sigma_theta_rad, cfg.theta_sigma_supplied_floor_rad)
                               : std::max(cfg.theta_sigma_floor_rad,
                                          cfg.theta_sigma_cell_m / std::max(o.length_m, 1.0));
    const Eigen::Vector2d centre(x(kCx), x(kCy));
    const double s_m = AlongLine(o.line, o.has_midpoint ? o.midpoint_m : centre);
    const double vt = sigma_t * sigma_t;
    in.r << sigma_d * sigma_d + s_m * s_m * vt, s_m * vt, s_m * vt, vt;
    in.s = in.jac * p * in.jac.transpose() + in.r;
    const double det = in.s.determinant();
    if (!(std::isfinite(det) && det > 0.0) || !in.nu.allFinite()) {
        return in;
    }
    in.d2 = in.nu.dot(in.s.inverse() * in.nu);
    in.offset_m = in.nu(0) - s_m * in.nu(1);
    in.ok = std::isfinite(in.d2);
    return in;
}

// Kalman update with one edge, Joseph form (keeps P symmetric and positive in long runs).
void ApplyUpdate(State& x, Covariance& p, const Innovation& in) {
    const Eigen::Matrix<double, HatchTracker::kStateSize, 2> k =
        p * in.jac.transpose() * in.s.inverse();
    x += k * in.nu;
    const Covariance ikh = Covariance::Identity() - k * in.jac;
    p = ikh * p * ikh.transpose() + k * in.r * k.transpose();
    p = 0.5 * (p + p.transpose());
}

// σ of each corner from the state's covariance: the corner is where its two walls' lines
// (EdgeModel) meet; J = ∂corner/∂x numerically, Σ = J P Jᵀ, σ = √ trace Σ.
std::array<double, 4> CornerSigmas(const State& x,
                                   const Covariance& p,
                                   const std::array<Corner, 4>& corners) {
    std::array<double, 4> out{};
    auto corner_at = [](const State& xs, const Corner& k) -> std::optional<Eigen::Vector2d> {
        Eigen::Vector2d ha, hb;
        Row2 ja, jb;
        EdgeModel(xs, k.a, ha, ja);
        EdgeModel(xs, k.b, hb, jb);
        return Intersect({ha(0), ha(1)}, {hb(0), hb(1)});
    };
    for (std::size_t i = 0; i < 4; ++i) {
        const std::optional<Eigen::Vector2d> p0 = corner_at(x, corners[i]);
        if (!p0) {
            continue;
        }
        Eigen::Matrix<double, 2, HatchTracker::kStateSize> jac;
        bool ok = true;
        for (int k = 0; k < HatchTracker::kStateSize && ok; ++k) {
            const double h = k == kYaw ? 1e-7 : 1e-5;
            State xk = x;
            xk(k) += h;
            const std::optional<Eigen::Vector2d> pk = corner_at(xk, corners[i]);
            ok = pk.has_value();
            if (ok) {
                jac.col(k) = (*pk - *p0) / h;
            }
        }
        if (ok) {
            const double trace = (jac * p * jac.transpose()).trace();
            out[i] = std::sqrt(std::max(0.0, trace));
        }
    }
    return out;
}

// Fixed-point numbers for the notes (literal formats only: -Wformat-nonliteral).
std::string Num(double v, int decimals) {
    char buf[48];
    if (decimals <= 0) {
        std::snprintf(buf, sizeof buf, "%.0f", v);
    } else if (decimals == 1) {
        std::snprintf(buf, sizeof buf, "%.1f", v);
    } else {
        std::snprintf(buf, sizeof buf, "%.2f", v);
    }
    return buf;
}
std::string Num(uint32_t v) {
    return std::to_string(v);
}

}  // namespace

int EdgeObservations::Count() const {
    int n = 0;
    for (const EdgeObservation& e : edges) {
        n += e.present ? 1 : 0;
    }
    return n;
}

EdgeObservations ObservationsFromCycle(const CycleResult& cycle) {
    EdgeObservations out;
    for (const Side s : kSides) {
        const Edge& e = cycle.edges[Idx(s)];
        if (!e.valid || !std::isfinite(e.line.rho_m) || !std::isfinite(e.line.theta_rad)) {
            continue;
        }
        EdgeObservation& o = out.edges[Idx(s)];
        o.present = true;
        o.line = e.line;
        o.length_m = e.length_m;
        const EdgeFit& fit = cycle.edge_fits[Idx(s)];
        if (fit.status != RefineStatus::kNotRun && fit.sigma_offset_m > 0.0 &&
            std::isfinite(fit.sigma_offset_m) && fit.centroid_m.allFinite() &&
            std::isfinite(fit.own_line.rho_m) && std::isfinite(fit.own_line.theta_rad)) {
            // The wall's own line, not the rectangle fit's: the tracker takes the four walls as
            // independent measurements and shares the orientation itself. Its σ's are those at
            // the evidence's centroid, where position and direction errors are uncorrelated,
            // and σ_θ includes the wall's straightness over its length.
            o.line = fit.own_line;
            o.sigma_m = fit.sigma_offset_m;
            o.sigma_theta_rad =
                fit.sigma_own_theta_rad > 0.0 ? fit.sigma_own_theta_rad : fit.sigma_theta_rad;
            o.has_midpoint = true;
            o.midpoint_m = fit.centroid_m;
            continue;
        }
        // σ's of the sub-cell refinement, when the pipeline estimated them (0 = not run).
        if (std::isfinite(fit.sigma_rho_m) && fit.sigma_rho_m > 0.0) {
            o.sigma_m = fit.sigma_rho_m;
        }
        if (std::isfinite(fit.sigma_theta_rad) && fit.sigma_theta_rad > 0.0) {
            o.sigma_theta_rad = fit.sigma_theta_rad;
        }
        // The edge comes from one of the candidate lines (Eq. (7)'s, then maybe refined): the
        // nearest accepted one of its family to that line gives the segment's midpoint.
        const Line& chosen = fit.status == RefineStatus::kNotRun ? e.line : fit.hough_line;
        const Family fam = IsXEdge(s) ? Family::kAlongY : Family::kAlongX;
        double best = 0.15;  // m: three cells
        for (const LineCandidate& c : cycle.candidates) {
            const double d = std::abs(c.line.rho_m - chosen.rho_m);
            if (c.family == fam && c.accepted && d <= best &&
                std::abs(c.line.theta_rad - chosen.theta_rad) < 0.02 &&
                c.segment_start_m.allFinite() && c.segment_end_m.allFinite()) {
                best = d;
                o.has_midpoint = true;
                o.midpoint_m = 0.5 * (c.segment_start_m + c.segment_end_m);
            }
        }
    }
    return out;
}

void TrackerConfig::Validate() const {
    auto positive = [](double v, const char* name) {
        if (!(std::isfinite(v) && v > 0.0)) {
            throw std::invalid_argument(std::string("tracker.") + name + " must be > 0");
        }
    };
    auto non_negative = [](double v, const char* name) {
        if (!(std::isfinite(v) && v >= 0.0)) {
            throw std::invalid_argument(std::string("tracker.") + name + " must be ≥ 0");
        }
    };
    positive(edge_sigma_m, "edge_sigma_m");
    positive(edge_sigma_floor_m, "edge_sigma_floor_m");
    positive(theta_sigma_supplied_floor_rad, "theta_sigma_supplied_floor_rad");
    positive(theta_sigma_floor_rad, "theta_sigma_floor_rad");
    non_negative(theta_sigma_cell_m, "theta_sigma_cell_m");
    non_negative(accel_sigma_m_s2, "accel_sigma_m_s2");
    non_negative(yaw_rate_sigma_rad_s, "yaw_rate_sigma_rad_s");
    non_negative(size_rate_sigma_m_s, "size_rate_sigma_m_s");
    positive(init_velocity_sigma_m_s, "init_velocity_sigma_m_s");
    positive(init_sigma_m, "init_sigma_m");
    positive(gate_chi2, "gate_chi2");
    positive(rigid_move_sigmas, "rigid_move_sigmas");
    positive(max_gap_s, "max_gap_s");
    positive(known_size_sigma_m, "known_size_sigma_m");
    positive(confidence_sigma_m, "confidence_sigma_m");
    positive(confidence_half_life_cycles, "confidence_half_life_cycles");
    if (max_coast_cycles < 0) {
        throw std::invalid_argument("tracker.max_coast_cycles must be ≥ 0");
    }
    if (move_confirm_cycles < 1) {
        throw std::invalid_argument("tracker.move_confirm_cycles must be ≥ 1");
    }
    if (max_rejected_cycles < move_confirm_cycles) {
        throw std::invalid_argument("tracker.max_rejected_cycles must be ≥ move_confirm_cycles");
    }
    for (int a = 0; a < 2; ++a) {
        positive(min_size_m(a), "min_size_m");
        if (!(std::isfinite(max_size_m(a)) && max_size_m(a) > min_size_m(a))) {
            throw std::invalid_argument("tracker.max_size_m must be > min_size_m");
        }
        if (known_size_m && !(std::isfinite((*known_size_m)(a)) && (*known_size_m)(a) > 0.0)) {
            throw std::invalid_argument("tracker.known_size_m must be > 0 on both axes");
        }
    }
}

HatchTracker::HatchTracker(const TrackerConfig& config) : config_(config) {
    config_.Validate();
}

void HatchTracker::Reset() {
    has_track_ = false;
    pending_.reset();
    pending_cycles_ = 0;
    rejected_in_row_ = 0;
    gated_in_row_ = {};
}

std::optional<SizePrior> HatchTracker::Size() const {
    if (!has_track_) {
        return std::nullopt;
    }
    SizePrior s;
    s.size_m = {track_.x(kLen), track_.x(kWid)};
    s.sigma_m = {std::sqrt(track_.p(kLen, kLen)), std::sqrt(track_.p(kWid, kWid))};
    s.cycles_old = track_.axis_cycles_old;
    s.from_config = track_.axis_from_config;
    return s;
}

void HatchTracker::Predict(Track& t, double time_s) const {
    const double dt = std::max(0.0, time_s - t.time_s);
    t.time_s = time_s;
    if (dt == 0.0) {
        return;
    }
    Covariance f = Covariance::Identity();
    f(kCx, kVx) = dt;
    f(kCy, kVy) = dt;
    t.x = f * t.x;
    // Piecewise-constant white acceleration on the centre; random walks on ψ and the size.
    Covariance q = Covariance::Zero();
    const double qa = config_.accel_sigma_m_s2 * config_.accel_sigma_m_s2;
    for (const auto& [pi, vi] : {std::pair{kCx, kVx}, std::pair{kCy, kVy}}) {
        q(pi, pi) = qa * dt * dt * dt * dt / 4.0;
        q(pi, vi) = q(vi, pi) = qa * dt * dt * dt / 2.0;
        q(vi, vi) = qa * dt * dt;
    }
    q(kYaw, kYaw) = std::pow(config_.yaw_rate_sigma_rad_s * dt, 2);
    q(kLen, kLen) = q(kWid, kWid) = std::pow(config_.size_rate_sigma_m_s * dt, 2);
    t.p = f * t.p * f.transpose() + q;
}

std::optional<PredictedWalls> HatchTracker::PredictWalls(double time_s) const {
    if (!has_track_) {
        return std::nullopt;
    }
    Track t = track_;
    Predict(t, time_s);
    PredictedWalls out;
    out.time_s = t.time_s;
    out.size_m = {t.x(kLen), t.x(kWid)};
    double sigma_max = 0.0;
    for (const Side s : kSides) {
        const std::size_t i = Idx(s);
        Eigen::Vector2d h;
        Row2 jac;
        EdgeModel(t.x, s, h, jac);
        const Eigen::Matrix2d cov = jac * t.p * jac.transpose();
        out.lines[i] = {h(0), h(1)};
        out.sigma_rho_m[i] = std::sqrt(std::max(0.0, cov(0, 0)));
        out.sigma_theta_rad[i] = std::sqrt(std::max(0.0, cov(1, 1)));
        out.along_m[i] = jac(0, kYaw);  // d_y for x walls, −d_x for y walls (EdgeModel)
        sigma_max = std::max(sigma_max, out.sigma_rho_m[i]);  // as Report() does
    }
    out.confidence = std::exp(-sigma_max / config_.confidence_sigma_m) *
                     std::pow(0.5, static_cast<double>(t.cycles_since_full) /
                                       config_.confidence_half_life_cycles);
    if (!std::isfinite(out.confidence) || !t.x.allFinite()) {
        out.confidence = 0.0;
    }
    return out;
}

std::optional<HatchTracker::Track> HatchTracker::StartTrack(const EdgeObservations& obs,
                                                            double time_s,
                                                            const Track* velocity_from) const {
    const auto& e = obs.edges;
    // Each axis needs both walls, or one wall and the configured size.
    std::array<bool, 2> from_config{};
    for (std::size_t a = 0; a < 2; ++a) {
        const Side lo = a == 0 ? Side::kXMin : Side::kYMin;
        const bool both = e[Idx(lo)].present && e[Idx(Opposite(lo))].present;
        const bool one = e[Idx(lo)].present || e[Idx(Opposite(lo))].present;
        if (!both && !(one && config_.known_size_m)) {
            return std::nullopt;
        }
        from_config[a] = !both;
    }
    // A rough state straight from the lines, then a proper update from a broad prior.
    double yaw_sum = 0.0;
    int yaw_n = 0;
    for (const Side s : kSides) {
        if (e[Idx(s)].present) {
            yaw_sum += e[Idx(s)].line.theta_rad - (IsXEdge(s) ? 0.0 : std::numbers::pi / 2);
            ++yaw_n;
        }
    }
    const double yaw = yaw_sum / yaw_n;
    std::array<double, 2> d{}, size{};
    for (std::size_t a = 0; a < 2; ++a) {
        const Side lo = a == 0 ? Side::kXMin : Side::kYMin;
        const Side hi = Opposite(lo);
        if (!from_config[a]) {
            size[a] = e[Idx(hi)].line.rho_m - e[Idx(lo)].line.rho_m;
            d[a] = 0.5 * (e[Idx(hi)].line.rho_m + e[Idx(lo)].line.rho_m);
        } else {
            size[a] = (*config_.known_size_m)(static_cast<Eigen::Index>(a));
            d[a] = e[Idx(lo)].present ? e[Idx(lo)].line.rho_m + 0.5 * size[a]
                                      : e[Idx(hi)].line.rho_m - 0.5 * size[a];
        }
        const auto ai = static_cast<Eigen::Index>(a);
        if (!(size[a] >= config_.min_size_m(ai) && size[a] <= config_.max_size_m(ai))) {
            return std::nullopt;
        }
    }
    Track t;
    t.time_s = time_s;
    const double c = std::cos(yaw), sn = std::sin(yaw);
    t.x << d[0] * c - d[1] * sn, d[0] * sn + d[1] * c, 0.0, 0.0, yaw, size[0], size[1];
    const double big = config_.init_sigma_m * config_.init_sigma_m;
    const double vv = config_.init_velocity_sigma_m_s * config_.init_velocity_sigma_m_s;
    const double ks = config_.known_size_sigma_m * config_.known_size_sigma_m;
    t.p.diagonal() << big, big, vv, vv, 0.01, from_config[0] ? ks : big, from_config[1] ? ks : big;
    if (velocity_from != nullptr) {
        // A moved hatch keeps drifting as it did: carry the velocity over.
        t.x.segment<2>(kVx) = velocity_from->x.segment<2>(kVx);
        t.p.block<2, 2>(kVx, kVx) = velocity_from->p.block<2, 2>(kVx, kVx);
    }
    for (const Side s : kSides) {
        if (!e[Idx(s)].present) {
            continue;
        }
        const Innovation in = ComputeInnovation(config_, t.x, t.p, s, e[Idx(s)]);
        if (!in.ok) {
            return std::nullopt;
        }
        ApplyUpdate(t.x, t.p, in);
    }
    if (!t.x.allFinite() || !t.p.allFinite()) {
        return std::nullopt;
    }
    for (const Side s : kSides) {
        t.cycles_since_observed[Idx(s)] = e[Idx(s)].present ? 0U : 1U;
        t.ever_observed[Idx(s)] = e[Idx(s)].present;
        t.last_observed_s[Idx(s)] = e[Idx(s)].present ? time_s : 0.0;
    }
    t.axis_from_config = from_config;
    t.axis_cycles_old = {from_config[0] ? 1U : 0U, from_config[1] ? 1U : 0U};
    t.cycles_since_full = obs.Count() == 4 ? 0U : 1U;
    t.cycles = 1;
    return t;
}

TrackedHatch HatchTracker::Update(const CycleResult& cycle, double time_s) {
    return Update(ObservationsFromCycle(cycle), time_s);
}

// The gate's verdict on one cycle's edges against the prediction.
struct HatchTracker::Gating {
    std::array<Innovation, 4> inn;
    int n_meas = 0;
    int n_gated = 0;
    /// Two or more walls off the track (a move or a new hatch), or every wall this cycle
    /// measured. One wall off alone is an outlier (cargo, the grab) and is just gated.
    bool rejected = false;
};

// One cycle (tracker.hpp): drop a stale track, start one, or predict, gate each wall (χ²),
// restart on a move, and update with the walls that passed.
TrackedHatch HatchTracker::Update(const EdgeObservations& obs_in, double time_s) {
    ++counters_.cycles;
    const EdgeObservations obs = UsableObservations(obs_in);
    if (!std::isfinite(time_s)) {
        ++counters_.no_track;
        TrackedHatch out;
        out.note = "scan time is not finite";
        return out;
    }
    uint64_t* start_counter = &counters_.started_first;
    std::string start_note = "first track";
    DropStaleTrack(time_s, start_counter, start_note);

    std::array<TrackedEdge, 4> edges;
    for (const Side s : kSides) {
        TrackedEdge& te = edges[Idx(s)];
        te.side = s;
        te.measured = obs.edges[Idx(s)].present;
        te.measured_line = obs.edges[Idx(s)].line;
        te.use = te.measured ? EdgeUse::kObserved : EdgeUse::kMissing;
    }
    if (!has_track_) {
        const std::optional<Track> t = StartTrack(obs, time_s, nullptr);
        if (!t) {
            ++counters_.no_track;
            TrackedHatch out;
            out.edges = edges;
            out.note = "no track: " + std::to_string(obs.Count()) +
                       " of 4 walls in this cycle (a track starts from four making a plausible "
                       "hatch, or from three and a known size)";
            return out;
        }
        return StartNew(*t, start_counter, start_note, edges);
    }

    Track prior = track_;
    Predict(prior, time_s);
    const Gating gating = GateEdges(prior, obs, edges);
    if (gating.rejected) {
        if (std::optional<TrackedHatch> moved = RestartOnMove(prior, obs, time_s, gating, edges)) {
            return *moved;
        }
    } else {
        rejected_in_row_ = 0;
        pending_.reset();
        pending_cycles_ = 0;
    }
    if (std::optional<TrackedHatch> restarted = RestartOnPersistentGating(obs, time_s, edges)) {
        return *restarted;
    }
    return ApplyEdges(prior, obs, gating.rejected, edges);
}

// A measurement the filter cannot use (NaN) is treated as not measured.
EdgeObservations HatchTracker::UsableObservations(const EdgeObservations& in) {
    EdgeObservations obs = in;
    for (EdgeObservation& o : obs.edges) {
        if (o.present &&
            !(std::isfinite(o.line.rho_m) && std::isfinite(o.line.theta_rad) &&
              std::isfinite(o.sigma_m) && std::isfinite(o.length_m) && o.midpoint_m.allFinite())) {
            o.present = false;
        }
    }
    for (const Side s : kSides) {
        if (!obs.edges[Idx(s)].present) {
            ++counters_.edges_missing[Idx(s)];
        }
    }
    return obs;
}

// Reasons to drop the track before this cycle (each counted when a new one starts): time went
// back (a new replay pass), a long gap between scans, or too many cycles without a usable wall.
void HatchTracker::DropStaleTrack(double time_s,
                                  uint64_t*& start_counter,
                                  std::string& start_note) {
    if (!has_track_) {
        return;
    }
    if (time_s < track_.time_s) {
        Reset();
        start_counter = &counters_.started_time_backwards;
        start_note =
            "scan time went back by " + Num(track_.time_s - time_s, 1) + " s (a new replay pass?)";
    } else if (time_s - track_.time_s > config_.max_gap_s) {
        Reset();
        start_counter = &counters_.started_gap;
        start_note = Num(time_s - track_.time_s, 0) + " s since the last scan (more than " +
                     Num(config_.max_gap_s, 0) + " s)";
    } else if (track_.cycles_since_used > static_cast<uint32_t>(config_.max_coast_cycles)) {
        Reset();
        start_counter = &counters_.started_lost;
        start_note =
            "track lost: " + Num(track_.cycles_since_used) + " cycles without a usable wall";
    }
}

TrackedHatch HatchTracker::StartNew(const Track& t,
                                    uint64_t* counter,
                                    const std::string& note,
                                    std::array<TrackedEdge, 4>& edges) {
    track_ = t;
    has_track_ = true;
    ++track_id_;
    ++*counter;
    pending_.reset();
    pending_cycles_ = 0;
    rejected_in_row_ = 0;
    gated_in_row_ = {};
    for (const Side s : kSides) {
        if (edges[Idx(s)].use == EdgeUse::kObserved) {
            ++counters_.edges_used[Idx(s)];
        }
    }
    TrackedHatch out = Report(track_, TrackStatus::kStarted, edges);
    out.note = "track started: " + note;
    return out;
}

// The per-wall gate: the innovation of each measured wall against the prediction, d² against
// χ²(2 dof) (tracker.hpp).
HatchTracker::Gating HatchTracker::GateEdges(const Track& prior,
                                             const EdgeObservations& obs,
                                             std::array<TrackedEdge, 4>& edges) {
    Gating g;
    for (const Side s : kSides) {
        TrackedEdge& te = edges[Idx(s)];
        if (!te.measured) {
            gated_in_row_[Idx(s)] = 0;  // "in a row" means measured and gated each time
            continue;
        }
        ++g.n_meas;
        g.inn[Idx(s)] = ComputeInnovation(config_, prior.x, prior.p, s, obs.edges[Idx(s)]);
        te.innovation_m = g.inn[Idx(s)].offset_m;
        te.mahalanobis_sq = g.inn[Idx(s)].d2;
        if (!g.inn[Idx(s)].ok || g.inn[Idx(s)].d2 > config_.gate_chi2) {
            te.use = EdgeUse::kGated;
            ++g.n_gated;
            ++counters_.edges_gated[Idx(s)];
            ++gated_in_row_[Idx(s)];
        } else {
            gated_in_row_[Idx(s)] = 0;
        }
    }
    g.rejected = g.n_meas > 0 && (g.n_gated >= 2 || g.n_gated == g.n_meas);
    return g;
}

// A rejected cycle may be the same hatch moved (§6.4: a ship's step on its moorings): at once
// when the walls moved rigidly (both walls of an axis gated by the same offset: the size is
// unchanged), or after move_confirm_cycles rejected cycles that agree with each other.
std::optional<TrackedHatch> HatchTracker::RestartOnMove(const Track& prior,
                                                        const EdgeObservations& obs,
                                                        double time_s,
                                                        const Gating& gating,
                                                        std::array<TrackedEdge, 4>& edges) {
    ++counters_.rejected;
    ++rejected_in_row_;
    auto all_observed = [&] {
        for (TrackedEdge& te : edges) {
            te.use = te.measured ? EdgeUse::kObserved : EdgeUse::kMissing;
        }
    };
    // A rigid move: on some axis both walls are gated, and on every axis with both walls
    // measured their offsets agree (the size is unchanged) within the innovations' σ.
    bool rigid = config_.restart_on_rigid_move;
    bool axis_moved = false;
    std::string moved_walls;
    for (std::size_t a = 0; a < 2 && rigid; ++a) {
        const Side lo = a == 0 ? Side::kXMin : Side::kYMin;
        const Side hi = Opposite(lo);
        if (!edges[Idx(lo)].measured || !edges[Idx(hi)].measured) {
            continue;
        }
        const Innovation& il = gating.inn[Idx(lo)];
        const Innovation& ih = gating.inn[Idx(hi)];
        const double sd = std::sqrt(il.s(0, 0) + ih.s(0, 0));
        rigid = rigid && il.ok && ih.ok &&
                std::abs(ih.offset_m - il.offset_m) <= config_.rigid_move_sigmas * sd;
        if (edges[Idx(lo)].use == EdgeUse::kGated && edges[Idx(hi)].use == EdgeUse::kGated) {
            axis_moved = true;
            moved_walls += std::string(moved_walls.empty() ? "" : ", ") + SideName(lo) + " " +
                           Num(il.offset_m, 2) + " m and " + SideName(hi) + " " +
                           Num(ih.offset_m, 2) + " m";
        }
    }
    if (rigid && axis_moved) {
        if (const std::optional<Track> t = StartTrack(obs, time_s, &prior)) {
            const Eigen::Vector2d moved = t->x.segment<2>(kCx) - prior.x.segment<2>(kCx);
            all_observed();
            return StartNew(*t, &counters_.started_moved,
                            "a rigid move: " + moved_walls +
                                " off the track with the size unchanged; the hatch moved by [" +
                                Num(moved.x(), 2) + ", " + Num(moved.y(), 2) + "] m",
                            edges);
        }
    }
    // Does this cycle agree with the previous rejected ones? Then the hatch has moved.
    bool agrees = false;
    if (pending_) {
        Predict(*pending_, time_s);
        agrees = true;
        for (const Side s : kSides) {
            if (obs.edges[Idx(s)].present) {
                const Innovation in =
                    ComputeInnovation(config_, pending_->x, pending_->p, s, obs.edges[Idx(s)]);
                agrees = agrees && in.ok && in.d2 <= config_.gate_chi2;
            }
        }
        agrees = agrees && gating.n_meas >= 2;
    }
    if (agrees) {
        for (const Side s : kSides) {
            if (obs.edges[Idx(s)].present) {
                ApplyUpdate(
                    pending_->x, pending_->p,
                    ComputeInnovation(config_, pending_->x, pending_->p, s, obs.edges[Idx(s)]));
                pending_->ever_observed[Idx(s)] = true;
                pending_->last_observed_s[Idx(s)] = time_s;
            }
        }
        ++pending_cycles_;
    } else {
        pending_ = StartTrack(obs, time_s, &prior);
        pending_cycles_ = pending_ ? 1 : 0;
    }
    if (pending_ && pending_cycles_ >= config_.move_confirm_cycles) {
        Track t = *pending_;
        t.cycles = static_cast<uint32_t>(pending_cycles_);
        const Eigen::Vector2d moved = t.x.segment<2>(kCx) - prior.x.segment<2>(kCx);
        all_observed();
        return StartNew(
            t, &counters_.started_moved,
            std::to_string(pending_cycles_) +
                " rejected cycles in a row agree with each other: the hatch moved by [" +
                Num(moved.x(), 2) + ", " + Num(moved.y(), 2) + "] m",
            edges);
    }
    return std::nullopt;
}

// Persistent gating: the track no longer describes what is measured (a new rail car, or a
// start from a wrong wall). Start again from this cycle when it can start a track.
std::optional<TrackedHatch> HatchTracker::RestartOnPersistentGating(
    const EdgeObservations& obs, double time_s, std::array<TrackedEdge, 4>& edges) {
    const int worst_gated = *std::max_element(gated_in_row_.begin(), gated_in_row_.end());
    if (rejected_in_row_ < config_.max_rejected_cycles &&
        worst_gated < config_.max_rejected_cycles) {
        return std::nullopt;
    }
    const std::optional<Track> t = StartTrack(obs, time_s, nullptr);
    if (!t) {
        return std::nullopt;
    }
    for (TrackedEdge& te : edges) {
        te.use = te.measured ? EdgeUse::kObserved : EdgeUse::kMissing;
    }
    return StartNew(
        *t, &counters_.started_persistent,
        "gated for " + std::to_string(std::max(rejected_in_row_, worst_gated)) + " cycles in a row",
        edges);
}

// The Kalman update with the walls that passed the gate, one at a time (independent
// measurements), and the bookkeeping of what was seen when.
TrackedHatch HatchTracker::ApplyEdges(const Track& prior,
                                      const EdgeObservations& obs,
                                      bool rejected,
                                      std::array<TrackedEdge, 4>& edges) {
    track_ = prior;
    uint32_t used = 0;
    for (const Side s : kSides) {
        const std::size_t i = Idx(s);
        if (edges[i].use != EdgeUse::kObserved) {
            ++track_.cycles_since_observed[i];
            continue;
        }
        ApplyUpdate(track_.x, track_.p,
                    ComputeInnovation(config_, track_.x, track_.p, s, obs.edges[i]));
        track_.cycles_since_observed[i] = 0;
        track_.ever_observed[i] = true;
        track_.last_observed_s[i] = track_.time_s;
        ++counters_.edges_used[i];
        ++used;
    }
    for (std::size_t a = 0; a < 2; ++a) {
        const Side lo = a == 0 ? Side::kXMin : Side::kYMin;
        if (edges[Idx(lo)].use == EdgeUse::kObserved &&
            edges[Idx(Opposite(lo))].use == EdgeUse::kObserved) {
            track_.axis_cycles_old[a] = 0;
            track_.axis_from_config[a] = false;
        } else {
            ++track_.axis_cycles_old[a];
        }
    }
    track_.cycles_since_full = used == 4 ? 0U : track_.cycles_since_full + 1U;
    track_.cycles_since_used = used > 0 ? 0U : track_.cycles_since_used + 1U;
    ++track_.cycles;
    if (used > 0) {
        ++counters_.updated;
    } else {
        ++counters_.coasted;
    }
    TrackedHatch out =
        Report(track_, used > 0 ? TrackStatus::kUpdated : TrackStatus::kCoasting, edges);
    out.rejected = rejected;
    return out;
}

TrackedHatch HatchTracker::Report(const Track& t,
                                  TrackStatus status,
                                  const std::array<TrackedEdge, 4>& edges_in) const {
    TrackedHatch out;
    out.valid = true;
    out.status = status;
    out.track_id = track_id_;
    out.track_cycles = t.cycles;
    out.time_s = t.time_s;
    out.centre_m = t.x.segment<2>(kCx);
    out.velocity_m_s = t.x.segment<2>(kVx);
    out.yaw_rad = t.x(kYaw);
    out.size_m = {t.x(kLen), t.x(kWid)};
    auto sd = [&](int i) { return std::sqrt(std::max(0.0, t.p(i, i))); };
    out.centre_sigma_m = {sd(kCx), sd(kCy)};
    out.velocity_sigma_m_s = {sd(kVx), sd(kVy)};
    out.yaw_sigma_rad = sd(kYaw);
    out.size_sigma_m = {sd(kLen), sd(kWid)};
    out.edges = edges_in;
    out.cycles_since_full_observation = t.cycles_since_full;

    std::array<Edge, 4> lines;
    double sigma_max = 0.0;
    for (const Side s : kSides) {
        const std::size_t i = Idx(s);
        TrackedEdge& te = out.edges[i];
        Eigen::Vector2d h;
        Row2 jac;
        EdgeModel(t.x, s, h, jac);
        te.line = {h(0), h(1)};
        te.sigma_m = std::sqrt(std::max(0.0, (jac.row(0) * t.p * jac.row(0).transpose())(0)));
        te.observed = te.use == EdgeUse::kObserved;
        te.cycles_since_observed = t.cycles_since_observed[i];
        te.ever_observed = t.ever_observed[i];
        te.last_observed_s = t.last_observed_s[i];
        lines[i] = {true, te.line, 0U, 0.0};
        sigma_max = std::max(sigma_max, te.sigma_m);
        out.edges_observed += te.observed ? 1U : 0U;

        // Say what a wall not seen now is carried from (never as if seen).
        const std::size_t a = Axis(s);
        const double size = out.size_m(static_cast<Eigen::Index>(a));
        std::string from;
        if (te.observed) {
            te.note = std::string(SideName(s)) + " observed";
            continue;
        }
        if (edges_in[Idx(Opposite(s))].use == EdgeUse::kObserved) {
            from = t.axis_from_config[a]
                       ? "carried from the configured size (" + Num(size, 2) + " m)"
                       : "carried from the track (size " + Num(size, 2) + " m, " +
                             Num(t.axis_cycles_old[a]) + " cycles old)";
        } else {
            from = std::string("carried from the track's prediction (neither ") +
                   (a == 0 ? "x" : "y") + " wall used this cycle; this one last used " +
                   Num(te.cycles_since_observed) + " cycles ago)";
        }
        if (te.use == EdgeUse::kGated) {
            te.note = std::string(SideName(s)) + " gated out (" + Num(te.innovation_m, 2) +
                      " m off the track, d² " + Num(te.mahalanobis_sq, 1) + " > " +
                      Num(config_.gate_chi2, 1) + "); " + from;
        } else {
            te.note = std::string(SideName(s)) + " " + from;
        }
    }
    if (const auto corners = CornersFromEdges(lines)) {
        out.corners = *corners;
        out.corners_valid = true;
        out.corner_sigma_m = CornerSigmas(t.x, t.p, out.corners);
    }
    out.confidence = std::exp(-sigma_max / config_.confidence_sigma_m) *
                     std::pow(0.5, static_cast<double>(t.cycles_since_full) /
                                       config_.confidence_half_life_cycles);
    if (!std::isfinite(out.confidence)) {
        out.confidence = 0.0;
    }
    return out;
}

}  // namespace hatch
