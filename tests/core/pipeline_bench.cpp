// Speed and memory of the core: ingest rate for a realistic stream and the worst case,
// the one-bit-per-point bound, Finish() latency percentiles, and memory per configuration.
#include "hatch/estimator.hpp"
#include "hatch/pipeline.hpp"
#include "hatch/track_window.hpp"

#include "synthetic_hatch.hpp"

#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <memory>
#include <numbers>
#include <optional>
#include <random>
#include <vector>

namespace {

using hatch::HatchPipeline;
using hatch::PipelineConfig;

// A scan-like stream: the paper's hatch with 2 cm noise, every surface sample repeated the way
// successive scanlines revisit the same voxels, in sweep order (along x, as a tilt swipe).
// `cargo_below_m`: how far below the coaming the cargo stands (0: the default 8 m).
std::vector<Eigen::Vector3f> SweptHatch(double cargo_below_m) {
    hatch::test::SyntheticHatch h;
    h.yaw_rad = 0.02;
    h.noise_m = 0.02;
    h.spacing_m = 0.02;
    if (cargo_below_m > 0.0) {
        h.cargo_m = h.coaming_top_m + cargo_below_m;
    }
    std::vector<Eigen::Vector3f> base = h.Points(3);
    std::sort(base.begin(), base.end(), [](const auto& a, const auto& b) { return a.x() < b.x(); });
    return base;
}
const std::vector<Eigen::Vector3f>& RealisticStream() {
    static const std::vector<Eigen::Vector3f> pts = SweptHatch(0.0);
    return pts;
}
// The same hatch filled to 0.3 m below its coaming: no wall reaches b_e, so the scan end
// searches the deep images, finds no hatch, and searches the shallow ones.
const std::vector<Eigen::Vector3f>& ShallowStream() {
    static const std::vector<Eigen::Vector3f> pts = SweptHatch(0.3);
    return pts;
}

// The pipeline without the shallow images, to show what they cost.
PipelineConfig DeepOnly() {
    PipelineConfig c;
    c.shallow_wall_depth_m = 0.0;
    return c;
}

// Every point in a new voxel: uniform over the geofence (≈ 97 % new at this count).
const std::vector<Eigen::Vector3f>& RandomStream() {
    static const std::vector<Eigen::Vector3f> pts = [] {
        const PipelineConfig c;
        std::mt19937 rng(11);
        std::uniform_real_distribution<float> x(static_cast<float>(c.geofence.x_min_m),
                                                static_cast<float>(c.geofence.x_max_m));
        std::uniform_real_distribution<float> y(static_cast<float>(c.geofence.y_min_m),
                                                static_cast<float>(c.geofence.y_max_m));
        std::uniform_real_distribution<float> z(static_cast<float>(c.geofence.z_min_m),
                                                static_cast<float>(c.geofence.z_max_m));
        std::vector<Eigen::Vector3f> v(4'000'000);
        for (auto& p : v) {
            p = {x(rng), y(rng), z(rng)};
        }
        return v;
    }();
    return pts;
}

void Ingest(benchmark::State& state,
            const std::vector<Eigen::Vector3f>& pts,
            const PipelineConfig& config = {}) {
    HatchPipeline p{config};
    // A packet's worth of points per call, as the stamping stage hands them over.
    constexpr std::size_t kBatch = 400;
    for (auto _ : state) {
        state.PauseTiming();
        p.Reset();
        state.ResumeTiming();
        for (std::size_t i = 0; i < pts.size(); i += kBatch) {
            p.AddPoints({pts.data() + i, std::min(kBatch, pts.size() - i)});
        }
        benchmark::DoNotOptimize(p.counters().voxels_set);
    }
    state.SetItemsProcessed(state.iterations() * static_cast<int64_t>(pts.size()));
    state.counters["new_voxel_frac"] =
        static_cast<double>(p.counters().voxels_set) / static_cast<double>(pts.size());
    state.counters["points"] = static_cast<double>(pts.size());
}

void BM_IngestRealistic(benchmark::State& s) {
    Ingest(s, RealisticStream());
}
void BM_IngestWorstCase(benchmark::State& s) {
    Ingest(s, RandomStream());
}
void BM_IngestRealisticDeepOnly(benchmark::State& s) {
    Ingest(s, RealisticStream(), DeepOnly());
}
void BM_IngestWorstCaseDeepOnly(benchmark::State& s) {
    Ingest(s, RandomStream(), DeepOnly());
}

// Passes over a stream three times, as a scan revisits voxels: the steady state of a scan.
void BM_IngestRealisticRevisits(benchmark::State& state) {
    const auto& pts = RealisticStream();
    HatchPipeline p{PipelineConfig{}};
    for (auto _ : state) {
        state.PauseTiming();
        p.Reset();
        p.AddPoints(pts);
        state.ResumeTiming();
        p.AddPoints(pts);
        p.AddPoints(pts);
    }
    state.SetItemsProcessed(state.iterations() * 2 * static_cast<int64_t>(pts.size()));
}

// The simplest physical bound: the same index arithmetic, then set one bit, nothing else.
void OneBit(benchmark::State& state, const std::vector<Eigen::Vector3f>& pts) {
    const PipelineConfig c;
    const uint32_t nx = 800, ny = 600, nz = 320;
    std::vector<uint64_t> bits(static_cast<std::size_t>(nx) * ny * nz / 64 + 1, 0);
    const float lx = static_cast<float>(c.geofence.x_min_m),
                ly = static_cast<float>(c.geofence.y_min_m),
                lz = static_cast<float>(c.geofence.z_min_m), inv = 20.0F;
    for (auto _ : state) {
        for (const auto& p : pts) {
            const auto m = static_cast<uint32_t>((p.x() - lx) * inv);
            const auto n = static_cast<uint32_t>((p.y() - ly) * inv);
            const auto q = static_cast<uint32_t>((p.z() - lz) * inv);
            if (m < nx && n < ny && q < nz) {
                const std::size_t i = (static_cast<std::size_t>(m) * ny + n) * nz + q;
                bits[i >> 6] |= uint64_t{1} << (i & 63U);
            }
        }
        benchmark::DoNotOptimize(bits.data());
        benchmark::ClobberMemory();
    }
    state.SetItemsProcessed(state.iterations() * static_cast<int64_t>(pts.size()));
}
void BM_BoundOneBitRealistic(benchmark::State& s) {
    OneBit(s, RealisticStream());
}
void BM_BoundOneBitWorstCase(benchmark::State& s) {
    OneBit(s, RandomStream());
}

// Finish(): Google Benchmark reports the mean; the per-call times give median and p99.
void BM_Finish(benchmark::State& state) {
    HatchPipeline p{PipelineConfig{}};
    p.Reset();
    p.AddPoints(RealisticStream());
    std::vector<double> us;
    for (auto _ : state) {
        const auto t0 = std::chrono::steady_clock::now();
        hatch::CycleResult r = p.Finish();
        const auto t1 = std::chrono::steady_clock::now();
        benchmark::DoNotOptimize(r.found);
        us.push_back(std::chrono::duration<double, std::micro>(t1 - t0).count());
    }
    state.counters["first_us"] = us.front();  // a fresh pipeline's first Finish()
    std::sort(us.begin(), us.end());
    state.counters["median_us"] = us[us.size() / 2];
    state.counters["p99_us"] = us[std::min(us.size() - 1, us.size() * 99 / 100)];
    state.counters["max_us"] = us.back();
    const hatch::CycleResult r = p.Finish();
    state.counters["found"] = r.found ? 1 : 0;
    state.counters["candidates"] = static_cast<double>(r.candidates.size());
    state.counters["pixels"] = static_cast<double>(r.counters.pixels_x + r.counters.pixels_y);
}

// Finish() with the track's window (track_window.hpp): the walls of the stream's hatch
// as a settled track predicts them; the first call of a fresh pipeline reported apart
// (first_us), since T2's outliers were first cycles.
void BM_FinishTrack(benchmark::State& state) {
    HatchPipeline p{PipelineConfig{}};
    p.Reset();
    p.AddPoints(RealisticStream());
    hatch::test::SyntheticHatch h;
    h.yaw_rad = 0.02;
    hatch::PredictedWalls w;
    const double c = std::cos(h.yaw_rad), sn = std::sin(h.yaw_rad);
    const double d_x = h.centre_m.x() * c + h.centre_m.y() * sn;
    const double d_y = -h.centre_m.x() * sn + h.centre_m.y() * c;
    w.lines = {hatch::Line{d_x - h.length_x_m / 2, h.yaw_rad},
               hatch::Line{d_x + h.length_x_m / 2, h.yaw_rad},
               hatch::Line{d_y - h.width_y_m / 2, h.yaw_rad + std::numbers::pi / 2},
               hatch::Line{d_y + h.width_y_m / 2, h.yaw_rad + std::numbers::pi / 2}};
    w.sigma_rho_m.fill(0.003);
    w.sigma_theta_rad.fill(0.0003);
    w.along_m = {d_y, d_y, -d_x, -d_x};
    w.size_m = {h.length_x_m, h.width_y_m};
    w.confidence = 0.9;
    const std::optional<hatch::PredictedWalls> prediction = w;
    std::vector<double> us;
    for (auto _ : state) {
        const auto t0 = std::chrono::steady_clock::now();
        hatch::WindowedCycle r = hatch::FinishWithTrack(p, prediction);
        const auto t1 = std::chrono::steady_clock::now();
        benchmark::DoNotOptimize(r.result.found);
        us.push_back(std::chrono::duration<double, std::micro>(t1 - t0).count());
    }
    const double first = us.front();
    std::sort(us.begin(), us.end());
    state.counters["first_us"] = first;
    state.counters["median_us"] = us[us.size() / 2];
    state.counters["p99_us"] = us[std::min(us.size() - 1, us.size() * 99 / 100)];
    const hatch::WindowedCycle r = hatch::FinishWithTrack(p, prediction);
    state.counters["found"] = r.result.found ? 1 : 0;
    state.counters["narrowed"] = r.use == hatch::HoughWindowUse::kTrack ? 1 : 0;
    state.counters["candidates"] = static_cast<double>(r.result.candidates.size());
}

// The whole scan end as the daemon runs it (estimator.hpp, inside T2): lines, acceptance, edges,
// the rectangle, the tracker and the answer. `tracked`: a settled track (four earlier scans of
// the same stream, 30 s apart), so the narrowed search runs; otherwise every call is the first
// cycle of a fresh estimator (the full search, no track).
void EstimateBench(benchmark::State& state,
                   bool tracked,
                   const std::vector<Eigen::Vector3f>& stream = RealisticStream()) {
    const PipelineConfig pc;
    HatchPipeline p{pc};
    p.Reset();
    p.AddPoints(stream);
    std::unique_ptr<hatch::HatchEstimator> est;
    double t_s = 0.0;
    auto fresh = [&] {
        est = std::make_unique<hatch::HatchEstimator>(hatch::EstimatorConfig{}, pc);
        t_s = 0.0;
        for (int k = 0; tracked && k < 4; ++k) {
            (void)est->Estimate(p, {t_s += 30.0, true, {}});
        }
    };
    fresh();
    std::vector<double> us;
    hatch::HatchEstimate last;
    for (auto _ : state) {
        if (!tracked) {
            state.PauseTiming();
            fresh();
            state.ResumeTiming();
        }
        const auto t0 = std::chrono::steady_clock::now();
        last = est->Estimate(p, {t_s += 30.0, true, {}});
        const auto t1 = std::chrono::steady_clock::now();
        benchmark::DoNotOptimize(last.result.valid);
        us.push_back(std::chrono::duration<double, std::micro>(t1 - t0).count());
    }
    std::sort(us.begin(), us.end());
    state.counters["median_us"] = us[us.size() / 2];
    state.counters["p99_us"] = us[std::min(us.size() - 1, us.size() * 99 / 100)];
    state.counters["valid"] = last.result.valid ? 1 : 0;
    state.counters["narrowed"] = last.hough_window == hatch::HoughWindowUse::kTrack ? 1 : 0;
    state.counters["shallow"] = last.measurement.wall_tier == hatch::WallTier::kShallow ? 1 : 0;
}
void BM_EstimateFirstCycle(benchmark::State& state) {
    EstimateBench(state, false);
}
void BM_EstimateTracked(benchmark::State& state) {
    EstimateBench(state, true);
}
void BM_EstimateFirstCycleShallow(benchmark::State& state) {
    EstimateBench(state, false, ShallowStream());
}
void BM_EstimateTrackedShallow(benchmark::State& state) {
    EstimateBench(state, true, ShallowStream());
}

void BM_Reset(benchmark::State& state) {
    HatchPipeline p{PipelineConfig{}};
    for (auto _ : state) {
        state.PauseTiming();
        p.AddPoints(RealisticStream());
        state.ResumeTiming();
        p.Reset();
    }
}

// Memory for all grids, images and accumulators: by cell size (40 × 30 × 16 m) and by geofence.
void BM_Memory(benchmark::State& state) {
    PipelineConfig c;
    c.cell_size_m = static_cast<double>(state.range(0)) / 1000.0;
    const double scale = static_cast<double>(state.range(1)) / 100.0;
    c.geofence = {-20 * scale, 20 * scale, -15 * scale, 15 * scale, 20, 20 + 16 * scale};
    c.memory_budget_bytes = std::size_t{1} << 34;
    for (auto _ : state) {
        benchmark::DoNotOptimize(HatchPipeline::MemoryFor(c));
    }
    state.counters["MiB"] = static_cast<double>(HatchPipeline::MemoryFor(c)) / (1 << 20);
}

}  // namespace

BENCHMARK(BM_IngestRealistic)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_IngestRealisticRevisits)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_IngestWorstCase)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_IngestRealisticDeepOnly)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_IngestWorstCaseDeepOnly)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_BoundOneBitRealistic)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_BoundOneBitWorstCase)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Finish)->Unit(benchmark::kMicrosecond)->Iterations(300);
BENCHMARK(BM_FinishTrack)->Unit(benchmark::kMicrosecond)->Iterations(300);
BENCHMARK(BM_EstimateFirstCycle)->Unit(benchmark::kMicrosecond)->Iterations(100);
BENCHMARK(BM_EstimateTracked)->Unit(benchmark::kMicrosecond)->Iterations(300);
BENCHMARK(BM_EstimateFirstCycleShallow)->Unit(benchmark::kMicrosecond)->Iterations(100);
BENCHMARK(BM_EstimateTrackedShallow)->Unit(benchmark::kMicrosecond)->Iterations(300);
BENCHMARK(BM_Reset)->Unit(benchmark::kMicrosecond)->Iterations(20);
BENCHMARK(BM_Memory)->ArgsProduct({{25, 50, 100}, {50, 100, 150}})->Iterations(1);
BENCHMARK_MAIN();
