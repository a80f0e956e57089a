// The Prometheus text of hatchd against text written out by hand: families, escaping,
// histograms, and what a cycle object and a status object contribute.
#include "metrics.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

namespace hatch::daemon::web {
namespace {

using nlohmann::json;

TEST(PrometheusTextTest, WritesFamiliesLabelsAndHistogramsAsTheFormatSays) {
    PrometheusText t;
    t.Family("x_total", "counter", "Things with a \\ and a\nnewline.");
    t.Sample("x_total", {{"kind", "a\"b\\c\nd"}, {"side", "x_min"}}, uint64_t{3});
    t.Sample("x_total", {}, uint64_t{0});
    t.Family("g", "gauge", "A gauge.");
    t.Sample("g", {}, 0.25);
    t.Sample("g", {{"q", "inf"}}, std::numeric_limits<double>::infinity());
    t.Sample("g", {{"q", "nan"}}, std::nan(""));
    Histogram h({0.001, 0.01, 0.1});
    for (const double v : {0.0005, 0.001, 0.002, 0.05, 3.0}) {
        h.Observe(v);
    }
    t.Family("t_seconds", "histogram", "Times.");
    t.HistogramSamples("t_seconds", {{"stage", "t2"}}, h);
    const std::string expected =
        "# HELP x_total Things with a \\\\ and a\\nnewline.\n"
        "# TYPE x_total counter\n"
        "x_total{kind=\"a\\\"b\\\\c\\nd\",side=\"x_min\"} 3\n"
        "x_total 0\n"
        "# HELP g A gauge.\n"
        "# TYPE g gauge\n"
        "g 0.25\n"
        "g{q=\"inf\"} +Inf\n"
        "g{q=\"nan\"} NaN\n"
        "# HELP t_seconds Times.\n"
        "# TYPE t_seconds histogram\n"
        "t_seconds_bucket{stage=\"t2\",le=\"0.001\"} 2\n"
        "t_seconds_bucket{stage=\"t2\",le=\"0.01\"} 3\n"
        "t_seconds_bucket{stage=\"t2\",le=\"0.1\"} 4\n"
        "t_seconds_bucket{stage=\"t2\",le=\"+Inf\"} 5\n"
        "t_seconds_sum{stage=\"t2\"} 3.0535\n"
        "t_seconds_count{stage=\"t2\"} 5\n";
    EXPECT_EQ(t.text(), expected);
}

TEST(HistogramTest, RefusesBoundsThatAreNotAscendingAndIgnoresNaN) {
    EXPECT_THROW(Histogram({0.1, 0.1}), std::invalid_argument);
    EXPECT_THROW(Histogram({0.1, std::numeric_limits<double>::infinity()}), std::invalid_argument);
    Histogram h({1.0});
    h.Observe(std::nan(""));
    EXPECT_EQ(h.count, 0U);
    EXPECT_EQ(h.sum, 0.0);
}

TEST(ReasonClassTest, NamesTheClassOfEachEstimatorReason) {
    EXPECT_EQ(ReasonClass("scan not evaluated: 31 % of the firings lost"), "not_evaluated");
    EXPECT_EQ(ReasonClass("no points inside the geofence"), "no_points");
    EXPECT_EQ(ReasonClass("x_max not seen for 5 cycles"), "wall_stale");
    EXPECT_EQ(ReasonClass("neither x wall seen in this scan"), "axis_unseen");
    EXPECT_EQ(ReasonClass("this scan disagrees with the track (x_min, y_max off)"),
              "track_disagrees");
    EXPECT_EQ(ReasonClass("the size jumped by [0.40, 0.00] m"), "size");
    EXPECT_EQ(ReasonClass("the four edges do not form a hatch outline around the origin"),
              "degenerate");
    EXPECT_EQ(ReasonClass("something new"), "other");
    EXPECT_EQ(ReasonClass(""), "other");
}

// A cycle object's timing, σ and loss, and a status object's links and clients, written out.
TEST(RenderMetricsTest, ACycleAndAStatusGiveTheseLines) {
    CycleMetrics cycles;
    cycles.Account(json::parse(R"({
        "found": true, "t2_ms": 0.3, "end_known_after_ms": 120.0, "last_firing_wait_ms": 20.0,
        "result": {"valid": true, "reason": null, "corner_sigma_m": [0.004, 0.004, 0.006, 0.03]},
        "loss": {"lost_by_cause": {"packet_loss": 7, "no_pt_angle": 0}}})"));
    cycles.Account(json::parse(R"({
        "found": false, "t2_ms": 0.2,
        "result": {"valid": false, "reason": "no points inside the geofence"}})"));
    cycles.Account(json::parse(R"("not an object")"));
    MetricsSnapshot m;
    m.version = "0.1.0";
    m.build = "abc123 \"Release\"";
    cycles.Fill(m);
    FillFromStatus(json::parse(R"({
        "run_id": 77, "uptime_s": 12.5,
        "m8": {"connected": true, "bytes": 1000, "packets": 10, "packets_per_s": 1076.5,
               "decode_rejects": {"bad_signature": 2, "short": 1},
               "loss": {"gaps": 1, "missing_packets": 4}, "stream_gaps": 0},
        "pt": {"connected": true, "polls": 500, "samples": 498, "timeouts": 2,
               "exceptions": {"2": 1}, "rtt_p50_ms": 1.5, "rtt_p99_ms": 4.0},
        "clients": {"connected": 2},
        "http": {"connections_open": 3, "event_clients": 1, "requests": 40},
        "record": {"ring": {"bytes": 4096, "segments": 2, "write_failures": 1, "saves": 1}}})"),
                   m);
    const std::string text = RenderMetrics(m);
    for (const char* line : {
             "# TYPE hatchd_build_info gauge\n",
             "hatchd_build_info{version=\"0.1.0\",build=\"abc123 \\\"Release\\\"\"} 1\n",
             "hatchd_uptime_seconds 12.5\n",
             "hatchd_run_id 77\n",
             "# TYPE hatchd_cycles_total counter\n",
             "hatchd_cycles_total{outcome=\"not_valid\",reason=\"no_points\"} 1\n",
             "hatchd_cycles_total{outcome=\"valid\",reason=\"none\"} 1\n",
             "hatchd_scans_total{found=\"true\"} 1\n",
             "hatchd_scans_total{found=\"false\"} 1\n",
             "# TYPE hatchd_t2_seconds histogram\n",
             "hatchd_t2_seconds_bucket{le=\"0.0001\"} 0\n",
             "hatchd_t2_seconds_bucket{le=\"0.00025\"} 1\n",
             "hatchd_t2_seconds_bucket{le=\"0.0005\"} 2\n",
             "hatchd_t2_seconds_bucket{le=\"+Inf\"} 2\n",
             "hatchd_t2_seconds_count 2\n",
             "hatchd_end_known_after_seconds_bucket{le=\"0.1\"} 0\n",
             "hatchd_end_known_after_seconds_bucket{le=\"0.25\"} 1\n",
             "hatchd_end_known_after_seconds_sum 0.12\n",
             "hatchd_corner_sigma_meters_bucket{le=\"0.005\"} 2\n",
             "hatchd_corner_sigma_meters_bucket{le=\"0.01\"} 3\n",
             "hatchd_corner_sigma_meters_bucket{le=\"0.05\"} 4\n",
             "hatchd_corner_sigma_meters_count 4\n",
             "hatchd_firings_lost_total{cause=\"no_pt_angle\"} 0\n",
             "hatchd_firings_lost_total{cause=\"packet_loss\"} 7\n",
             "hatchd_m8_connected 1\n",
             "hatchd_m8_received_bytes_total 1000\n",
             "hatchd_m8_packets_total 10\n",
             "hatchd_m8_packets_per_second 1076.5\n",
             "hatchd_m8_loss_gaps_total 1\n",
             "hatchd_m8_missing_packets_total 4\n",
             "hatchd_m8_decode_rejects_total 3\n",
             "hatchd_pt_polls_total 500\n",
             "hatchd_pt_timeouts_total 2\n",
             "hatchd_pt_exceptions_total 1\n",
             "hatchd_pt_round_trip_seconds{quantile=\"0.5\"} 0.0015\n",
             "hatchd_pt_round_trip_seconds{quantile=\"0.99\"} 0.004\n",
             "hatchd_clients{kind=\"events\"} 1\n",
             "hatchd_clients{kind=\"http\"} 2\n",
             "hatchd_clients{kind=\"json\"} 2\n",
             "hatchd_clients{kind=\"plc_modbus\"} 0\n",
             "hatchd_http_requests_total 40\n",
             "hatchd_record_ring_bytes 4096\n",
             "hatchd_record_ring_write_failures_total 1\n",
             "hatchd_record_ring_saves_total{result=\"ok\"} 1\n",
         }) {
        EXPECT_NE(text.find(line), std::string::npos) << "missing: " << line << "\n" << text;
    }
    // Every family is declared once, before its samples, and every line ends with a newline.
    EXPECT_EQ(text.back(), '\n');
    std::size_t helps = 0, types = 0;
    for (std::size_t p = 0; (p = text.find("# HELP ", p)) != std::string::npos; ++p) {
        ++helps;
    }
    for (std::size_t p = 0; (p = text.find("# TYPE ", p)) != std::string::npos; ++p) {
        ++types;
    }
    EXPECT_EQ(helps, types);
    EXPECT_EQ(helps, 38U);
}

TEST(RenderMetricsTest, AnEmptySnapshotIsStillValidText) {
    const std::string text = RenderMetrics(MetricsSnapshot{});
    EXPECT_NE(text.find("hatchd_build_info{version=\"\",build=\"\"} 1\n"), std::string::npos);
    EXPECT_NE(text.find("hatchd_t2_seconds_count 0\n"), std::string::npos);
    EXPECT_EQ(text.find("hatchd_record_ring"), std::string::npos);  // no ring, no ring lines
    MetricsSnapshot none;
    FillFromStatus(json::parse("[1, 2]"), none);
    FillFromStatus(json::parse(R"({"m8": 5, "pt": {"polls": "many"}})"), none);
    EXPECT_EQ(none.pt_polls, 0U);
}

}  // namespace
}  // namespace hatch::daemon::web
