// Per-cycle errors and the dataset metrics: the paper's §6.3 (ASH, MSH, HSTD, PSTD) and the
// ground-truth ones it could not compute (corner error, detection rate).
#include <algorithm>
#include <cmath>
#include <map>
#include <numbers>
#include <numeric>

#include "hatch/eval/eval.hpp"

namespace hatch::eval {

namespace {

constexpr double kDegToRad = std::numbers::pi / 180.0;

double Overlap(double a0, double a1, double b0, double b1) {
    return std::min(a1, b1) - std::max(a0, b0);
}

/// Lines are undirected: a θ difference is only meaningful modulo 180°, reported in (−90, 90].
double WrapHalfTurn(double deg) {
    double d = std::fmod(deg, 180.0);
    if (d > 90.0) {
        d -= 180.0;
    } else if (d <= -90.0) {
        d += 180.0;
    }
    return d;
}

/// Midpoint of the truth edge: the mean of the two truth corners that lie on it.
std::optional<std::array<double, 2>> EdgeMidpoint(const TruthCycle& t, std::size_t side) {
    std::array<double, 2> sum{0.0, 0.0};
    int n = 0;
    for (const TruthCorner& c : t.corners) {
        if ((c.key & (1U << side)) != 0U) {
            sum[0] += c.xy_m[0];
            sum[1] += c.xy_m[1];
            ++n;
        }
    }
    if (n != 2) {
        return std::nullopt;
    }
    return std::array<double, 2>{sum[0] / 2.0, sum[1] / 2.0};
}

/// Signed offset of `found` from `truth` along the truth normal n_t = (cos θt, sin θt), at the
/// truth edge's midpoint M: walk from M along n_t to the found line, and add how far M itself
/// is from the truth line (zero for a consistent truth file).
std::optional<double> EdgeOffset(const Line& truth,
                                 const Line& found,
                                 const std::array<double, 2>& m) {
    const double ct = std::cos(truth.theta_deg * kDegToRad);
    const double st = std::sin(truth.theta_deg * kDegToRad);
    const double cf = std::cos(found.theta_deg * kDegToRad);
    const double sf = std::sin(found.theta_deg * kDegToRad);
    const double dot = ct * cf + st * sf;
    if (std::abs(dot) < 1e-6) {
        return std::nullopt;  // perpendicular lines: no offset along the truth normal
    }
    const double s = (found.rho_m - (m[0] * cf + m[1] * sf)) / dot;
    return (m[0] * ct + m[1] * st - truth.rho_m) + s;
}

double Mean(const std::vector<double>& v) {
    return std::accumulate(v.begin(), v.end(), 0.0) / static_cast<double>(v.size());
}

std::optional<double> SampleStd(const std::vector<double>& v) {
    if (v.size() < 2) {
        return std::nullopt;
    }
    const double m = Mean(v);
    double ss = 0.0;
    for (double x : v) {
        ss += (x - m) * (x - m);
    }
    return std::sqrt(ss / static_cast<double>(v.size() - 1));
}

/// The PLC's answer: `result` when the cycle has it, else the measurement (valid = found), whose
/// corner errors (`measured`, per truth corner) the caller has already matched.
void EvaluateAnswer(const TruthCycle& t,
                    const ResultCycle& r,
                    const std::vector<std::optional<double>>& measured,
                    CycleEval& e) {
    if (!r.result) {
        e.valid = r.found;
        e.valid_reason = r.reason;
        e.result_source = "measurement";
        if (r.found) {
            e.result_corner_error_m = measured;
            e.result_size_m = r.size_m;
        }
        return;
    }
    const ResultAnswer& a = *r.result;
    e.result_object = true;
    e.valid = a.valid;
    e.valid_reason = a.reason;
    e.result_source = a.source;
    e.result_wall_state = a.wall_state;
    e.result_size_m = a.size_m;
    // One match gives both the error and the σ of each truth corner's namesake.
    const auto match = MatchCorners(t.corners, a.corners);
    e.result_corner_error_m = CornerErrors(t.corners, a.corners, match);
    for (std::size_t i = 0; i < t.corners.size(); ++i) {
        if (match[i] && *match[i] < a.corner_sigma_m.size()) {
            e.result_corner_sigma_m[i] = a.corner_sigma_m[*match[i]];
        }
    }
}

CycleEval EvaluateCycle(const TruthCycle& t, const ResultCycle* r, double overlap_s) {
    CycleEval e;
    e.truth_index = t.index;
    e.scan_start_s = t.scan_start_s;
    e.scan_end_s = t.scan_end_s;
    e.truth_edges = t.edges;
    e.truth_size_m = t.size_m;
    if (t.walls_visible) {
        e.walls_visible_known = true;
        e.all_walls_visible =
            std::all_of(t.walls_visible->begin(), t.walls_visible->end(), [](bool v) { return v; });
    }
    for (const TruthCorner& c : t.corners) {
        e.corner_keys.push_back(c.key);
    }
    e.corner_error_m.assign(t.corners.size(), std::nullopt);
    e.result_corner_error_m.assign(t.corners.size(), std::nullopt);
    e.result_corner_sigma_m.assign(t.corners.size(), std::nullopt);
    e.walls_visible_fraction = t.walls_visible_fraction;
    e.walls_visible_longest_m = t.walls_visible_longest_m;
    e.walls_face_m = t.walls_face_m;
    if (r == nullptr) {
        e.reason = "missing: no result overlaps this scan";
        e.valid_reason = e.reason;
        return e;
    }
    // The scan's own corners by their edge pair, never by index (docs/frames.md "Corners"), matched
    // once: its errors, and the answer's when the cycle has no `result`.
    const std::vector<std::optional<double>> measured =
        r->found ? CornerErrors(t.corners, r->corners) : e.corner_error_m;
    EvaluateAnswer(t, *r, measured, e);
    e.matched = true;
    e.seq = r->seq;
    e.overlap_s = overlap_s;
    e.found = r->found;
    e.reason = r->reason;
    e.t2_ms = r->t2_ms;
    // Edge offsets for every reported edge, found cycle or not: a rejected cycle's edges say
    // which wall went wrong; only found cycles feed statistics.
    for (std::size_t s = 0; s < kSides; ++s) {
        const auto mid = EdgeMidpoint(t, s);
        e.edge_votes[s] = r->edge_votes[s];
        e.edge_length_m[s] = r->edge_length_m[s];
        if (!r->edges[s] || !mid) {
            continue;
        }
        e.edge_offset_m[s] = EdgeOffset(t.edges[s], *r->edges[s], *mid);
        e.edge_angle_deg[s] = WrapHalfTurn(r->edges[s]->theta_deg - t.edges[s].theta_deg);
    }
    // The exactly-full-hatch fit, found cycle or not: its own corners and walls.
    if (r->full_hatch) {
        const ResultFullHatch& f = *r->full_hatch;
        e.full_hatch = true;
        e.full_hatch_found = f.found;
        e.full_hatch_used = f.used;
        e.full_hatch_corner_error_m.assign(t.corners.size(), std::nullopt);
        for (std::size_t s = 0; s < kSides; ++s) {
            const ResultFullHatchWall& fw = f.walls[s];
            if (!fw.present) {
                continue;
            }
            e.full_hatch_observed[s] = fw.observed;
            e.full_hatch_inferred[s] = !fw.observed;
            if (const auto mid = EdgeMidpoint(t, s)) {
                e.full_hatch_offset_m[s] = EdgeOffset(t.edges[s], fw.line, *mid);
            }
        }
        if (f.found) {
            e.full_hatch_corner_error_m = CornerErrors(t.corners, f.corners);
        }
    }
    if (!r->found) {
        return e;  // counted in detection only, never in the errors
    }
    e.corner_error_m = measured;
    for (std::size_t s = 0; s < kSides; ++s) {
        if (r->edges[s] && EdgeMidpoint(t, s)) {
            e.found_edges[s] = r->edges[s];
        }
    }
    if (r->size_m) {
        e.found_size_m = r->size_m;
        for (std::size_t a = 0; a < 2; ++a) {
            e.size_error_m[a] = (*r->size_m)[a] - t.size_m[a];
        }
    }
    return e;
}

SizeStats SizeStatsOf(const std::vector<double>& errors) {
    SizeStats s;
    if (errors.empty()) {
        return s;
    }
    s.ash_m = Mean(errors);
    // MSH keeps its sign: the paper's negative MSH says the estimate is smaller (§6.5).
    s.msh_m = *std::max_element(errors.begin(), errors.end(),
                                [](double a, double b) { return std::abs(a) < std::abs(b); });
    s.hstd_m = SampleStd(errors);
    return s;
}

/// §6.3 PSTD over the cycles where the truth edge did not move: cycles (in truth order) are cut
/// into stretches whenever the truth line leaves the stretch's first position by more than the
/// tolerance. Within a stretch each found line's position is read at the first truth cycle's
/// edge midpoint along its normal, so the truth's sub-tolerance creep does not count as scatter
/// of the estimate; the within-stretch deviations are pooled (Σ squared deviations / Σ (n − 1)).
std::optional<double> PooledPstd(const TruthDataset& truth,
                                 std::vector<CycleEval>& ev,
                                 std::size_t side,
                                 const EvalConfig& cfg) {
    double ss = 0.0;
    std::size_t dof = 0;
    std::vector<double> stretch;
    std::vector<std::size_t> members;  // cycle indices of the stretch's values
    auto close = [&] {
        if (stretch.size() >= 2) {
            const double m = Mean(stretch);
            for (std::size_t k = 0; k < stretch.size(); ++k) {
                ss += (stretch[k] - m) * (stretch[k] - m);
                ev[members[k]].stretch_deviation_m[side] = stretch[k] - m;
            }
            dof += stretch.size() - 1;
        }
        stretch.clear();
        members.clear();
    };
    const TruthCycle* ref = nullptr;
    std::optional<std::array<double, 2>> ref_mid;
    for (std::size_t i = 0; i < truth.cycles.size(); ++i) {
        const Line& l = truth.cycles[i].edges[side];
        if (ref == nullptr ||
            std::abs(l.rho_m - ref->edges[side].rho_m) > cfg.stationary_tolerance_m ||
            std::abs(WrapHalfTurn(l.theta_deg - ref->edges[side].theta_deg)) >
                cfg.stationary_tolerance_deg) {
            close();
            ref = &truth.cycles[i];
            ref_mid = EdgeMidpoint(*ref, side);
        }
        if (ev[i].found_edges[side] && ref_mid) {
            const auto pos = EdgeOffset(ref->edges[side], *ev[i].found_edges[side], *ref_mid);
            if (pos) {
                stretch.push_back(*pos);
                members.push_back(i);
            }
        }
    }
    close();
    if (dof == 0) {
        return std::nullopt;
    }
    return std::sqrt(ss / static_cast<double>(dof));
}

constexpr std::size_t kNone = static_cast<std::size_t>(-1);

/// Which result each truth scan keeps: each result goes to the truth scan it overlaps most; a
/// truth scan keeps the result overlapping it most (kNone: none).
void MatchByOverlap(const TruthDataset& truth,
                    const std::vector<ResultCycle>& results,
                    std::vector<std::size_t>& best,
                    std::vector<double>& best_overlap) {
    best.assign(truth.cycles.size(), kNone);
    best_overlap.assign(truth.cycles.size(), 0.0);
    for (std::size_t r = 0; r < results.size(); ++r) {
        double top = 0.0;
        std::size_t target = kNone;
        for (std::size_t t = 0; t < truth.cycles.size(); ++t) {
            const double o = Overlap(results[r].scan_start_s, results[r].scan_end_s,
                                     truth.cycles[t].scan_start_s, truth.cycles[t].scan_end_s);
            if (o > top) {
                top = o;
                target = t;
            }
        }
        if (target != kNone && top > best_overlap[target]) {
            best_overlap[target] = top;
            best[target] = r;
        }
    }
}

/// A live run's truth as one truth cycle per result: the pose in effect at the result's scan
/// midpoint, with that scan's times, so that every result meets its own.
TruthDataset PerResultTruth(const TruthDataset& live, const std::vector<ResultCycle>& results) {
    TruthDataset out;
    out.hatch_cargo_gap_m = live.hatch_cargo_gap_m;
    if (live.cycles.empty()) {
        return out;
    }
    for (std::size_t r = 0; r < results.size(); ++r) {
        const double mid = 0.5 * (results[r].scan_start_s + results[r].scan_end_s);
        std::size_t pose = 0;
        while (pose + 1 < live.cycles.size() && live.cycles[pose + 1].effective_from_s <= mid) {
            ++pose;
        }
        TruthCycle t = live.cycles[pose];
        t.index = r;
        t.scan_start_s = results[r].scan_start_s;
        t.scan_end_s = results[r].scan_end_s;
        out.cycles.push_back(std::move(t));
    }
    return out;
}

}  // namespace

std::optional<double> Percentile(std::vector<double> values, double q) {
    if (values.empty()) {
        return std::nullopt;
    }
    std::sort(values.begin(), values.end());
    const double rank = std::ceil(std::clamp(q, 0.0, 1.0) * static_cast<double>(values.size()));
    const std::size_t k = rank < 1.0 ? 0U : static_cast<std::size_t>(rank) - 1U;
    return values[std::min(k, values.size() - 1U)];
}

Summary Summarise(const std::vector<double>& v, double q) {
    Summary s;
    s.count = v.size();
    if (v.empty()) {
        return s;
    }
    s.mean = Mean(v);
    s.p = Percentile(v, q);
    s.max = *std::max_element(v.begin(), v.end());
    return s;
}

DatasetEval Evaluate(const TruthDataset& given,
                     const std::vector<ResultCycle>& results,
                     const EvalConfig& config,
                     const std::string& name) {
    if (!(config.stationary_tolerance_m >= 0.0) || !(config.stationary_tolerance_deg >= 0.0)) {
        throw std::invalid_argument("EvalConfig: stationary_tolerance_m/_deg must be >= 0");
    }
    const TruthDataset per_result = given.live ? PerResultTruth(given, results) : TruthDataset{};
    const TruthDataset& truth = given.live ? per_result : given;
    std::vector<std::size_t> best;
    std::vector<double> best_overlap;
    if (given.live) {
        best.resize(truth.cycles.size());
        best_overlap.resize(truth.cycles.size());
        for (std::size_t r = 0; r < truth.cycles.size(); ++r) {
            best[r] = r;
            best_overlap[r] = results[r].scan_end_s - results[r].scan_start_s;
        }
    } else {
        MatchByOverlap(truth, results, best, best_overlap);
    }
    DatasetEval d;
    d.name = name;
    d.truth_cycles = truth.cycles.size();
    d.result_cycles = results.size();
    d.hatch_cargo_gap_m = truth.hatch_cargo_gap_m;

    std::vector<bool> used(results.size(), false);
    std::vector<double> corner_errors, t2, fh_corner_errors;
    std::array<std::vector<double>, 2> size_errors;
    for (std::size_t t = 0; t < truth.cycles.size(); ++t) {
        const ResultCycle* r = best[t] == kNone ? nullptr : &results[best[t]];
        if (r != nullptr) {
            used[best[t]] = true;
        }
        CycleEval e = EvaluateCycle(truth.cycles[t], r, best_overlap[t]);
        d.matched += e.matched ? 1U : 0U;
        d.missing += e.matched ? 0U : 1U;
        d.found += e.found ? 1U : 0U;
        for (const auto& c : e.corner_error_m) {
            if (c) {
                corner_errors.push_back(*c);
            }
        }
        for (std::size_t a = 0; a < 2; ++a) {
            if (e.size_error_m[a]) {
                size_errors[a].push_back(*e.size_error_m[a]);
            }
        }
        if (e.t2_ms) {
            t2.push_back(*e.t2_ms);
        }
        if (e.full_hatch) {
            auto& fh = d.full_hatch;
            ++fh.fitted;
            fh.found += e.full_hatch_found ? 1U : 0U;
            fh.used += e.full_hatch_used ? 1U : 0U;
            for (std::size_t s = 0; s < kSides; ++s) {
                fh.observed[s] += e.full_hatch_observed[s] ? 1U : 0U;
                fh.inferred[s] += e.full_hatch_inferred[s] ? 1U : 0U;
                const bool out_of_view =
                    truth.cycles[t].walls_visible && !(*truth.cycles[t].walls_visible)[s];
                const auto& off = e.full_hatch_offset_m[s];
                if (e.full_hatch_observed[s] &&
                    (out_of_view || (off && std::abs(*off) > fh.limit_m))) {
                    ++fh.observed_walls_wrong;
                }
            }
            for (const auto& c : e.full_hatch_corner_error_m) {
                if (c) {
                    fh_corner_errors.push_back(*c);
                    fh.corners_over_limit += *c > fh.limit_m ? 1U : 0U;
                }
            }
        }
        d.cycles.push_back(std::move(e));
    }
    for (std::size_t r = 0; r < results.size(); ++r) {
        if (!used[r]) {
            d.extras.push_back(ExtraResult{results[r].seq, results[r].line, results[r].scan_start_s,
                                           results[r].scan_end_s});
        }
    }
    if (d.truth_cycles > 0) {
        d.detection_rate = static_cast<double>(d.found) / static_cast<double>(d.truth_cycles);
    }
    for (std::size_t a = 0; a < 2; ++a) {
        d.size[a] = SizeStatsOf(size_errors[a]);
    }
    for (std::size_t s = 0; s < kSides; ++s) {
        d.pstd_m[s] = PooledPstd(truth, d.cycles, s, config);
    }
    d.corner_error_m = Summarise(corner_errors, 0.95);
    d.t2_ms = Summarise(t2, 0.99);
    d.full_hatch.corner_error_m = Summarise(fh_corner_errors, 0.95);
    return d;
}

}  // namespace hatch::eval
