// The issue-10 speed target: one 12 s, 3-return swipe scan (53 828 × 12 × 8 ≈ 5.2 M rays) in
// ≤ 10 s on one core. Reported, never asserted.
//   build-sim/tests/sim/sim_bench --benchmark_filter=Scan12s
#include <benchmark/benchmark.h>

#include "hatch/sim/simulator.hpp"

namespace hatch::sim {
namespace {

/// Counts what a consumer would see, so the work cannot be optimised away.
class CountingSink : public SimSink {
  public:
    void OnFiring(const SimFiring& f) override {
        for (const auto& ret : f.distance_m) {
            for (float d : ret) {
                echoes_ += d > 0.0F ? 1U : 0U;
            }
        }
    }
    std::uint64_t echoes_ = 0;
};

/// The paper's §6.2 ship hatch (full, with piles and a crater, 'OL' against x_max), swept for
/// exactly 12 s at 8 deg/s, with noise and some dust so every branch of the return model runs.
Scene Scan12sScene(ScanPattern pattern) {
    Scene s;
    s.hatch.centre_xy_m = {4.1, 2.2};
    s.surround.depth_m = 27.0;
    s.surround.gap_m = 2.5;
    s.hatch.deck_depth_m = 29.8;
    s.cargo.level_depth_m = 29.0;
    s.cargo.piles = {{{10.5, 1.0}, 26.5, 35.0}, {{-4.0, -2.0}, 27.5, 35.0}};
    s.cargo.craters = {{{2.0, 3.0}, 2.5, 1.2}};
    s.sensor.dust_probability = 0.02;
    s.pt.pattern = pattern;
    if (pattern == ScanPattern::kSwipe) {
        s.pt.sweep_from_deg = -48.0;
        s.pt.sweep_to_deg = 48.0;
        s.pt.speed_deg_s = 8.0;
    } else {
        s.pt.sweep_from_deg = -90.0;
        s.pt.sweep_to_deg = 90.0;
        s.pt.speed_deg_s = 15.0;
    }
    s.cycles.lead_in_s = 0.0;
    s.cycles.lead_out_s = 0.0;
    return s;
}

void RunScan(benchmark::State& state, ScanPattern pattern) {
    std::uint64_t rays = 0;
    std::uint64_t hits = 0;
    for (auto _ : state) {
        Simulator sim(Scan12sScene(pattern));
        CountingSink sink;
        sim.Run(sink);
        benchmark::DoNotOptimize(sink.echoes_);
        rays += sim.stats().rays;
        hits += sim.stats().hits;
    }
    state.counters["rays"] =
        benchmark::Counter(static_cast<double>(rays), benchmark::Counter::kAvgIterations);
    state.counters["hit_fraction"] = static_cast<double>(hits) / static_cast<double>(rays);
    state.counters["rays_per_s"] =
        benchmark::Counter(static_cast<double>(rays), benchmark::Counter::kIsRate);
}

void BM_Scan12sSwipe(benchmark::State& state) {
    RunScan(state, ScanPattern::kSwipe);
}
void BM_Scan12sCircular(benchmark::State& state) {
    RunScan(state, ScanPattern::kCircular);
}
BENCHMARK(BM_Scan12sSwipe)->Unit(benchmark::kSecond)->Iterations(2)->UseRealTime();
BENCHMARK(BM_Scan12sCircular)->Unit(benchmark::kSecond)->Iterations(2)->UseRealTime();

}  // namespace
}  // namespace hatch::sim

BENCHMARK_MAIN();
