// PT latency self-calibration (paper §6.5 names PT
// latency among the causes of its size errors). A wrong latency L makes the angle track lag (or
// lead) the true pose by ΔL, so every point of a scan is displaced along the sweep by about
// ω·ΔL·lever: one way on a forward sweep, the other way on a backward one. Replaying a capture
// whose sweeps alternate with a few trial latencies and watching the forward-minus-backward
// difference of the edges across the sweep gives a nearly linear function of L whose zero
// crossing is the latency.
//
// What the estimate is relative to: hatchd stamps a PT sample at the midpoint of its Modbus
// request and response (docs/frames.md "Time"), and the estimate is the latency that, applied to
// those stamps, puts the walls right: the value pt.latency_ms needs. A PT that reads its angle
// as the request arrives, or as it sends the reply, has its own (datasheet) latency half a round
// trip below or above that; the round trips seen in the captures bound the difference.
#pragma once

#include "config.hpp"

#include <nlohmann/json.hpp>

#include <cstddef>
#include <functional>
#include <optional>
#include <string>
#include <vector>

namespace hatch::daemon {

struct CalibrateOptions {
    /// The first trial; unset: the config's pt.latency_ms.
    std::optional<double> start_latency_ms;
    /// The second trial is this far from the first: it gives the slope for the first guess.
    double probe_step_ms = 40.0;
    /// Around the guess, trials at guess + k·fine_step_ms for k = −fine_steps..fine_steps: the
    /// zero crossing is fitted on these (the edges are quantised to the cell size, so the
    /// difference is a fine staircase in L; several trials average it out).
    double fine_step_ms = 4.0;
    int fine_steps = 2;
    /// Trials stay within these bounds (the track takes no negative latency).
    double min_latency_ms = 0.0;
    double max_latency_ms = 1000.0;
    /// When the fitted crossing lies further than this from the guess the fine trials were
    /// centred on, they are run once more around the crossing.
    int max_recentres = 2;
    /// Pairs whose own crossing is further than this many robust σ (1.4826·MAD) from the median
    /// are left out and counted: a hatch that stepped between the two cycles of a pair.
    double outlier_gate = 3.5;
    /// Replay once more at the estimate, for the residual and the cycles found there.
    bool verify = true;
    /// With verify: up to this many secant steps from the estimate towards the nearest trial
    /// whose shift has the other sign (each one replay), until a step is below
    /// polish_tolerance_ms. 0: the fit's crossing as it is.
    int polish_steps = 3;
    double polish_tolerance_ms = 0.05;
    /// A progress line per trial (the command prints it on stderr); may be empty.
    std::function<void(const std::string&)> progress;

