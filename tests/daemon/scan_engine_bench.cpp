// The scan engine's per-point path (decode → loss → clock → PT angle → T_P_L → geofence →
// pipeline) on the box-hatch traffic of the engine's tests: two 80° sweeps, ~500 k firings,
// with the PT samples interleaved in time order as live and replay feed them. Reported, never
// asserted.
#include <benchmark/benchmark.h>

#include "box_traffic.hpp"
#include "scan_engine.hpp"

namespace {

using namespace hatch;
using namespace hatch::daemon;

void BM_ScanEngineBoxTraffic(benchmark::State& state) {
    const std::vector<test::Event> traffic = test::MakeTraffic(test::BoxScene{});
    const ScanEngineConfig config = test::Config();
    uint64_t firings = 0, cycles = 0;
    for (auto _ : state) {
        ScanEngine engine(config, [&](const CycleResult&, const CycleContext&) { ++cycles; });
        test::FeedAll(engine, traffic);
        firings += engine.status().firings;
    }
    state.SetItemsProcessed(static_cast<int64_t>(firings));
    // Two per pass on this traffic.
    state.counters["cycles"] =
        benchmark::Counter(static_cast<double>(cycles), benchmark::Counter::kAvgIterations);
}
BENCHMARK(BM_ScanEngineBoxTraffic)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
