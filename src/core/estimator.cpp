#include "hatch/estimator.hpp"

#include "hatch/edges.hpp"
#include "hatch/refine.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <stdexcept>
#include <string>
#include <vector>

namespace hatch {

namespace {

constexpr std::array<Side, 4> kSides = {Side::kXMin, Side::kXMax, Side::kYMin, Side::kYMax};

std::string Fixed(double v, int decimals) {
    char buf[48];
    if (decimals <= 1) {
        std::snprintf(buf, sizeof buf, "%.1f", v);
    } else if (decimals == 2) {
        std::snprintf(buf, sizeof buf, "%.2f", v);
    } else {
        std::snprintf(buf, sizeof buf, "%.3f", v);
    }
    return buf;
}

std::string Join(const std::vector<std::string>& parts) {
    std::string out;
    for (const std::string& p : parts) {
        out += (out.empty() ? "" : "; ") + p;
    }
    return out;
}

}  // namespace

void ResultConfig::Validate() const {
    if (!(std::isfinite(max_corner_sigma_m) && max_corner_sigma_m > 0.0 &&
          max_corner_sigma_m <= 10.0)) {
        throw std::invalid_argument("result.max_corner_sigma_m must be in (0, 10] m");
    }
    if (max_carried_cycles < 0 || max_carried_cycles > 1000) {
        throw std::invalid_argument("result.max_carried_cycles must be in [0, 1000]");
    }
    if (!(std::isfinite(max_size_jump_m) && max_size_jump_m > 0.0 && max_size_jump_m <= 100.0)) {
        throw std::invalid_argument("result.max_size_jump_m must be in (0, 100] m");
    }
    // 5° of doubt about a mount is no calibration at all.
    if (!(mount_sigma_rad >= 0.0 && mount_sigma_rad <= 5.0 * std::numbers::pi / 180.0)) {
        throw std::invalid_argument("lidar.mount.sigma_deg must be in [0, 5] degrees");
    }
    if (!(scan_angle_sigma_rad >= 0.0 && scan_angle_sigma_rad <= 5.0 * std::numbers::pi / 180.0)) {
        throw std::invalid_argument(
            "pt.latency_sigma_ms × scan.speed_deg_s must be at most 5 degrees of scan angle");
    }
}

double CalibrationSigma(const ResultConfig& c, const Eigen::Vector2d& corner_m, double depth_m) {
    const double m2 = c.mount_sigma_rad * c.mount_sigma_rad;
    const double s2 = c.scan_angle_sigma_rad * c.scan_angle_sigma_rad;
    return std::sqrt(depth_m * depth_m * (2.0 * m2 + s2) + corner_m.squaredNorm() * m2);
}

void EstimatorConfig::Validate() const {
    tracker.Validate();
    full_hatch.Validate();
    acceptance.Validate();
    result.Validate();
}

HatchEstimator::HatchEstimator(const EstimatorConfig& config, const PipelineConfig& pipeline_config)
    : config_(config), pipeline_config_(pipeline_config), tracker_(config.tracker) {
    config_.Validate();
    pipeline_config_.Validate();
}

HatchEstimate HatchEstimator::Estimate(const HatchPipeline& pipeline, const ScanEvidence& ev) {
    HatchEstimate out;
    // The track predicted to this scan: the line search's window and what it expects.
    std::optional<PredictedWalls> prediction;
    if (config_.track_cycles) {
        prediction = tracker_.PredictWalls(ev.time_s);
    }
    FindEdges(pipeline, prediction, out);
    const EdgeObservations obs = FallBack(pipeline, ev, out);
    if (!ev.evaluated) {
        // The scan's data cannot be trusted: its outline is no answer (the cause comes first).
        CycleResult& m = out.measurement;
        m.reason = "scan not evaluated: " + ev.not_evaluated_reason +
                   (m.found ? std::string() : "; " + m.reason);
        m.found = false;
    }
    if (config_.track_cycles) {
        out.tracked = tracker_.Update(obs, ev.time_s);
        out.result = AnswerFromTrack(*out.tracked, prediction, ev, out.measurement);
    } else {
        out.result = AnswerFromMeasurement(out.measurement, ev);
    }
    return out;
}

std::optional<Eigen::Vector2d> HatchEstimator::DrawingsSize() const {
    if (config_.full_hatch.known_size_m) {
        return config_.full_hatch.known_size_m;
    }
    if (pipeline_config_.known_length_x_m > 0.0) {
        return Eigen::Vector2d(pipeline_config_.known_length_x_m, pipeline_config_.known_width_y_m);
    }
    return std::nullopt;
}

// Steps 1–3: lines, acceptance where expected, edges (FinishWithTrack runs the narrowed search
// and falls back to the full one in the same cycle).
void HatchEstimator::FindEdges(const HatchPipeline& pipeline,
                               const std::optional<PredictedWalls>& prediction,
                               HatchEstimate& out) const {
    ExpectedAcceptance acceptance;
    acceptance.config = config_.acceptance;
    acceptance.known_size_m = DrawingsSize();  // the drawings' size, not the track's
    acceptance.size_tolerance_m = config_.full_hatch.size_tolerance_m;
    WindowedCycle w = FinishWithTrack(pipeline, prediction, &acceptance);
    out.measurement = std::move(w.result);
    out.hough_window = w.use;
    out.hough_window_fallback = std::move(w.fallback_reason);
    out.shallow_reason = std::move(w.shallow_reason);
}

// Step 4: the exactly full hatch (full_hatch.hpp), needed when the scan is not found or not of
// the known size (the track's, else the drawings'); with hatch.full_hatch_every_cycle it also
// runs beside a good cycle, for evaluation, without feeding the track. Returns the walls the
// track gets: none from a scan that was not evaluated.
EdgeObservations HatchEstimator::FallBack(const HatchPipeline& pipeline,
                                          const ScanEvidence& ev,
                                          HatchEstimate& out) const {
    if (!config_.track_cycles || !ev.evaluated) {
        return {};
    }
    EdgeObservations obs = ObservationsFromCycle(out.measurement);
    std::optional<KnownSize> size;
    if (const std::optional<SizePrior> prior = tracker_.Size()) {
        size = KnownSizeFromTrack(*prior);
    } else if (const std::optional<Eigen::Vector2d> known = DrawingsSize()) {
        size = KnownSizeFromConfig(*known);
    }
    const CycleResult& m = out.measurement;
    out.full_hatch_used = size && (!m.found || (m.size_m - size->size_m).cwiseAbs().maxCoeff() >
                                                   config_.full_hatch.size_tolerance_m);
    if (size && (out.full_hatch_used || pipeline_config_.full_hatch_every_cycle)) {
        const FullHatchImages images{&pipeline.image_x(), &pipeline.image_y(),
                                     pipeline.image_frame()};
        out.full_hatch = FitFullHatch(m, *size, config_.full_hatch, &images);
        // A found scan of another size is replaced only by a fit that saw all four walls at
        // the known size (a cargo line taken for a wall, the wall itself seen in part). A fit
        // that has to infer a wall would hide a real change (the next carrier is shorter):
        // then the scan's own walls go to the track, whose gate judges them.
        if (out.full_hatch_used && out.full_hatch->found &&
            (!m.found || out.full_hatch->walls_observed == 4)) {
            obs = ObservationsFromFit(*out.full_hatch, m);
        } else if (m.found) {
            out.full_hatch_used = false;
        }
    }
    return obs;
}

// Step 6 with tracking: the tracked hatch after this scan, and every reason not to act on it.
HatchResult HatchEstimator::AnswerFromTrack(const TrackedHatch& t,
                                            const std::optional<PredictedWalls>& prior,
                                            const ScanEvidence& ev,
                                            const CycleResult& m) const {
    HatchResult r;
    std::vector<std::string> reasons;
    if (!ev.evaluated) {
        reasons.push_back("scan not evaluated: " + ev.not_evaluated_reason);
    }
    if (!t.valid || !t.corners_valid) {
        reasons.push_back(t.valid ? "the tracked walls do not form a hatch outline" : t.note);
        r.reason = Join(reasons);
        return r;
    }
    r.source = ResultSource::kTrack;
    r.track_id = t.track_id;
    r.has_corners = true;
    r.corners = t.corners;
    r.corner_sigma_m = t.corner_sigma_m;
    r.size_m = t.size_m;
    r.size_sigma_m = t.size_sigma_m;
    r.yaw_rad = t.yaw_rad;
    std::array<Line, 4> lines;
    std::array<double, 4> sigmas{};
    for (const Side s : kSides) {
        const std::size_t i = static_cast<std::size_t>(s);
        const TrackedEdge& te = t.edges[i];
        ResultWall& w = r.walls[i];
        w.state = te.observed        ? WallState::kSeen
                  : te.ever_observed ? WallState::kCarried
                                     : WallState::kInferred;
        w.cycles_since_seen = te.observed ? 0U : te.cycles_since_observed;
        w.line = te.line;
        w.sigma_m = te.sigma_m;
        lines[i] = te.line;
        sigmas[i] = te.sigma_m;
        r.walls_seen += te.observed ? 1U : 0U;
        if (!te.observed) {
            r.age_cycles = std::max(r.age_cycles, w.cycles_since_seen);
            if (te.ever_observed) {
                r.age_s = std::max(r.age_s, ev.time_s - te.last_observed_s);
            }
        }
        const int limit = config_.result.max_carried_cycles;
        if (w.state == WallState::kCarried && w.cycles_since_seen > static_cast<uint32_t>(limit)) {
            reasons.push_back(std::string(SideName(s)) + " not seen for " +
                              std::to_string(w.cycles_since_seen) + " cycles (limit " +
                              std::to_string(limit) + ")");
        } else if (w.state == WallState::kInferred && !config_.result.allow_inferred) {
            reasons.push_back(std::string(SideName(s)) +
                              " never seen in this track (placed from the size)");
        }
    }
    r.depth_m = CoamingDepth(m);
    AddCalibration(r, sigmas);
    // Each axis needs a wall seen in this scan: otherwise nothing here confirms where the hatch
    // is along it (a move would go unseen).
    for (std::size_t a = 0; a < 2; ++a) {
        if (!t.edges[2 * a].observed && !t.edges[2 * a + 1].observed) {
            reasons.push_back(std::string("neither ") + (a == 0 ? "x" : "y") +
                              " wall seen in this scan");
        }
    }
    if (t.rejected) {
        std::string gated;
        for (const TrackedEdge& te : t.edges) {
            if (te.use == EdgeUse::kGated) {
                gated += (gated.empty() ? "" : ", ") + std::string(SideName(te.side)) + " " +
                         Fixed(te.innovation_m, 2) + " m";
            }
        }
        reasons.push_back("this scan disagrees with the track (" + gated + " off)");
    }
    for (std::size_t i = 0; i < 4; ++i) {
        if (!(r.corner_sigma_m[i] <= config_.result.max_corner_sigma_m)) {
            reasons.push_back("corner " + std::string(SideName(r.corners[i].a)) + "/" +
                              SideName(r.corners[i].b) + " σ " + Fixed(r.corner_sigma_m[i], 3) +
                              " m > " + Fixed(config_.result.max_corner_sigma_m, 3) + " m");
        }
    }
    const PipelineConfig& pc = pipeline_config_;
    if (r.size_m.x() < pc.min_length_x_m || r.size_m.y() < pc.min_width_y_m ||
        r.size_m.x() > pc.max_length_x_m || r.size_m.y() > pc.max_width_y_m) {
        reasons.push_back("size " + Fixed(r.size_m.x(), 2) + " × " + Fixed(r.size_m.y(), 2) +
                          " m outside the bounds");
    }
    if (t.status == TrackStatus::kStarted && prior &&
        prior->confidence >= config_.acceptance.min_confidence) {
        const Eigen::Vector2d jump = (r.size_m - prior->size_m).cwiseAbs();
        if (jump.maxCoeff() > config_.result.max_size_jump_m) {
            reasons.push_back("the size jumped by [" + Fixed(jump.x(), 2) + ", " +
                              Fixed(jump.y(), 2) + "] m against the track");
        }
    }
    std::array<double, 4> inward{};
    for (std::size_t i = 0; i < 4; ++i) {
        inward[i] = pc.safety_margin_m + pc.margin_sigma_factor * sigmas[i];
    }
    if (const auto safe = ShrunkOutline(lines, inward, r.corners)) {
        r.corners_safe = *safe;
        r.safe_valid = true;
    }
    if (!r.safe_valid) {
        reasons.push_back("the safe outline vanishes (margin larger than the hatch)");
    }
    CheckAnswer(r, Join(reasons));
    return r;
}

// Step 6 without tracking: this scan alone (the paper's method, one scan, one answer).
HatchResult HatchEstimator::AnswerFromMeasurement(const CycleResult& m,
                                                  const ScanEvidence& ev) const {
    HatchResult r;
    if (!m.found) {
        r.reason = m.reason;
        return r;
    }
    (void)ev;
    r.source = ResultSource::kMeasurement;
    r.has_corners = true;
    r.corners = m.corners;
    r.corner_sigma_m = m.corner_sigma_m;
    r.size_m = m.size_m;
    r.yaw_rad = m.yaw_rad;
    std::vector<std::string> reasons;
    for (const Side s : kSides) {
        const std::size_t i = static_cast<std::size_t>(s);
        r.walls[i] = {WallState::kSeen, 0U, m.edges[i].line, m.edge_fits[i].sigma_rho_m};
    }
    r.walls_seen = 4;
    r.safe_valid = m.safe_valid;
    r.corners_safe = m.corners_safe;
    r.depth_m = CoamingDepth(m);
    std::array<double, 4> wall_sigmas{};
    std::array<Line, 4> lines;
    for (std::size_t i = 0; i < 4; ++i) {
        wall_sigmas[i] = m.edge_fits[i].sigma_rho_m;
        lines[i] = m.edges[i].line;
    }
    AddCalibration(r, wall_sigmas);
    if (r.calibration_sigma_m != std::array<double, 4>{}) {
        // The safe outline again, with the calibration's part in each wall's σ.
        const PipelineConfig& pc = pipeline_config_;
        std::array<double, 4> inward{};
        for (std::size_t i = 0; i < 4; ++i) {
            inward[i] = pc.safety_margin_m + pc.margin_sigma_factor * wall_sigmas[i];
        }
        const auto safe = ShrunkOutline(lines, inward, r.corners);
        r.safe_valid = safe.has_value();
        if (safe) {
            r.corners_safe = *safe;
        }
    }
    if (!r.safe_valid) {
        reasons.push_back("the safe outline vanishes (margin larger than the hatch)");
    }
    for (std::size_t i = 0; i < 4; ++i) {
        // Not estimated (0) with the paper's Eq. (7) lines: nothing to check.
        if (r.corner_sigma_m[i] > config_.result.max_corner_sigma_m) {
            reasons.push_back("corner " + std::string(SideName(r.corners[i].a)) + "/" +
                              SideName(r.corners[i].b) + " σ " + Fixed(r.corner_sigma_m[i], 3) +
                              " m > " + Fixed(config_.result.max_corner_sigma_m, 3) + " m");
        }
    }
    CheckAnswer(r, Join(reasons));
    return r;
}

// The depth the calibration's angles act over: the walls' tops as this scan measured them (the
// median, HatchPipeline::WallTopDepth), else the geofence's deepest, which overstates it.
double HatchEstimator::CoamingDepth(const CycleResult& m) const {
    return MedianWallTop(m).value_or(pipeline_config_.geofence.z_max_m);
}

// Each corner's σ gets the calibration's part in quadrature; each wall's σ (for the safe
// outline) the larger part of its two corners.
void HatchEstimator::AddCalibration(HatchResult& r, std::array<double, 4>& wall_sigmas) const {
    const ResultConfig& c = config_.result;
    if (c.mount_sigma_rad == 0.0 && c.scan_angle_sigma_rad == 0.0) {
        return;
    }
    std::array<double, 4> wall_cal{};
    for (std::size_t i = 0; i < 4; ++i) {
        const double cal = CalibrationSigma(c, r.corners[i].p_m, r.depth_m);
        r.calibration_sigma_m[i] = cal;
        r.corner_sigma_m[i] = std::hypot(r.corner_sigma_m[i], cal);
        for (const Side s : {r.corners[i].a, r.corners[i].b}) {
            double& w = wall_cal[static_cast<std::size_t>(s)];
            w = std::max(w, cal);
        }
    }
    for (std::size_t s = 0; s < 4; ++s) {
        wall_sigmas[s] = std::hypot(wall_sigmas[s], wall_cal[s]);
    }
}

void HatchEstimator::CheckAnswer(HatchResult& r, std::string reasons) const {
    r.valid = r.has_corners && reasons.empty();
    r.reason = std::move(reasons);
}

}  // namespace hatch
