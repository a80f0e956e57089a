// PT latency self-calibration (calibrate.hpp). Each trial is one full replay of the
// captures through the same engine as live (replay.hpp) with pt.latency_ms set to the trial
// value; from its cycle objects we read, per cycle, where the edges across the sweep lie.
#include "calibrate.hpp"

#include "hatch/capture/file_reader.hpp"
#include "hatch/result.hpp"
#include "replay.hpp"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <map>
#include <sstream>
#include <stdexcept>

namespace hatch::daemon {

namespace {

/// The polish runs only where the shift between the estimate and the nearest trial across zero
/// is at least this many times steeper than the fit's line: an edge jumping across a cell there.
/// On the rail car (no such jump) chasing the residual moved the estimate 0.1–0.2 ms the wrong
/// way; on ship-latency (x edges jumping within ±1 ms, 3.5–4.5 times the line's slope) it
/// removed a 0.5–0.7 ms error.
constexpr double kPolishSteepness = 2.0;
/// A cycle of one trial is the same scan as a cycle of the first trial when their starts are
/// this close: the segmenter's boundaries move only by the latency difference.
constexpr double kMatchToleranceS = 1.0;

enum class Measure : std::uint8_t { kAlongX, kYaw };

/// What one cycle says across the sweep: one value per edge (nullopt: edge not found).
struct CycleMeasure {
    double start_s = 0.0;
    int direction = 0;
    bool found = false;
    std::array<std::optional<double>, 4> value;
};

struct TrialData {
    CalibrationTrial summary;
    std::vector<CycleMeasure> cycles;
    std::vector<std::optional<std::size_t>> ref_to_trial;  // first trial's index → this trial's
};

std::string Fixed(double v, int digits) {
    std::ostringstream s;
    s.setf(std::ios::fixed);
    s.precision(digits);
    s << v;
    return s.str();
}

std::optional<double> Number(const nlohmann::json& j, const char* key) {
    const auto it = j.find(key);
    if (it == j.end() || !it->is_number()) {
        return std::nullopt;
    }
    return it->get<double>();
}

/// Swipe: a latency error displaces the cloud along P x (the tilt moves the footprint along x:
/// the sign check of docs/frames.md), so the x edges' ρ carry it. Circular: it turns the cloud
/// about P z, so every edge's θ carries it (y edges' θ less 90°).
CycleMeasure MeasureCycle(const nlohmann::json& c, Measure measure) {
    CycleMeasure m;
    const nlohmann::json& scan = c.value("scan", nlohmann::json::object());
    m.start_s = scan.value("start", 0.0);
    m.direction = scan.value("direction", 0);
    m.found = c.value("found", false);
    // A scan the loss policy did not evaluate is no evidence (older cycle objects, without
    // "loss", say it with "complete").
    const nlohmann::json& loss = c.value("loss", nlohmann::json::object());
    if (!loss.value("evaluated", scan.value("complete", true))) {
        return m;
    }
    const nlohmann::json& edges = c.value("edges", nlohmann::json::object());
    for (std::size_t e = 0; e < kSideNames.size(); ++e) {
        const auto it = edges.find(SideName(static_cast<Side>(e)));
        if (it == edges.end() || !it->is_object()) {
            continue;
        }
        if (measure == Measure::kAlongX) {
            if (e < 2) {
                m.value[e] = Number(*it, "rho_m");
            }
        } else if (const auto theta = Number(*it, "theta_deg")) {
            m.value[e] = e < 2 ? *theta : *theta - 90.0;
        }
    }
    return m;
}

/// Forward minus backward, averaged over the edges both cycles have.
std::optional<double> PairShift(const CycleMeasure& a, const CycleMeasure& b) {
    if (a.direction * b.direction >= 0) {
        return std::nullopt;
    }
    const CycleMeasure& fwd = a.direction > 0 ? a : b;
    const CycleMeasure& bwd = a.direction > 0 ? b : a;
    double sum = 0.0;
    int n = 0;
    for (std::size_t e = 0; e < fwd.value.size(); ++e) {
        if (fwd.value[e] && bwd.value[e]) {
            sum += *fwd.value[e] - *bwd.value[e];
            ++n;
        }
    }
    if (n == 0) {
        return std::nullopt;
    }
    return sum / n;
}

struct LineFit {
    bool ok = false;
    double a = 0.0, b = 0.0;  // y = a + b·x
    double x_mean = 0.0, sxx = 0.0, residual_var = 0.0;
    std::size_t n = 0;
};

LineFit FitLine(const std::vector<std::pair<double, double>>& xy) {
    LineFit f;
    f.n = xy.size();
    if (xy.size() < 2) {
        return f;
    }
    double sx = 0.0, sy = 0.0;
    for (const auto& [x, y] : xy) {
        sx += x;
        sy += y;
    }
    const double n = static_cast<double>(xy.size());
    f.x_mean = sx / n;
    const double y_mean = sy / n;
    double sxy = 0.0;
    for (const auto& [x, y] : xy) {
        f.sxx += (x - f.x_mean) * (x - f.x_mean);
        sxy += (x - f.x_mean) * (y - y_mean);
    }
    if (!(f.sxx > 0.0)) {
        return f;
    }
    f.b = sxy / f.sxx;
    f.a = y_mean - f.b * f.x_mean;
    if (xy.size() > 2) {
        double ss = 0.0;
        for (const auto& [x, y] : xy) {
            const double r = y - (f.a + f.b * x);
            ss += r * r;
        }
        f.residual_var = ss / (n - 2.0);
    }
    f.ok = std::isfinite(f.a) && std::isfinite(f.b) && f.b != 0.0;
    return f;
}

double Median(std::vector<double> v) {
    std::sort(v.begin(), v.end());
    const std::size_t n = v.size();
    return n % 2 == 1 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

/// The q-quantile of sorted values, linearly interpolated between ranks.
double Quantile(const std::vector<double>& sorted, double q) {
    const double at = q * static_cast<double>(sorted.size() - 1);
    const auto lo = static_cast<std::size_t>(std::floor(at));
    const std::size_t hi = std::min(lo + 1, sorted.size() - 1);
    return sorted[lo] + (at - static_cast<double>(lo)) * (sorted[hi] - sorted[lo]);
}

/// One pass over the captures for their PT read exchanges alone (the trials' replays give
/// cycle objects only): the PT read its angle somewhere between the request and the response,
/// and hatchd's stamp is their midpoint, so the round trip bounds how far apart they can be.
CalibrationRoundTrip MeasureRoundTrips(const DaemonConfig& config,
                                       const std::vector<std::string>& files) {
    std::vector<double> rtt_ms;
    capture::CaptureSinks sinks;
    sinks.on_modbus = [&](const capture::ModbusExchange& x) {
        // FC16 writes are commands, not samples; an exception carries no angle.
        if ((x.function_code == 3 || x.function_code == 4) && !x.IsException() &&
            x.response_time_ns >= x.request_time_ns) {
            rtt_ms.push_back(static_cast<double>(x.response_time_ns - x.request_time_ns) * 1e-6);
        }
    };
    for (const std::string& path : files) {
        capture::CaptureReplayer replayer(CaptureConfigFrom(config), sinks);
        capture::CaptureFileReader reader = capture::CaptureFileReader::Open(path);
        (void)replayer.Run(reader);
    }
    CalibrationRoundTrip r;
    r.exchanges = rtt_ms.size();
    if (rtt_ms.empty()) {
        return r;
    }
    std::sort(rtt_ms.begin(), rtt_ms.end());
    double sum = 0.0;
    for (double v : rtt_ms) {
        sum += v;
    }
    r.mean_ms = sum / static_cast<double>(rtt_ms.size());
    r.median_ms = Quantile(rtt_ms, 0.5);
    r.p05_ms = Quantile(rtt_ms, 0.05);
    r.p95_ms = Quantile(rtt_ms, 0.95);
    r.min_ms = rtt_ms.front();
    r.max_ms = rtt_ms.back();
    return r;
}

class Calibrator {
  public:
    Calibrator(const DaemonConfig& config,
               const std::vector<std::string>& files,
               const CalibrateOptions& options)
        : config_(config), files_(files), options_(options) {
        measure_ = config.scan.mode == ScanMode::kCircular ? Measure::kYaw : Measure::kAlongX;
    }

    CalibrationResult Run() {
        CalibrationResult r;
        Estimate(r);
        for (double l : order_) {
            r.trials.push_back(trials_.at(std::llround(l * 1e3)).summary);
        }
        r.pairs = pairs_;
        r.m8_clock_offset_ms = m8_offset_ms_;
        return r;
    }

  private:
    void Estimate(CalibrationResult& r);
    void Report(const CalibrationTrial& t) const {
        if (options_.progress) {
            options_.progress("trial latency " + Fixed(t.latency_ms, 2) +
                              " ms: " + std::to_string(t.cycles) + " cycles (" +
                              std::to_string(t.cycles_found) + " found), " +
                              std::to_string(t.pairs) + " pairs, shift " + Fixed(t.mean_shift, 4) +
                              " ± " + Fixed(t.sd_shift, 4));
        }
    }
    double Clamp(double l_ms) const {
        return std::clamp(l_ms, options_.min_latency_ms, options_.max_latency_ms);
    }
    const TrialData& Trial(double latency_ms);
    std::optional<double> PairShiftIn(const TrialData& t, const CalibrationPair& p) const;
    /// Mean and scatter of the measurable pairs' shifts in trial t (only `use` pairs).
    std::pair<std::size_t, std::pair<double, double>> Pooled(const TrialData& t,
                                                             const std::vector<bool>& use) const;
    /// The mean of the two groups' mean shifts (forward first, backward first) in trial t: a
    /// steady drift cancels in it as in the estimate; the plain mean when one group is empty.
    std::optional<double> Balanced(const TrialData& t, const std::vector<bool>& use) const;

    const DaemonConfig& config_;
    const std::vector<std::string>& files_;
    const CalibrateOptions& options_;
    Measure measure_ = Measure::kAlongX;
    std::map<long long, TrialData> trials_;  // by latency in µs
    std::vector<double> order_;              // latencies in the order they were run
    std::vector<CalibrationPair> pairs_;
    const TrialData* reference_ = nullptr;
    std::optional<double> m8_offset_ms_;
};

const TrialData& Calibrator::Trial(double latency_ms) {
    const long long key = std::llround(latency_ms * 1e3);
    if (const auto it = trials_.find(key); it != trials_.end()) {
        return it->second;
    }
    DaemonConfig c = config_;
    c.pt.track.latency_ns = static_cast<int64_t>(std::llround(latency_ms * 1e6));
    TrialData t;
    t.summary.latency_ms = latency_ms;
    const ReplayReport report = Replay(c, files_, {}, [&](const nlohmann::json& j) {
        t.cycles.push_back(MeasureCycle(j, measure_));
        ++t.summary.cycles;
        t.summary.cycles_found += t.cycles.back().found ? 1U : 0U;
    });
    if (report.engine.clock.samples > 0) {
        m8_offset_ms_ = report.engine.clock.offset_ns * 1e-6;  // the same in every trial
    }
    // Which of this trial's cycles is which of the first trial's (the same scan, same way).
    if (reference_ != nullptr) {
        t.ref_to_trial.assign(reference_->cycles.size(), std::nullopt);
        std::size_t j = 0;
        for (std::size_t i = 0; i < reference_->cycles.size(); ++i) {
            const CycleMeasure& r = reference_->cycles[i];
            while (j < t.cycles.size() && t.cycles[j].start_s < r.start_s - kMatchToleranceS) {
                ++j;
            }
            if (j < t.cycles.size() &&
                std::abs(t.cycles[j].start_s - r.start_s) <= kMatchToleranceS &&
                t.cycles[j].direction == r.direction) {
                t.ref_to_trial[i] = j;
            }
        }
    } else {
        for (std::size_t i = 0; i < t.cycles.size(); ++i) {
            t.ref_to_trial.emplace_back(i);
        }
    }
    order_.push_back(latency_ms);
    auto [it, inserted] = trials_.emplace(key, std::move(t));
    (void)inserted;
    if (reference_ != nullptr) {
        const std::vector<bool> all(pairs_.size(), true);
        const auto [n, ms] = Pooled(it->second, all);
        it->second.summary.pairs = n;
        it->second.summary.mean_shift = ms.first;
        it->second.summary.sd_shift = ms.second;
        Report(it->second.summary);
    }
    return it->second;
}

std::optional<double> Calibrator::PairShiftIn(const TrialData& t, const CalibrationPair& p) const {
    if (p.first >= t.ref_to_trial.size() || p.second >= t.ref_to_trial.size()) {
        return std::nullopt;
    }
    const auto i = t.ref_to_trial[p.first];
    const auto j = t.ref_to_trial[p.second];
    if (!i || !j) {
        return std::nullopt;
    }
    return PairShift(t.cycles[*i], t.cycles[*j]);
}

std::pair<std::size_t, std::pair<double, double>> Calibrator::Pooled(
    const TrialData& t, const std::vector<bool>& use) const {
    std::vector<double> v;
    for (std::size_t k = 0; k < pairs_.size(); ++k) {
        if (use[k]) {
            if (const auto d = PairShiftIn(t, pairs_[k])) {
                v.push_back(*d);
            }
        }
    }
    if (v.empty()) {
        return {0, {0.0, 0.0}};
    }
    double mean = 0.0;
    for (double d : v) {
        mean += d;
    }
    mean /= static_cast<double>(v.size());
    double ss = 0.0;
    for (double d : v) {
        ss += (d - mean) * (d - mean);
    }
    const double sd = v.size() > 1 ? std::sqrt(ss / static_cast<double>(v.size() - 1)) : 0.0;
    return {v.size(), {mean, sd}};
}

void Calibrator::Estimate(CalibrationResult& r) {
    r.measure = measure_ == Measure::kAlongX ? "x_m" : "yaw_deg";
    r.unit = measure_ == Measure::kAlongX ? "m" : "deg";
    const double l0 = Clamp(options_.start_latency_ms.value_or(
        static_cast<double>(config_.pt.track.latency_ns) * 1e-6));
    r.start_latency_ms = l0;

    // 1. The capture at the start latency: which cycles pair up.
    const TrialData& first = Trial(l0);
    reference_ = &first;
    r.cycles = first.cycles.size();
    for (const CycleMeasure& c : first.cycles) {
        r.forward_cycles += c.direction > 0 ? 1U : 0U;
        r.backward_cycles += c.direction < 0 ? 1U : 0U;
    }
    for (std::size_t i = 0; i + 1 < first.cycles.size(); ++i) {
        if (const auto d = PairShift(first.cycles[i], first.cycles[i + 1])) {
            CalibrationPair p;
            p.first = i;
            p.second = i + 1;
            p.shift_at_start = *d;
            p.forward_first = first.cycles[i].direction > 0;
            pairs_.push_back(p);
        }
    }
    if (pairs_.empty()) {
        std::ostringstream why;
        if (r.forward_cycles == 0 || r.backward_cycles == 0) {
            why << "needs sweeps in both directions: " << r.cycles << " cycles, "
                << r.forward_cycles << " forward and " << r.backward_cycles << " backward";
        } else {
            why << "needs adjacent forward and backward cycles whose edges across the sweep were "
                   "found: none among "
                << r.cycles << " cycles";
        }
        r.reason = why.str();
        return;
    }
    const std::vector<bool> all(pairs_.size(), true);
    const auto [n0, ms0] = Pooled(first, all);
    r.shift_at_start = ms0.first;
    {
        // The first trial's summary was written before the pairs existed.
        TrialData& t = trials_.begin()->second;
        t.summary.pairs = n0;
        t.summary.mean_shift = ms0.first;
        t.summary.sd_shift = ms0.second;
        Report(t.summary);
    }

    // 2. A probe trial gives the slope, and the slope the first guess (secant).
    double l1 = l0 + options_.probe_step_ms;
    if (l1 > options_.max_latency_ms) {
        l1 = l0 - options_.probe_step_ms;
    }
    l1 = Clamp(l1);
    const TrialData& probe = Trial(l1);
    double num = 0.0;
    std::size_t common = 0;
    for (const CalibrationPair& p : pairs_) {
        const auto a = PairShiftIn(first, p);
        const auto b = PairShiftIn(probe, p);
        if (a && b) {
            num += *b - *a;
            ++common;
        }
    }
    const double probe_slope =
        common > 0 && l1 != l0 ? num / static_cast<double>(common) / (l1 - l0) : 0.0;
    if (common == 0) {
        // Which scans the loss policy evaluates can depend on the latency (a hole at a sweep's
        // end is judged against the shifted PT track), so a pair of one trial may be missing
        // from the other.
        r.reason = "no pair was measured at both trial latencies " + Fixed(l0, 1) + " and " +
                   Fixed(l1, 1) + " ms (" + std::to_string(probe.summary.cycles_found) + " of " +
                   std::to_string(probe.summary.cycles) +
                   " cycles found at the second; see their loss.evaluated)";
        return;
    }
    if (!(std::abs(probe_slope) > 0.0) || !std::isfinite(probe_slope)) {
        r.reason = "the edges across the sweep did not move between trial latencies " +
                   Fixed(l0, 1) + " and " + Fixed(l1, 1) + " ms (" + std::to_string(common) +
                   " pairs measured in both)";
        return;
    }
    double guess = Clamp(l0 - ms0.first / probe_slope);

    // 3. Fine trials around the guess; the pooled fit's crossing recentres them if it fell
    // outside their window.
    std::vector<double> window;
    LineFit pooled;
    for (int round = 0; round <= options_.max_recentres; ++round) {
        window.clear();
        for (int k = -options_.fine_steps; k <= options_.fine_steps; ++k) {
            const double l = Clamp(guess + k * options_.fine_step_ms);
            if (window.empty() || std::abs(l - window.back()) > 1e-6) {
                window.push_back(l);
            }
        }
        std::vector<std::pair<double, double>> xy;
        for (double l : window) {
            const TrialData& t = Trial(l);
            if (t.summary.pairs > 0) {
                xy.emplace_back(l, t.summary.mean_shift);
            }
        }
        pooled = FitLine(xy);
        if (!pooled.ok) {
            break;
        }
        const double crossing = Clamp(-pooled.a / pooled.b);
        const double half_width = options_.fine_steps * options_.fine_step_ms;
        if (std::abs(crossing - guess) <= half_width || round == options_.max_recentres) {
            break;
        }
        guess = crossing;
    }
    if (!pooled.ok) {
        r.reason = "no usable fit over the fine trials around " + Fixed(guess, 1) + " ms";
        return;
    }

    // 4. Each pair's own crossing over the window; the scatter of those is the uncertainty.
    std::vector<double> crossings;
    for (CalibrationPair& p : pairs_) {
        std::vector<std::pair<double, double>> xy;
        for (double l : window) {
            if (const auto d = PairShiftIn(Trial(l), p)) {
                xy.emplace_back(l, *d);
            }
        }
        const LineFit f = FitLine(xy);
        // A pair whose slope disagrees with the pooled one measured noise, not latency.
        if (f.ok && f.b * pooled.b > 0.0 && std::abs(f.b) > 0.25 * std::abs(pooled.b)) {
            p.latency_ms = -f.a / f.b;
            p.fitted = true;
            crossings.push_back(p.latency_ms);
        }
    }
    // Pairs whose forward scan came first and those whose backward scan came first are two
    // groups: a hatch moving by v per cycle along the sweep adds +v to one and −v to the other
    // (paper §6.4: hatches do move between cycles). Outliers are judged within their group.
    std::vector<bool> keep(pairs_.size(), false);
    std::vector<double> kept;
    if (!crossings.empty()) {
        std::array<std::vector<double>, 2> groups;
        for (const CalibrationPair& p : pairs_) {
            if (p.fitted) {
                groups[p.forward_first ? 1 : 0].push_back(p.latency_ms);
            }
        }
        std::array<double, 2> med{};
        for (std::size_t g = 0; g < 2; ++g) {
            med[g] = groups[g].empty() ? 0.0 : Median(groups[g]);
        }
        std::vector<double> dev;
        for (const CalibrationPair& p : pairs_) {
            if (p.fitted) {
                dev.push_back(std::abs(p.latency_ms - med[p.forward_first ? 1 : 0]));
            }
        }
        // The floor keeps pairs that agree to within the staircase's step when the MAD is 0.
        const double robust_sigma = std::max(1.4826 * Median(dev), 0.25 * options_.fine_step_ms);
        for (std::size_t k = 0; k < pairs_.size(); ++k) {
            CalibrationPair& p = pairs_[k];
            if (!p.fitted) {
                continue;
            }
            if (std::abs(p.latency_ms - med[p.forward_first ? 1 : 0]) >
                options_.outlier_gate * robust_sigma) {
                p.rejected = true;
                ++r.pairs_rejected;
            } else {
                keep[k] = true;
                kept.push_back(p.latency_ms);
            }
        }
    }

    // Pooled fit again over the kept pairs only: the slope, and the fit's share of σ.
    {
        std::vector<std::pair<double, double>> xy;
        for (double l : window) {
            const auto [n, ms] = Pooled(Trial(l), kept.empty() ? all : keep);
            if (n > 0) {
                xy.emplace_back(l, ms.first);
            }
        }
        const LineFit f = FitLine(xy);
        if (f.ok) {
            pooled = f;
        }
    }
    const double pooled_crossing = -pooled.a / pooled.b;
    r.slope_per_ms = pooled.b;
    r.pairs_used = kept.size();
    if (kept.empty()) {
        r.latency_ms = pooled_crossing;
    } else {
        std::array<double, 2> sum{}, n{};
        bool overlapping = false;  // pairs (k−1, k) and (k, k+1) share cycle k
        for (std::size_t k = 0; k < pairs_.size(); ++k) {
            if (keep[k]) {
                const std::size_t g = pairs_[k].forward_first ? 1 : 0;
                sum[g] += pairs_[k].latency_ms;
                n[g] += 1.0;
                overlapping = overlapping ||
                              (k > 0 && keep[k - 1] && pairs_[k - 1].second == pairs_[k].first);
            }
        }
        const double count = n[0] + n[1];
        // For independent per-cycle noise, overlapping pairs make the mean's variance twice
        // that of independent ones.
        const double overlap = overlapping ? 2.0 : 1.0;
        double ss = 0.0;
        if (n[0] > 0.0 && n[1] > 0.0) {
            // The mean of the two group means: a steady drift cancels exactly (with alternating
            // pairs this is the average of the triples (k−1, k, k+1)).
            const std::array<double, 2> mean = {sum[0] / n[0], sum[1] / n[1]};
            r.latency_ms = 0.5 * (mean[0] + mean[1]);
            r.alternation_ms = 0.5 * (mean[1] - mean[0]);
            for (std::size_t k = 0; k < pairs_.size(); ++k) {
                if (keep[k]) {
                    const double d = pairs_[k].latency_ms - mean[pairs_[k].forward_first ? 1 : 0];
                    ss += d * d;
                }
            }
            if (count > 2.0) {
                r.sigma_scatter_ms =
                    std::sqrt(ss / (count - 2.0) * overlap * 0.25 * (1.0 / n[0] + 1.0 / n[1]));
            } else {
                // One pair each way: drift and noise cannot be told apart; take the difference
                // as noise (the larger σ).
                r.sigma_scatter_ms = std::abs(r.alternation_ms) * std::sqrt(overlap);
            }
        } else {
            r.latency_ms = (sum[0] + sum[1]) / count;
            for (double c : kept) {
                ss += (c - r.latency_ms) * (c - r.latency_ms);
            }
            if (count > 1.0) {
                r.sigma_scatter_ms = std::sqrt(ss / (count - 1.0) * overlap / count);
            }
        }
    }
    // The staircase left over by the cell-size quantisation shows in the pooled fit's residuals.
    const double m = static_cast<double>(pooled.n);
    r.sigma_fit_ms = std::sqrt(pooled.residual_var / (pooled.b * pooled.b) *
                               (1.0 / m + (pooled_crossing - pooled.x_mean) *
                                              (pooled_crossing - pooled.x_mean) / pooled.sxx));
    r.sigma_ms = std::hypot(r.sigma_scatter_ms, r.sigma_fit_ms);
    r.ok = std::isfinite(r.latency_ms) && std::isfinite(r.sigma_ms);
    if (!r.ok) {
        r.reason = "the fit gave no finite estimate";
        return;
    }
    if (r.latency_ms < options_.min_latency_ms || r.latency_ms > options_.max_latency_ms) {
        r.ok = false;
        r.reason = "the estimate " + Fixed(r.latency_ms, 1) + " ms lies outside [" +
                   Fixed(options_.min_latency_ms, 1) + ", " + Fixed(options_.max_latency_ms, 1) +
                   "] ms";
        return;
    }

    // 5. The residual at the estimate: replayed, or from the fit. The edges are quantised to
    // the cell, so the shift is a staircase in L that the fit's line only averages: where the
    // walls sit near a cell boundary it jumps across zero within a millisecond or two, and a
    // window not centred on that jump puts the line's crossing off it (0.5–0.7 ms on
    // ship-latency, docs/beyond-paper.md). The shift is zero at the right latency whatever its
    // shape, so a verification residual beyond the pairs' scatter is polished away: a secant
    // step towards the nearest trial on the other side of zero, a few times.
    if (options_.verify) {
        const std::vector<bool>& use = kept.empty() ? all : keep;
        double estimate = r.latency_ms;
        for (int step = 0;; ++step) {
            const TrialData& here = Trial(estimate);
            const std::optional<double> at = Balanced(here, use);
            // A residual within the pairs' own scatter is noise: chasing it would only trade
            // the fit's averaging for one trial's noise (two standard errors; one pair has no
            // scatter to judge by, and its residual is all there is).
            const auto [n, ms] = Pooled(here, use);
            const double noise = n > 1 ? 2.0 * ms.second / std::sqrt(static_cast<double>(n)) : 0.0;
            if (!at || step == options_.polish_steps || std::abs(*at) <= noise) {
                break;
            }
            std::optional<std::pair<double, double>> other;  // (latency, shift) across zero
            for (const double l : order_) {
                if (const auto d = Balanced(Trial(l), use);
                    d && (*d > 0.0) != (*at > 0.0) && *d != 0.0 &&
                    (!other || std::abs(l - estimate) < std::abs(other->first - estimate))) {
                    other.emplace(l, *d);
                }
            }
            if (!other) {
                break;
            }
            // Where the staircase is as smooth as the line near the crossing, the line's
            // average over the window is the better estimate; the polish is for a jump.
            const double local_slope = (other->second - *at) / (other->first - estimate);
            if (step == 0 && std::abs(local_slope) < kPolishSteepness * std::abs(pooled.b)) {
                break;
            }
            const double next =
                Clamp(estimate - *at * (other->first - estimate) / (other->second - *at));
            if (std::abs(next - estimate) < options_.polish_tolerance_ms) {
                break;
            }
            r.polish_ms += next - estimate;
            estimate = next;
        }
        r.latency_ms = estimate;
        const TrialData& v = Trial(r.latency_ms);
        const auto [n, ms] = Pooled(v, use);
        r.residual_pairs = n;
        r.residual_shift = ms.first;
        r.residual_sd = ms.second;
        r.cycles_found_at_estimate = v.summary.cycles_found;
    } else {
        r.residual_shift = pooled.a + pooled.b * r.latency_ms;
    }
}

std::optional<double> Calibrator::Balanced(const TrialData& t, const std::vector<bool>& use) const {
    std::array<double, 2> sum{}, n{};
    for (std::size_t k = 0; k < pairs_.size(); ++k) {
        if (use[k]) {
            if (const auto d = PairShiftIn(t, pairs_[k])) {
                const std::size_t g = pairs_[k].forward_first ? 1 : 0;
                sum[g] += *d;
                n[g] += 1.0;
            }
        }
    }
    if (n[0] > 0.0 && n[1] > 0.0) {
        return 0.5 * (sum[0] / n[0] + sum[1] / n[1]);
    }
    if (n[0] + n[1] > 0.0) {
        return (sum[0] + sum[1]) / (n[0] + n[1]);
    }
    return std::nullopt;
}

}  // namespace

void CalibrateOptions::Validate() const {
    auto bad = [](const char* field, const std::string& why) {
        throw std::invalid_argument(std::string("calibrate.") + field + ": " + why);
    };
    if (!(min_latency_ms >= 0.0) || !std::isfinite(min_latency_ms)) {
        bad("min_latency_ms", "must be >= 0");
    }
    if (!(max_latency_ms > min_latency_ms) || !std::isfinite(max_latency_ms)) {
        bad("max_latency_ms", "must be finite and above min_latency_ms");
    }
    if (start_latency_ms && !std::isfinite(*start_latency_ms)) {
        bad("start_latency_ms", "must be finite");
    }
    if (!(probe_step_ms > 0.0) || !std::isfinite(probe_step_ms) ||
        probe_step_ms > max_latency_ms - min_latency_ms) {
        bad("probe_step_ms", "must be > 0 and fit within [min_latency_ms, max_latency_ms]");
    }
    if (!(fine_step_ms > 0.0) || !std::isfinite(fine_step_ms)) {
        bad("fine_step_ms", "must be > 0");
    }
    if (fine_steps < 1 || fine_steps > 20) {
        bad("fine_steps", "must be in [1, 20] (at least three fine trials)");
    }
    if (polish_steps < 0 || polish_steps > 10) {
        bad("polish_steps", "must be in [0, 10]");
    }
    if (!(polish_tolerance_ms > 0.0) || !std::isfinite(polish_tolerance_ms)) {
        bad("polish_tolerance_ms", "must be > 0");
    }
    if (max_recentres < 0 || max_recentres > 10) {
        bad("max_recentres", "must be in [0, 10]");
    }
    if (!(outlier_gate > 0.0)) {
        bad("outlier_gate", "must be > 0");
    }
}

CalibrationResult CalibrateLatency(const DaemonConfig& config,
                                   const std::vector<std::string>& files,
                                   const CalibrateOptions& options) {
    options.Validate();
    const auto t0 = std::chrono::steady_clock::now();
    Calibrator calibrator(config, files, options);
    CalibrationResult r = calibrator.Run();
    r.round_trip = MeasureRoundTrips(config, files);
    // The estimate holds for hatchd's midpoint stamps whatever the sample point; the PT's own
    // latency is the estimate shifted by up to half the round trip, the sign unknown: a uniform
    // ±h adds h/√3 to σ. The mean round trip, not the median: the estimate averages the
    // samples' offsets, and a fixed sample point offsets each by its own half round trip.
    const double h = 0.5 * r.round_trip.mean_ms;
    r.sample_point_half_range_ms = h;
    r.latency_if_read_at_request_ms = r.latency_ms - h;
    r.latency_if_read_at_reply_ms = r.latency_ms + h;
    r.datasheet_low_ms = r.latency_ms - h - 2.0 * r.sigma_ms;
    r.datasheet_high_ms = r.latency_ms + h + 2.0 * r.sigma_ms;
    r.datasheet_sigma_ms = std::hypot(r.sigma_ms, h / std::sqrt(3.0));
    r.elapsed_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    return r;
}

nlohmann::json CalibrationToJson(const CalibrationResult& r) {
    nlohmann::json trials = nlohmann::json::array();
    for (const CalibrationTrial& t : r.trials) {
        trials.push_back({{"latency_ms", t.latency_ms},
                          {"cycles", t.cycles},
                          {"cycles_found", t.cycles_found},
                          {"pairs", t.pairs},
                          {"mean_shift", t.mean_shift},
                          {"sd_shift", t.sd_shift}});
    }
    nlohmann::json pairs = nlohmann::json::array();
    for (const CalibrationPair& p : r.pairs) {
        nlohmann::json j = {{"cycles", {p.first, p.second}},
                            {"forward_first", p.forward_first},
                            {"shift_at_start", p.shift_at_start},
                            {"rejected", p.rejected}};
        j["latency_ms"] = p.fitted ? nlohmann::json(p.latency_ms) : nlohmann::json(nullptr);
        pairs.push_back(j);
    }
    nlohmann::json j = {{"type", "calibration"},
                        {"ok", r.ok},
                        {"start_latency_ms", r.start_latency_ms},
                        {"measure", r.measure},
                        {"unit", r.unit},
                        {"cycles", r.cycles},
                        {"forward_cycles", r.forward_cycles},
                        {"backward_cycles", r.backward_cycles},
                        {"pairs_used", r.pairs_used},
                        {"pairs_rejected", r.pairs_rejected},
                        {"shift_at_start", r.shift_at_start},
                        {"round_trip_ms",
                         {{"exchanges", r.round_trip.exchanges},
                          {"mean", r.round_trip.mean_ms},
                          {"median", r.round_trip.median_ms},
                          {"p05", r.round_trip.p05_ms},
                          {"p95", r.round_trip.p95_ms},
                          {"min", r.round_trip.min_ms},
                          {"max", r.round_trip.max_ms}}},
                        {"trials", trials},
                        {"pairs", pairs},
                        {"elapsed_s", r.elapsed_s}};
    if (r.ok) {
        j["latency_ms"] = r.latency_ms;
        // docs/frames.md "Time": the stamps the estimate applies to.
        j["latency_reference"] = "exchange_midpoint";
        j["sigma_ms"] = r.sigma_ms;
        j["sample_point_half_range_ms"] = r.sample_point_half_range_ms;
        j["latency_if_read_at_request_ms"] = r.latency_if_read_at_request_ms;
        j["latency_if_read_at_reply_ms"] = r.latency_if_read_at_reply_ms;
        j["datasheet_interval_ms"] = {r.datasheet_low_ms, r.datasheet_high_ms};
        j["datasheet_sigma_ms"] = r.datasheet_sigma_ms;
        j["m8_clock_offset_ms"] =
            r.m8_clock_offset_ms ? nlohmann::json(*r.m8_clock_offset_ms) : nlohmann::json(nullptr);
        j["sigma_scatter_ms"] = r.sigma_scatter_ms;
        j["sigma_fit_ms"] = r.sigma_fit_ms;
        j["alternation_ms"] = r.alternation_ms;
        j["polish_ms"] = r.polish_ms;
        j["slope_per_ms"] = r.slope_per_ms;
        j["residual_shift"] = r.residual_shift;
        j["residual_sd"] = r.residual_sd;
        j["residual_pairs"] = r.residual_pairs;
        j["cycles_found_at_estimate"] = r.cycles_found_at_estimate;
    } else {
        j["latency_ms"] = nullptr;
        j["reason"] = r.reason;
    }
    return j;
}

int RunCalibrateCommand(const std::string& config_path,
                        const std::vector<std::string>& files,
                        const CalibrateOptions& options) {
    const DaemonConfig config = LoadConfig(config_path);
    CalibrateOptions o = options;
    if (!o.progress) {
        o.progress = [](const std::string& line) {
            std::fprintf(stderr, "calibrate: %s\n", line.c_str());
        };
    }
    const CalibrationResult r = CalibrateLatency(config, files, o);
    if (r.ok) {
        std::fprintf(stderr,
                     "calibrate: PT latency %.1f ± %.1f ms relative to the midpoint of each PT "
                     "request and response, hatchd's sample time (started from %.1f ms; %zu "
                     "pairs used, %zu rejected; %zu cycles: %zu forward, %zu backward)\n",
                     r.latency_ms, r.sigma_ms, r.start_latency_ms, r.pairs_used, r.pairs_rejected,
                     r.cycles, r.forward_cycles, r.backward_cycles);
        std::fprintf(stderr,
                     "calibrate: PT round trip (response − request) median %.2f ms, mean %.2f ms, "
                     "5–95 %% %.2f–%.2f ms over %zu exchanges: a latency defined at the PT's own "
                     "read is %.1f ms if it reads as the request arrives, %.1f ms if as it "
                     "replies; datasheet-comparable %.1f–%.1f ms (± half the round trip ± 2σ)\n",
                     r.round_trip.median_ms, r.round_trip.mean_ms, r.round_trip.p05_ms,
                     r.round_trip.p95_ms, r.round_trip.exchanges, r.latency_if_read_at_request_ms,
                     r.latency_if_read_at_reply_ms, r.datasheet_low_ms, r.datasheet_high_ms);
        if (r.m8_clock_offset_ms && std::abs(*r.m8_clock_offset_ms) < 1000.0) {
            // Only a GPS-timed M8 and a synchronised capturing host make this a delay.
            std::fprintf(stderr,
                         "calibrate: the M8's packets arrived %.2f ms after their stamps (at the "
                         "fastest): with a GPS-timed M8 and a synchronised host that delay is in "
                         "the estimate too, and a datasheet latency is that much above it\n",
                         *r.m8_clock_offset_ms);
        }
        std::fprintf(stderr,
                     "calibrate: forward-minus-backward %s: %.4f %s at %.1f ms, %.4f ± %.4f %s at "
                     "the estimate (slope %.5f %s/ms); %.1f s\n",
                     r.measure.c_str(), r.shift_at_start, r.unit.c_str(), r.start_latency_ms,
                     r.residual_shift, r.residual_sd, r.unit.c_str(), r.slope_per_ms,
                     r.unit.c_str(), r.elapsed_s);
        std::fprintf(stderr, "calibrate: set pt.latency_ms: %.1f\n", r.latency_ms);
    } else {
        std::fprintf(stderr, "calibrate: no estimate: %s\n", r.reason.c_str());
    }
    std::printf("%s\n", CalibrationToJson(r).dump().c_str());
    std::fflush(stdout);
    return r.ok ? 0 : 2;
}

}  // namespace hatch::daemon
