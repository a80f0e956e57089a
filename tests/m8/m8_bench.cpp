// M8 driver benchmarks: framing + decoding of a type-0x00 stream (target
// ≥ 1 GB/s on one core) and firing → P points (target ≥ 50 M points/s). Reported, never asserted.
#include <benchmark/benchmark.h>

#include <random>
#include <vector>

#include "hatch/m8/codec.hpp"
#include "hatch/m8/encoder.hpp"
#include "hatch/m8/framer.hpp"
#include "hatch/m8/points.hpp"
#include "hatch/m8/stream.hpp"
#include "test_packets.hpp"

namespace {

using namespace hatch;
using namespace hatch::m8;

// 64 consecutive type-00 packets of a 10 Hz spin, distances in range (1-100 m).
std::vector<uint8_t> MakeStream(std::vector<DecodedPacket>* decoded = nullptr) {
    std::mt19937 rng(2024);
    std::uniform_int_distribution<uint32_t> dist(100'000, 10'000'000);
    std::vector<uint8_t> s;
    for (int i = 0; i < 64; ++i) {
        PacketSpec spec =
            testing::RandomSpec(rng, kTypeM8Full, 5, 0, static_cast<uint16_t>(i * 97 % 10400), 2);
        spec.stamp_seconds = 1000;
        spec.stamp_nanoseconds = static_cast<uint32_t>(i) * 928'900u;
        for (auto& f : spec.firings)
            for (auto& r : f.distance_raw)
                for (auto& d : r)
                    d = dist(rng);
        const auto b = testing::Encode(spec);
        s.insert(s.end(), b.begin(), b.end());
        if (decoded != nullptr) {
            DecodedPacket d;
            DecodePacket(b, {}, d);
            decoded->push_back(d);
        }
    }
    return s;
}

void BM_FrameAndDecode00(benchmark::State& state) {
    const auto stream = MakeStream();
    const auto chunk = static_cast<std::size_t>(state.range(0));
    StreamFramer framer;
    PacketDecoder decoder;
    DecodedPacket out;
    uint64_t ok = 0;
    for (auto _ : state) {
        for (std::size_t pos = 0; pos < stream.size(); pos += chunk) {
            const std::size_t n = std::min(chunk, stream.size() - pos);
            framer.Feed(
                std::span<const uint8_t>(stream.data() + pos, n),
                [&](std::span<const uint8_t> p) { ok += decoder.Decode(p, out) == Reject::kNone; });
        }
        benchmark::DoNotOptimize(out);
    }
    state.SetBytesProcessed(state.iterations() * static_cast<int64_t>(stream.size()));
    state.counters["packets_ok"] = static_cast<double>(ok);
}
BENCHMARK(BM_FrameAndDecode00)->Arg(1448)->Arg(65536);

// The whole chain per byte: framing, decoding, loss tracking, clock estimate, host stamps.
void BM_DecodeStream00(benchmark::State& state) {
    const auto stream = MakeStream();
    StreamFramer framer;
    DecodeStream chain;
    int64_t host = 1'000'000'000;
    uint64_t packets = 0;
    for (auto _ : state) {
        for (std::size_t pos = 0; pos < stream.size(); pos += 65536) {
            const std::size_t n = std::min<std::size_t>(65536, stream.size() - pos);
            host += 9'000'000;
            framer.Feed(std::span<const uint8_t>(stream.data() + pos, n),
                        [&](std::span<const uint8_t> packet) {
                            chain.FeedPacket(packet, host, [&](const DecodedPacket& p) {
                                benchmark::DoNotOptimize(p.firings[0].host_time_ns);
                                ++packets;
                            });
                        });
        }
    }
    state.SetBytesProcessed(state.iterations() * static_cast<int64_t>(stream.size()));
    state.counters["packets"] = static_cast<double>(packets);
}
BENCHMARK(BM_DecodeStream00);

void BM_FiringToP(benchmark::State& state) {
    std::vector<DecodedPacket> packets;
    MakeStream(&packets);
    PointConfig cfg;
    cfg.return_selection = static_cast<ReturnSelection>(state.range(0));
    const PointProjector proj(cfg);
    const PtMount mount = PtMount::FromXyzRpy({0.1, 0, -0.2}, {0, 90, 0});
    const Geofence fence{-200, 200, -200, 200, -200, 200};
    std::vector<Eigen::Vector3f> out(PointProjector::kMaxPointsPerFiring);
    PointCounters c;
    double tilt = 0.0;
    for (auto _ : state) {
        for (const auto& p : packets) {
            for (const auto& f : p.firings) {
                // One transform per firing, as the stamping stage does it.
                const TransformPL T = TransformPL::At(mount, 0.0, tilt);
                tilt += 1e-6;
                benchmark::DoNotOptimize(proj.FiringToP(p, f, T, fence, out, c));
            }
        }
    }
    state.SetItemsProcessed(static_cast<int64_t>(c.emitted));
    state.counters["points_per_firing"] =
        static_cast<double>(c.emitted) / static_cast<double>(state.iterations() * 64 * 50);
}
BENCHMARK(BM_FiringToP)->Arg(0)->Arg(3);

void BM_FiringToPFixedTransform(benchmark::State& state) {
    std::vector<DecodedPacket> packets;
    MakeStream(&packets);
    const PointProjector proj;
    const TransformPL T =
        TransformPL::At(PtMount::FromXyzRpy({0.1, 0, -0.2}, {0, 90, 0}), 0.1, 0.2);
    const Geofence fence{-200, 200, -200, 200, -200, 200};
    std::vector<Eigen::Vector3f> out(PointProjector::kMaxPointsPerFiring);
    PointCounters c;
    for (auto _ : state) {
        for (const auto& p : packets) {
            for (const auto& f : p.firings) {
                benchmark::DoNotOptimize(proj.FiringToP(p, f, T, fence, out, c));
            }
        }
    }
    state.SetItemsProcessed(static_cast<int64_t>(c.emitted));
}
BENCHMARK(BM_FiringToPFixedTransform);

}  // namespace

BENCHMARK_MAIN();
