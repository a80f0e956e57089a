// Pure hot paths: the angle-track query per firing, sample insertion, register decode.
#include <benchmark/benchmark.h>

#include <array>
#include <cmath>
#include <numbers>
#include <random>

#include "hatch/pt/angle_track.hpp"
#include "hatch/pt/register_map.hpp"

namespace hatch::pt {
namespace {

constexpr std::int64_t kMs = 1'000'000;

AngleTrack FullTrack() {
    AngleTrack track;  // 1024 samples at 50 Hz: 20 s
    for (int i = 0; i < 1024; ++i) {
        const double s = i * 0.02;
        track.Insert({i * 20 * kMs, std::fmod(8.0 * s, 360.0) * std::numbers::pi / 180.0,
                      0.3 * std::sin(0.4 * s), 50'000, 0});
    }
    return track;
}

// Firings arrive in time order: an M8 firing every ~56 µs (one per 1/3 of a 0.17 deg step at
// 10 Hz), so consecutive queries hit the same bracket.
void BM_TrackQuerySequential(benchmark::State& state) {
    const AngleTrack track = FullTrack();
    std::int64_t t = 1'000 * kMs;
    double sink = 0.0;
    for (auto _ : state) {
        const AngleQuery q = track.Query(t, std::numeric_limits<std::int64_t>::max());
        sink += q.pan_rad;
        t += 56'000;
        if (t > 20'000 * kMs)
            t = 1'000 * kMs;
    }
    benchmark::DoNotOptimize(sink);
}
BENCHMARK(BM_TrackQuerySequential);

void BM_TrackQueryRandom(benchmark::State& state) {
    const AngleTrack track = FullTrack();
    std::mt19937_64 rng(1);
    std::uniform_int_distribution<std::int64_t> when(0, 20'000 * kMs);
    std::array<std::int64_t, 4096> times{};
    for (auto& t : times)
        t = when(rng);
    std::size_t i = 0;
    double sink = 0.0;
    for (auto _ : state) {
        sink += track.Query(times[i++ & 4095], std::numeric_limits<std::int64_t>::max()).tilt_rad;
    }
    benchmark::DoNotOptimize(sink);
}
BENCHMARK(BM_TrackQueryRandom);

void BM_TrackInsert(benchmark::State& state) {
    AngleTrack track;
    std::int64_t t = 0;
    for (auto _ : state) {
        t += 20 * kMs;
        benchmark::DoNotOptimize(track.Insert({t, 0.1, 0.2, 50'000, 0}));
    }
}
BENCHMARK(BM_TrackInsert);

void BM_DecodeDefaultBlock(benchmark::State& state) {
    const RegisterMap map(DefaultRegisterMapConfig());
    const std::array<std::uint16_t, 5> regs = {0x0000, 12345, 0xFFFF, 0xFD12, 0x0005};
    for (auto _ : state) {
        PtReading r;
        benchmark::DoNotOptimize(map.Decode(Table::kHolding, 0, regs, r));
        benchmark::DoNotOptimize(r);
    }
}
BENCHMARK(BM_DecodeDefaultBlock);

}  // namespace
}  // namespace hatch::pt

BENCHMARK_MAIN();
