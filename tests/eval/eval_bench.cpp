// hatch-eval throughput on a dataset the size of the paper's whole Table 1 (608 cycles, §6.5):
// parsing both files, and the matching + metrics alone. Reported, never asserted.
#include <benchmark/benchmark.h>

#include <sstream>
#include <string>

#include <nlohmann/json.hpp>

#include "hatch/eval/eval.hpp"

namespace {

using nlohmann::json;

constexpr std::size_t kCycles = 608;

/// Truth and results for `kCycles` scans of a 10 × 6 m hatch, the results 2 cm off in x.
std::pair<std::string, std::string> MakeDataset() {
    json truth = {{"cycles", json::array()}};
    std::string results;
    for (std::size_t i = 0; i < kCycles; ++i) {
        const double t0 = 1000.0 + 20.0 * static_cast<double>(i);
        auto edges = [](double dx) {
            return json{{"x_min", {{"rho_m", -5.0 + dx}, {"theta_deg", 0.0}}},
                        {"x_max", {{"rho_m", 5.0 + dx}, {"theta_deg", 0.0}}},
                        {"y_min", {{"rho_m", -3.0}, {"theta_deg", 90.0}}},
                        {"y_max", {{"rho_m", 3.0}, {"theta_deg", 90.0}}}};
        };
        auto corners = [](double dx) {
            return json::array(
                {{-5.0 + dx, -3.0}, {5.0 + dx, -3.0}, {5.0 + dx, 3.0}, {-5.0 + dx, 3.0}});
        };
        const json c = corners(0.0);
        const char* names[4][2] = {
            {"x_min", "y_min"}, {"x_max", "y_min"}, {"x_max", "y_max"}, {"x_min", "y_max"}};
        json tc = json::array();
        for (std::size_t k = 0; k < 4; ++k) {
            tc.push_back({{"edges", {names[k][0], names[k][1]}}, {"xy_m", c[k]}});
        }
        truth["cycles"].push_back({{"index", i},
                                   {"scan", {{"start", t0}, {"end", t0 + 8.0}}},
                                   {"corners_p", tc},
                                   {"edges", edges(0.0)},
                                   {"size_m", {10.0, 6.0}}});
        results +=
            json{{"type", "cycle"},
                 {"seq", i + 1},
                 {"scan", {{"start", t0 + 0.04}, {"end", t0 + 8.03}}},
                 {"found", true},
                 {"corner_edges", {"x_min/y_min", "x_max/y_min", "x_max/y_max", "x_min/y_max"}},
                 {"corners_p", corners(0.02)},
                 {"edges", edges(0.02)},
                 {"size_m", {10.0, 6.0}},
                 {"t2_ms", 0.2}}
                .dump() +
            "\n";
    }
    return {truth.dump(), results};
}

void BM_ParseBoth(benchmark::State& state) {
    const auto [truth, results] = MakeDataset();
    for (auto _ : state) {
        std::istringstream in(results);
        benchmark::DoNotOptimize(hatch::eval::ParseTruth(truth, "truth.json"));
        benchmark::DoNotOptimize(hatch::eval::ParseResults(in, "results.ndjson"));
    }
    state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(kCycles));
}
BENCHMARK(BM_ParseBoth)->Unit(benchmark::kMillisecond);

void BM_Evaluate(benchmark::State& state) {
    const auto [truth_text, results_text] = MakeDataset();
    const auto truth = hatch::eval::ParseTruth(truth_text, "truth.json");
    std::istringstream in(results_text);
    const auto results = hatch::eval::ParseResults(in, "results.ndjson");
    for (auto _ : state) {
        benchmark::DoNotOptimize(hatch::eval::Evaluate(truth, results, {}, "bench"));
    }
    state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(kCycles));
}
BENCHMARK(BM_Evaluate)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
