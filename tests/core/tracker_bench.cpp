// What the tracker and the full-hatch fit add to T2 (scan end → result): one Update per cycle,
// one fit per cycle with a missing or inconsistent wall.
#include "hatch/edges.hpp"
#include "hatch/full_hatch.hpp"
#include "hatch/tracker.hpp"

#include <benchmark/benchmark.h>

#include <numbers>
#include <random>

namespace {

using namespace hatch;

LineCandidate Cand(Family fam, double rho, double length_m, double fill, bool accepted) {
    LineCandidate c;
    c.family = fam;
    const bool along_x = fam == Family::kAlongX;
    c.line = {rho, along_x ? std::numbers::pi / 2 : 0.0};
    c.segment_length_m = length_m;
    c.segment_hits = static_cast<uint32_t>(fill * length_m / 0.05);
    c.segment_start_m = along_x ? Eigen::Vector2d(-length_m / 2, rho) : Eigen::Vector2d(rho, -4);
    c.segment_end_m = along_x ? Eigen::Vector2d(length_m / 2, rho) : Eigen::Vector2d(rho, 4);
    c.accepted = accepted;
    return c;
}

// The §6.2 hatch as four accepted lines, plus 16 cargo and clutter peaks (a busy cycle).
CycleResult BusyCycle(std::mt19937& rng) {
    std::normal_distribution<double> n(0.0, 0.02);
    CycleResult r;
    const std::array<double, 4> rho = {-7.775, 15.975, -5.45, 9.85};
    for (std::size_t i = 0; i < 4; ++i) {
        const Family f = i < 2 ? Family::kAlongY : Family::kAlongX;
        r.candidates.push_back(Cand(f, rho[i] + n(rng), 15.0, 0.95, true));
        r.edges[i] = {true, r.candidates.back().line, 300, 15.0};
    }
    for (int k = 0; k < 16; ++k) {
        r.candidates.push_back(
            Cand(k % 2 ? Family::kAlongY : Family::kAlongX, 12.0 + 0.05 * k, 6.0, 0.4, true));
    }
    r.corners = *CornersFromEdges(r.edges);
    r.found = true;
    return r;
}

void BM_TrackerUpdate(benchmark::State& state) {
    HatchTracker tracker{TrackerConfig{}};
    std::mt19937 rng(1);
    std::vector<CycleResult> cycles;
    for (int k = 0; k < 64; ++k) {
        cycles.push_back(BusyCycle(rng));
    }
    double t = 0.0;
    std::size_t k = 0;
    for (auto _ : state) {
        TrackedHatch out = tracker.Update(cycles[k++ % cycles.size()], t);
        t += 30.0;
        benchmark::DoNotOptimize(out);
    }
}
BENCHMARK(BM_TrackerUpdate);

void BM_FitFullHatch(benchmark::State& state) {
    std::mt19937 rng(2);
    const CycleResult cycle = BusyCycle(rng);
    const KnownSize size = KnownSizeFromConfig(Eigen::Vector2d(23.75, 15.3));
    const FullHatchConfig config;
    for (auto _ : state) {
        FullHatchFit fit = FitFullHatch(cycle, size, config);
        benchmark::DoNotOptimize(fit);
    }
}
BENCHMARK(BM_FitFullHatch);

}  // namespace

BENCHMARK_MAIN();
