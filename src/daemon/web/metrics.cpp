#include "metrics.hpp"

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <stdexcept>
#include <string_view>

namespace hatch::daemon::web {
using nlohmann::json;

namespace {

std::string Escape(const std::string& s, bool quotes) {
    std::string out;
    out.reserve(s.size());
    for (const char c : s) {
        if (c == '\\') {
            out += "\\\\";
        } else if (c == '\n') {
            out += "\\n";
        } else if (c == '"' && quotes) {
            out += "\\\"";
        } else {
            out += c;
        }
    }
    return out;
}

// Reason phrases of the estimator and the pipeline (docs/cycle-object.md) and their class. The
// first phrase found in the reason decides, so the more specific come first.
struct ReasonPhrase {
    std::string_view phrase;
    std::string_view reason_class;
};
constexpr std::array<ReasonPhrase, 14> kReasonPhrases{{
    {"not evaluated", "not_evaluated"},
    {"no points", "no_points"},
    {"disagrees with the track", "track_disagrees"},
    {"not seen for", "wall_stale"},
    {"neither", "axis_unseen"},
    {"jumped", "size"},
    {"size ", "size"},
    {"σ", "sigma"},
    {"sigma", "sigma"},
    {"safe outline", "safe_outline"},
    {"do not form", "degenerate"},
    {"no accepted", "missing_edge"},
    {"missing", "missing_edge"},
    {"no answer", "no_answer"},
}};

double Number(const json& j, const char* key) {
    const auto it = j.find(key);
    return it != j.end() && it->is_number() ? it->get<double>() : 0.0;
}

uint64_t Count(const json& j, const char* key) {
    const auto it = j.find(key);
    if (it == j.end() || !it->is_number()) {
        return 0;
    }
    const double v = it->get<double>();
    return v > 0.0 ? static_cast<uint64_t>(v) : 0U;
}

bool Flag(const json& j, const char* key) {
    const auto it = j.find(key);
    return it != j.end() && it->is_boolean() && it->get<bool>();
}

const json& Child(const json& j, const char* key) {
    static const json kEmpty = json::object();
    const auto it = j.find(key);
    return it != j.end() && it->is_object() ? *it : kEmpty;
}

// The sum of an object's numbers ({"403": 2, "other": 1} → 3).
uint64_t SumOf(const json& j) {
    uint64_t n = 0;
    if (j.is_object()) {
        for (const auto& [k, v] : j.items()) {
            if (v.is_number() && v.get<double>() > 0.0) {
                n += static_cast<uint64_t>(v.get<double>());
            }
        }
    }
    return n;
}

}  // namespace

// ---------------------------------------------------------------- Histogram

Histogram::Histogram(std::vector<double> bounds) : upper_bounds(std::move(bounds)) {
    for (std::size_t i = 0; i < upper_bounds.size(); ++i) {
        if (!std::isfinite(upper_bounds[i]) || (i > 0 && upper_bounds[i] <= upper_bounds[i - 1])) {
            throw std::invalid_argument("histogram bounds must be finite and ascending");
        }
    }
    counts.assign(upper_bounds.size() + 1, 0);
}

void Histogram::Observe(double value) {
    if (std::isnan(value)) {
        return;  // no bucket holds it, and it would poison the sum
    }
    const auto it = std::lower_bound(upper_bounds.begin(), upper_bounds.end(), value);
    ++counts[static_cast<std::size_t>(it - upper_bounds.begin())];
    sum += value;
    ++count;
}

// ---------------------------------------------------------------- the text format

std::string FormatValue(double v) {
    if (std::isnan(v)) {
        return "NaN";
    }
    if (std::isinf(v)) {
        return v > 0 ? "+Inf" : "-Inf";
    }
    // Plain decimals where they stay short (bucket bounds read as written: 0.0001, not 1e-04).
    std::array<char, 64> buf{};
    const double a = std::abs(v);
    const auto r =
        a == 0.0 || (a >= 1e-6 && a < 1e15)
            ? std::to_chars(buf.data(), buf.data() + buf.size(), v, std::chars_format::fixed)
            : std::to_chars(buf.data(), buf.data() + buf.size(), v);
    return std::string(buf.data(), r.ptr);
}

void PrometheusText::Family(const std::string& name,
                            const std::string& type,
                            const std::string& help) {
    out_ += "# HELP " + name + " " + Escape(help, false) + "\n";
    out_ += "# TYPE " + name + " " + type + "\n";
}

void PrometheusText::Line(const std::string& name, const Labels& labels, const std::string& value) {
    out_ += name;
    if (!labels.empty()) {
        out_ += '{';
        for (std::size_t i = 0; i < labels.size(); ++i) {
            out_ += (i == 0 ? "" : ",") + labels[i].first + "=\"" + Escape(labels[i].second, true) +
                    "\"";
        }
        out_ += '}';
    }
    out_ += ' ' + value + '\n';
}

void PrometheusText::Sample(const std::string& name, const Labels& labels, double value) {
    Line(name, labels, FormatValue(value));
}

void PrometheusText::Sample(const std::string& name, const Labels& labels, uint64_t value) {
    Line(name, labels, std::to_string(value));
}

void PrometheusText::HistogramSamples(const std::string& name,
                                      const Labels& labels,
                                      const Histogram& h) {
    uint64_t cumulative = 0;
    for (std::size_t i = 0; i <= h.upper_bounds.size(); ++i) {
        cumulative += i < h.counts.size() ? h.counts[i] : 0;
        Labels with_le = labels;
        with_le.emplace_back(
            "le", i < h.upper_bounds.size() ? FormatValue(h.upper_bounds[i]) : std::string("+Inf"));
        Line(name + "_bucket", with_le, std::to_string(cumulative));
    }
    Line(name + "_sum", labels, FormatValue(h.sum));
    Line(name + "_count", labels, std::to_string(h.count));
}

// ---------------------------------------------------------------- what hatchd counts

std::vector<double> TimeBucketsS() {
    // T2 is a fraction of a millisecond; the waits for the PT run to hundreds of milliseconds.
    return {0.0001, 0.00025, 0.0005, 0.001, 0.0025, 0.005, 0.01, 0.025, 0.05, 0.1, 0.25, 0.5, 1.0};
}

std::vector<double> SigmaBucketsM() {
    return {0.001, 0.002, 0.005, 0.01, 0.02, 0.05, 0.1, 0.2, 0.5};
}

std::string ReasonClass(const std::string& reason) {
    for (const ReasonPhrase& p : kReasonPhrases) {
        if (reason.find(p.phrase) != std::string::npos) {
            return std::string(p.reason_class);
        }
    }
    return "other";
}

CycleMetrics::CycleMetrics()
    : t2_s_(TimeBucketsS()),
      end_known_after_s_(TimeBucketsS()),
      last_firing_wait_s_(TimeBucketsS()),
      corner_sigma_m_(SigmaBucketsM()) {}

void CycleMetrics::Account(const json& cycle) {
    if (!cycle.is_object()) {
        return;
    }
    const json& result = Child(cycle, "result");
    const bool valid = Flag(result, "valid");
    std::string reason_class = "none";
    if (!valid) {
        const auto it = result.find("reason");
        reason_class =
            ReasonClass(it != result.end() && it->is_string() ? it->get<std::string>() : "");
    }
    ++cycles_[{valid ? "valid" : "not_valid", reason_class}];
    ++(Flag(cycle, "found") ? found_ : not_found_);
    const auto ms = [&](const char* key, Histogram& h) {
        const auto it = cycle.find(key);
        if (it != cycle.end() && it->is_number()) {
            h.Observe(it->get<double>() / 1000.0);
        }
    };
    ms("t2_ms", t2_s_);
    ms("end_known_after_ms", end_known_after_s_);
    ms("last_firing_wait_ms", last_firing_wait_s_);
    const auto sig = result.find("corner_sigma_m");
    if (sig != result.end() && sig->is_array()) {
        for (const json& s : *sig) {
            if (s.is_number()) {
                corner_sigma_m_.Observe(s.get<double>());
            }
        }
    }
    const json& lost = Child(Child(cycle, "loss"), "lost_by_cause");
    for (const auto& [cause, n] : lost.items()) {
        if (n.is_number()) {
            lost_by_cause_[cause] += static_cast<uint64_t>(std::max(0.0, n.get<double>()));
        }
    }
}

void CycleMetrics::Fill(MetricsSnapshot& out) const {
    out.cycles.clear();
    for (const auto& [key, n] : cycles_) {
        out.cycles.push_back({key.first, key.second, n});
    }
    out.scans_found = found_;
    out.scans_not_found = not_found_;
    out.t2_s = t2_s_;
    out.end_known_after_s = end_known_after_s_;
    out.last_firing_wait_s = last_firing_wait_s_;
    out.corner_sigma_m = corner_sigma_m_;
    out.firings_lost_by_cause = lost_by_cause_;
}

void FillFromStatus(const json& status, MetricsSnapshot& out) {
    if (!status.is_object()) {
        return;
    }
    out.uptime_s = Number(status, "uptime_s");
    out.run_id = static_cast<uint32_t>(Count(status, "run_id"));
    const json& m8 = Child(status, "m8");
    out.m8_connected = Flag(m8, "connected");
    out.m8_bytes = Count(m8, "bytes");
    out.m8_packets = Count(m8, "packets");
    out.m8_packets_per_s = Number(m8, "packets_per_s");
    out.m8_stream_gaps = Count(m8, "stream_gaps");
    out.m8_connects = Count(m8, "connects");
    out.m8_disconnects = Count(m8, "disconnects");
    out.m8_decode_rejects = SumOf(Child(m8, "decode_rejects"));
    const json& loss = Child(m8, "loss");
    out.m8_loss_gaps = Count(loss, "gaps");
    out.m8_missing_packets = Count(loss, "missing_packets");
    const json& pt = Child(status, "pt");
    out.pt_connected = Flag(pt, "connected");
    out.pt_polls = Count(pt, "polls");
    out.pt_samples = Count(pt, "samples");
    out.pt_timeouts = Count(pt, "timeouts");
    out.pt_exceptions = SumOf(Child(pt, "exceptions"));
    out.pt_link_errors = Count(pt, "link_errors");
    out.pt_protocol_errors = Count(pt, "protocol_errors");
    out.pt_reconnects = Count(pt, "reconnects");
    out.pt_rtt_p50_s = Number(pt, "rtt_p50_ms") / 1000.0;
    out.pt_rtt_p99_s = Number(pt, "rtt_p99_ms") / 1000.0;
    out.clients["json"] = Count(Child(status, "clients"), "connected");
    out.clients["plc_modbus"] = Count(Child(Child(status, "plc"), "modbus"), "connected");
    const json& http = Child(status, "http");
    const uint64_t events = Count(http, "event_clients");
    const uint64_t open = Count(http, "connections_open");
    out.clients["events"] = events;
    out.clients["http"] = open > events ? open - events : 0;
    out.http_requests = Count(http, "requests");
    out.http_event_clients_dropped = Count(http, "event_clients_dropped");
    out.http_auth_failures = Count(http, "auth_failures");
    const json& ring = Child(Child(status, "record"), "ring");
    out.ring_enabled = !ring.empty();
    out.ring_bytes = Count(ring, "bytes");
    out.ring_segments = Count(ring, "segments");
    out.ring_write_failures = Count(ring, "write_failures");
    out.ring_bytes_dropped = Count(ring, "bytes_dropped");
    out.ring_saves = Count(ring, "saves");
    out.ring_saves_refused = Count(ring, "saves_refused");
}

std::string RenderMetrics(const MetricsSnapshot& m) {
    PrometheusText t;
    const auto gauge = [&](const std::string& name, const std::string& help, double v) {
        t.Family(name, "gauge", help);
        t.Sample(name, {}, v);
    };
    const auto counter = [&](const std::string& name, const std::string& help, uint64_t v) {
        t.Family(name, "counter", help);
        t.Sample(name, {}, v);
    };
    const auto histogram = [&](const std::string& name, const std::string& help,
                               const Histogram& h) {
        t.Family(name, "histogram", help);
        t.HistogramSamples(name, {}, h);
    };

    t.Family("hatchd_build_info", "gauge", "The running build: version and build, always 1.");
    t.Sample("hatchd_build_info", {{"version", m.version}, {"build", m.build}}, uint64_t{1});
    gauge("hatchd_uptime_seconds", "Time since this run started.", m.uptime_s);
    gauge("hatchd_run_id", "This run's id (new at every start).", static_cast<double>(m.run_id));

    t.Family("hatchd_cycles_total", "counter",
             "Cycles by the answer for the PLC (valid or not) and the class of its first reason.");
    for (const CycleCount& c : m.cycles) {
        t.Sample("hatchd_cycles_total", {{"outcome", c.outcome}, {"reason", c.reason}}, c.n);
    }
    t.Family("hatchd_scans_total", "counter", "Scans by whether the scan alone found a hatch.");
    t.Sample("hatchd_scans_total", {{"found", "true"}}, m.scans_found);
    t.Sample("hatchd_scans_total", {{"found", "false"}}, m.scans_not_found);
    histogram("hatchd_t2_seconds", "From a scan's end being known to its corners.", m.t2_s);
    histogram("hatchd_end_known_after_seconds",
              "From a scan's last firing to its end being known (the PT samples after it).",
              m.end_known_after_s);
    histogram("hatchd_last_firing_wait_seconds",
              "How long a scan's last firing waited for its PT sample.", m.last_firing_wait_s);
    histogram("hatchd_corner_sigma_meters", "Standard uncertainty of each corner of the answer.",
              m.corner_sigma_m);
    t.Family("hatchd_firings_lost_total", "counter", "Firings of scans that were lost, by cause.");
    for (const auto& [cause, n] : m.firings_lost_by_cause) {
        t.Sample("hatchd_firings_lost_total", {{"cause", cause}}, n);
    }

    gauge("hatchd_m8_connected", "1 while the M8 link is up.", m.m8_connected ? 1.0 : 0.0);
    counter("hatchd_m8_received_bytes_total", "Bytes received from the M8.", m.m8_bytes);
    counter("hatchd_m8_packets_total", "M8 packets received.", m.m8_packets);
    gauge("hatchd_m8_packets_per_second", "M8 packet rate.", m.m8_packets_per_s);
    counter("hatchd_m8_stream_gaps_total", "Transport gaps (reconnects, lost stream bytes).",
            m.m8_stream_gaps);
    counter("hatchd_m8_loss_gaps_total", "Gaps in the M8 packet stamps (packets lost).",
            m.m8_loss_gaps);
    counter("hatchd_m8_missing_packets_total", "M8 packets inferred lost from their stamps.",
            m.m8_missing_packets);
    counter("hatchd_m8_decode_rejects_total", "M8 packets the decoder refused.",
            m.m8_decode_rejects);
    counter("hatchd_m8_connects_total", "Successful M8 connections (TCP).", m.m8_connects);
    counter("hatchd_m8_disconnects_total", "M8 connections lost (TCP).", m.m8_disconnects);

    gauge("hatchd_pt_connected", "1 while the PT answers.", m.pt_connected ? 1.0 : 0.0);
    counter("hatchd_pt_polls_total", "PT polls sent.", m.pt_polls);
    counter("hatchd_pt_samples_total", "PT samples decoded.", m.pt_samples);
    counter("hatchd_pt_timeouts_total", "PT polls without a reply in time.", m.pt_timeouts);
    counter("hatchd_pt_exceptions_total", "Modbus exception replies from the PT.", m.pt_exceptions);
    counter("hatchd_pt_link_errors_total", "PT link errors.", m.pt_link_errors);
    counter("hatchd_pt_protocol_errors_total", "PT replies that broke the protocol.",
            m.pt_protocol_errors);
    counter("hatchd_pt_reconnects_total", "PT reconnections.", m.pt_reconnects);
    t.Family("hatchd_pt_round_trip_seconds", "gauge", "PT poll round trip, by quantile.");
    t.Sample("hatchd_pt_round_trip_seconds", {{"quantile", "0.5"}}, m.pt_rtt_p50_s);
    t.Sample("hatchd_pt_round_trip_seconds", {{"quantile", "0.99"}}, m.pt_rtt_p99_s);

    t.Family("hatchd_clients", "gauge", "Clients connected now, by kind.");
    for (const auto& [kind, n] : m.clients) {
        t.Sample("hatchd_clients", {{"kind", kind}}, n);
    }
    counter("hatchd_http_requests_total", "Requests to the web server.", m.http_requests);
    counter("hatchd_http_event_clients_dropped_total",
            "Event streams dropped because the browser did not keep up.",
            m.http_event_clients_dropped);
    counter("hatchd_http_auth_failures_total", "Actions refused for a missing or wrong token.",
            m.http_auth_failures);

    if (m.views_enabled) {
        histogram("hatchd_view_build_seconds",
                  "Building the page's view of a scan and publishing it (on the loop, after T2).",
                  m.view_build_s);
        gauge("hatchd_view_bytes", "Size of the last scan view sent to the page.",
              static_cast<double>(m.view_bytes));
    }
    if (m.ring_enabled) {
        gauge("hatchd_record_ring_bytes", "Disk the recording ring holds.",
              static_cast<double>(m.ring_bytes));
        gauge("hatchd_record_ring_segments", "Segments in the recording ring.",
              static_cast<double>(m.ring_segments));
        counter("hatchd_record_ring_write_failures_total",
                "Writes of the recording ring that failed (disk full).", m.ring_write_failures);
        counter("hatchd_record_ring_dropped_bytes_total", "Bytes the ring could not write.",
                m.ring_bytes_dropped);
        t.Family("hatchd_record_ring_saves_total", "counter", "Saves of the ring, by result.");
        t.Sample("hatchd_record_ring_saves_total", {{"result", "ok"}}, m.ring_saves);
        t.Sample("hatchd_record_ring_saves_total", {{"result", "refused"}}, m.ring_saves_refused);
    }
    return t.text();
}

}  // namespace hatch::daemon::web