    void Validate() const;  ///< throws std::invalid_argument naming the field
};

/// One replay at one trial latency.
struct CalibrationTrial {
    double latency_ms = 0.0;
    std::size_t cycles = 0;        ///< cycles the replay gave
    std::size_t cycles_found = 0;  ///< ... of which found
    std::size_t pairs = 0;         ///< pairs measurable at this latency
    double mean_shift = 0.0;       ///< mean forward-minus-backward difference (`unit`)
    double sd_shift = 0.0;         ///< its scatter over the pairs (0 with one pair)
};

/// The PT read exchanges of the captures: response time minus request time, in ms.
struct CalibrationRoundTrip {
    std::size_t exchanges = 0;  ///< FC 3/4 reads answered without an exception
    double mean_ms = 0.0;       ///< what a fixed sample point shifts the estimate by, halved
    double median_ms = 0.0;
    double p05_ms = 0.0, p95_ms = 0.0;  ///< the spread (per-sample jitter of the stamp)
    double min_ms = 0.0, max_ms = 0.0;
};

/// Two adjacent cycles of opposite directions (indices into the first trial's cycles).
struct CalibrationPair {
    std::size_t first = 0;
    std::size_t second = 0;
    double shift_at_start = 0.0;  ///< forward minus backward at the first trial (`unit`)
    bool forward_first = true;    ///< the forward scan is the earlier of the two
    double latency_ms = 0.0;      ///< this pair's own zero crossing (valid when `fitted`)
    bool fitted = false;          ///< enough fine trials measured it, with a usable slope
    bool rejected = false;        ///< outside the outlier gate
};

struct CalibrationResult {
    bool ok = false;     ///< an estimate was made
    std::string reason;  ///< why not, when !ok (e.g. "needs sweeps in both directions: ...")
    /// The estimate, relative to hatchd's sample stamp (the midpoint of each PT request and
    /// response): the value for pt.latency_ms.
    double latency_ms = 0.0;
    double sigma_ms = 0.0;  ///< its standard uncertainty (pair scatter and fit, combined)
    double sigma_scatter_ms = 0.0;
    double sigma_fit_ms = 0.0;
    /// Half the difference between the pairs whose forward scan came first and the others: a
    /// hatch moving along the sweep by v per cycle gives about v / |slope_per_ms| here. The
    /// estimate is the mean of the two groups, so a steady drift cancels in it.
    double alternation_ms = 0.0;
    /// How far the polish (CalibrateOptions::polish_steps) moved the fit's crossing.
    double polish_ms = 0.0;
    double start_latency_ms = 0.0;
    /// The round trips of the captures' PT exchanges; with them, where a latency defined at the
    /// PT's own read of its angle lies: latency_ms − h if it reads as the request arrives,
    /// latency_ms + h if as it sends the reply (h = half the mean round trip), anywhere between
    /// otherwise. The datasheet interval is [latency_ms − h − 2σ, latency_ms + h + 2σ] and
    /// datasheet_sigma_ms its standard uncertainty (σ and h/√3, an unknown point in ±h).
    CalibrationRoundTrip round_trip;
    double sample_point_half_range_ms = 0.0;
    double latency_if_read_at_request_ms = 0.0;
    double latency_if_read_at_reply_ms = 0.0;
    double datasheet_low_ms = 0.0;
    double datasheet_high_ms = 0.0;
    double datasheet_sigma_ms = 0.0;
    /// The M8 clock fit's offset (host receive − sensor stamp, its lower envelope): firings are
    /// placed that late on hatchd's clock, so the estimate absorbs it. A delivery delay only
    /// when the M8 keeps GPS time and the capturing host is synchronised (else the clocks'
    /// difference); not in the datasheet interval. Unset when no M8 packet was stamped.
    std::optional<double> m8_clock_offset_ms;
    /// What is measured across the sweep: "x_m" (swipe: mean ρ of x_min and x_max, metres) or
    /// "yaw_deg" (circular: mean θ of the edges, degrees).
    std::string measure;
    std::string unit;                 ///< "m" or "deg"
    double shift_at_start = 0.0;      ///< mean forward−backward difference at the start latency
    double slope_per_ms = 0.0;        ///< d(shift)/dL near the estimate
    double residual_shift = 0.0;      ///< mean forward−backward difference at the estimate
    double residual_sd = 0.0;         ///< its scatter over the pairs
    std::size_t residual_pairs = 0;   ///< pairs measured at the estimate (verify)
    std::size_t cycles = 0;           ///< cycles at the start latency
    std::size_t forward_cycles = 0;   ///< ... scan direction +1
    std::size_t backward_cycles = 0;  ///< ... scan direction −1
    std::size_t cycles_found_at_estimate = 0;
    std::size_t pairs_used = 0;
    std::size_t pairs_rejected = 0;
    std::vector<CalibrationTrial> trials;  ///< in the order they were run
    std::vector<CalibrationPair> pairs;
    double elapsed_s = 0.0;  ///< wall time of the whole calibration
};

/// Estimates the PT latency from captures whose scans run in both directions (a bidirectional
/// sweep), by replaying them (replay.hpp) with trial latencies. Never throws on the captures'
/// contents: a capture without opposite-direction pairs gives ok = false with the reason.
/// @throw std::invalid_argument on bad options, std::runtime_error (from Replay) naming a file
/// that cannot be opened.
CalibrationResult CalibrateLatency(const DaemonConfig& config,
                                   const std::vector<std::string>& files,
                                   const CalibrateOptions& options = {});

/// The result as one JSON object ("type": "calibration").
nlohmann::json CalibrationToJson(const CalibrationResult& result);

/// `hatchd calibrate --config F CAPTURE...`: loads the config, calibrates, prints a human
/// summary on stderr and one JSON object on stdout. Returns 0 with an estimate, 2 without one.
/// @throw ConfigError (bad config) and std::runtime_error (unreadable capture), for main's
/// handlers.
int RunCalibrateCommand(const std::string& config_path,
                        const std::vector<std::string>& files,
                        const CalibrateOptions& options = {});

}  // namespace hatch::daemon
