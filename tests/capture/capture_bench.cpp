// Read + reassemble throughput on an M8-like TCP capture: one 12 s crane
// cycle at ~1077 packets/s (~90 MB), generated in memory once. Target: >= 1 GB/s of capture.
#include <benchmark/benchmark.h>

#include <fstream>

#include "capture_test_util.hpp"

namespace hatch::capture {
namespace {

const std::vector<uint8_t>& Capture(FileFormat format) {
    static std::vector<uint8_t> images[3];
    std::vector<uint8_t>& img = images[static_cast<int>(format)];
    if (img.empty()) {
        CaptureWriterConfig cfg;
        cfg.format = format;
        CaptureFileWriter w = CaptureFileWriter::InMemory(cfg);
        const std::vector<uint8_t> packets = test::M8Stream(64);  // reused round robin
        TcpStreamWriter tcp(w, test::M8Client(), test::M8Server());
        const int64_t t0 = 1'700'000'000'000'000'000;
        tcp.Open(t0);
        for (int k = 0; k < 12 * 1077; ++k) {
            const auto at = static_cast<size_t>(k % 64) * 6632;
            tcp.Send(t0 + int64_t{k} * 928'505,
                     std::span<const uint8_t>(packets).subspan(at, 6632));
        }
        tcp.Close(t0 + 12'000'000'000);
        img = w.bytes();
    }
    return img;
}

void Run(benchmark::State& state, FileFormat format, bool checksums) {
    const std::vector<uint8_t>& img = Capture(format);
    CaptureReplayConfig cfg;
    cfg.verify_transport_checksums = checksums;
    uint64_t delivered = 0;
    for (auto _ : state) {
        CaptureSinks sinks;
        sinks.on_m8_stream = [&delivered](const StreamEvent& ev) { delivered += ev.bytes.size(); };
        CaptureFileReader reader = CaptureFileReader::FromMemory(img);
        CaptureReplayer replayer(cfg, std::move(sinks));
        benchmark::DoNotOptimize(replayer.Run(reader));
    }
    state.SetBytesProcessed(static_cast<int64_t>(state.iterations()) *
                            static_cast<int64_t>(img.size()));
    state.counters["capture_MB"] = static_cast<double>(img.size()) / 1e6;
    state.counters["m8_MB_per_iter"] =
        static_cast<double>(delivered) / 1e6 / static_cast<double>(state.iterations());
}

void BM_ReplayPcapng(benchmark::State& s) {
    Run(s, FileFormat::kPcapng, true);
}
void BM_ReplayPcapngNoChecksum(benchmark::State& s) {
    Run(s, FileFormat::kPcapng, false);
}
void BM_ReplayPcapNano(benchmark::State& s) {
    Run(s, FileFormat::kPcapNano, true);
}

/// The same from a file (page cache warm): adds the read(2) copies of the file reader.
void BM_ReplayPcapngFile(benchmark::State& state) {
    const std::vector<uint8_t>& img = Capture(FileFormat::kPcapng);
    test::TempPath path(".pcapng");
    std::ofstream(path.path, std::ios::binary)
        .write(reinterpret_cast<const char*>(img.data()), static_cast<std::streamsize>(img.size()));
    for (auto _ : state) {
        CaptureFileReader reader = CaptureFileReader::Open(path.path);
        CaptureReplayer replayer({}, {});
        benchmark::DoNotOptimize(replayer.Run(reader));
    }
    state.SetBytesProcessed(static_cast<int64_t>(state.iterations()) *
                            static_cast<int64_t>(img.size()));
}

BENCHMARK(BM_ReplayPcapng)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_ReplayPcapngNoChecksum)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_ReplayPcapNano)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_ReplayPcapngFile)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace hatch::capture

BENCHMARK_MAIN();
