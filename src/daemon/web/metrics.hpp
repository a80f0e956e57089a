// Prometheus metrics of hatchd: a plain struct of what the daemon counts, filled from the cycle
// objects (CycleMetrics) and from the daemon's `status` object (FillFromStatus), and one pure
// function that writes it in the text exposition format, version 0.0.4 (RenderMetrics). Units
// are the format's base units: seconds and metres.
#pragma once

#include <nlohmann/json.hpp>

#include <cstdint>
#include <map>
#include <string>
#include <utility>
#include <vector>

namespace hatch::daemon::web {

/// A histogram as Prometheus keeps one: counts per upper bound (non-cumulative here, the text
/// makes them cumulative), the sum and the count.
struct Histogram {
    std::vector<double> upper_bounds;  ///< ascending; +Inf is implicit
    std::vector<uint64_t> counts;      ///< one per bound, then one for +Inf
    double sum = 0.0;
    uint64_t count = 0;

    Histogram() = default;
    /// @throw std::invalid_argument when the bounds are not ascending and finite.
    explicit Histogram(std::vector<double> bounds);
    void Observe(double value);
};

/// The text exposition format, one family after the other: HELP and TYPE lines, then samples.
/// Label values and help texts are escaped as the format asks (\\, \" and \n).
class PrometheusText {
  public:
    using Labels = std::vector<std::pair<std::string, std::string>>;

    void Family(const std::string& name, const std::string& type, const std::string& help);
    void Sample(const std::string& name, const Labels& labels, double value);
    void Sample(const std::string& name, const Labels& labels, uint64_t value);
    void HistogramSamples(const std::string& name, const Labels& labels, const Histogram& h);
    const std::string& text() const { return out_; }

  private:
    void Line(const std::string& name, const Labels& labels, const std::string& value);
    std::string out_;
};

/// A number as the format writes it: shortest round-trip decimal, +Inf, -Inf, NaN.
std::string FormatValue(double v);

struct CycleCount {
    std::string outcome;  ///< "valid" or "not_valid" (the answer for the PLC)
    std::string reason;   ///< "none", or the class of the first reason (ReasonClass)
    uint64_t n = 0;
};

struct MetricsSnapshot {
    // Build and run.
    std::string version;  ///< the project's version (CMake's PROJECT_VERSION)
    std::string build;    ///< e.g. the git commit and the build type
    double uptime_s = 0.0;
    uint32_t run_id = 0;
    // Cycles.
    std::vector<CycleCount> cycles;  ///< by outcome and reason class
    uint64_t scans_found = 0, scans_not_found = 0;
    Histogram t2_s, end_known_after_s, last_firing_wait_s, corner_sigma_m;
    std::map<std::string, uint64_t> firings_lost_by_cause;
    // The M8.
    bool m8_connected = false;
    uint64_t m8_bytes = 0, m8_packets = 0, m8_stream_gaps = 0, m8_gap_bytes = 0;
    uint64_t m8_loss_gaps = 0, m8_missing_packets = 0, m8_decode_rejects = 0;
    uint64_t m8_connects = 0, m8_disconnects = 0;
    double m8_packets_per_s = 0.0;
    // The PT.
    bool pt_connected = false;
    uint64_t pt_polls = 0, pt_samples = 0, pt_timeouts = 0, pt_exceptions = 0;
    uint64_t pt_link_errors = 0, pt_protocol_errors = 0, pt_reconnects = 0;
    double pt_rtt_p50_s = 0.0, pt_rtt_p99_s = 0.0;
    // Clients connected now, by kind ("json", "http", "events", "plc_modbus").
    std::map<std::string, uint64_t> clients;
    uint64_t http_requests = 0, http_event_clients_dropped = 0, http_auth_failures = 0;
    // The page's scan view, built on the loop once per cycle (after T2 is measured).
    bool views_enabled = false;
    Histogram view_build_s;
    uint64_t view_bytes = 0;  ///< the last view, serialised
    // The recording ring (record_ring.hpp).
    bool ring_enabled = false;
    uint64_t ring_bytes = 0, ring_segments = 0, ring_write_failures = 0, ring_bytes_dropped = 0;
    uint64_t ring_saves = 0, ring_saves_refused = 0;
};

/// The bucket bounds the daemon uses: T2 and the waits (seconds), and the corner σ (metres).
std::vector<double> TimeBucketsS();
std::vector<double> SigmaBucketsM();

/// The class of a reason (docs/cycle-object.md): "not_evaluated", "no_points", "missing_edge",
/// "degenerate", "size", "sigma", "wall_stale", "axis_unseen", "track_disagrees",
/// "safe_outline", "no_answer", or "other". A table of phrases, first match wins.
std::string ReasonClass(const std::string& reason);

/// Folds cycle objects (docs/cycle-object.md) into the cycle part of a snapshot.
class CycleMetrics {
  public:
    CycleMetrics();
    void Account(const nlohmann::json& cycle);
    /// Copies the cycle part into `out` (the rest is left as it is).
    void Fill(MetricsSnapshot& out) const;

  private:
    std::map<std::pair<std::string, std::string>, uint64_t> cycles_;
    uint64_t found_ = 0, not_found_ = 0;
    Histogram t2_s_, end_known_after_s_, last_firing_wait_s_, corner_sigma_m_;
    std::map<std::string, uint64_t> lost_by_cause_;
};

/// The M8, PT and client parts of a snapshot from the daemon's `status` object (LiveDaemon's,
/// with the JSON server's "clients"). Missing keys leave zeros: never throws.
void FillFromStatus(const nlohmann::json& status, MetricsSnapshot& out);

/// The whole snapshot in the text format (families in a fixed order, `hatchd_` names).
std::string RenderMetrics(const MetricsSnapshot& m);

}  // namespace hatch::daemon::web
