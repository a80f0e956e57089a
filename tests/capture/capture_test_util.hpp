// Shared helpers of the capture tests: M8-like payload, a collecting stream sink, temp files.
#pragma once

#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <random>
#include <string>
#include <vector>

#include "hatch/capture/capture_replay.hpp"
#include "hatch/capture/capture_writer.hpp"

namespace hatch::capture::test {

/// `count` M8-shaped packets of 6632 bytes: signature, size, then seeded random bytes, so that a
/// stream's bytes are known exactly and the signature appears only at packet starts (almost
/// surely; the seed is fixed so the test is reproducible).
inline std::vector<uint8_t> M8Stream(size_t count, uint32_t seed = 0xC0FFEEu) {
    std::mt19937 rng(seed);
    std::vector<uint8_t> out;
    out.reserve(count * 6632);
    for (size_t k = 0; k < count; ++k) {
        const uint8_t header[8] = {0x75, 0xBD, 0x7E, 0x97, 0x00, 0x00, 0x19, 0xE8};  // 6632
        out.insert(out.end(), header, header + 8);
        for (size_t i = 8; i < 6632; ++i)
            out.push_back(static_cast<uint8_t>(rng() & 0x7Fu));
    }
    return out;
}

/// Collects what the replayer hands over.
struct Collector {
    std::vector<uint8_t> bytes;              ///< all kData bytes, all streams, in order
    std::vector<uint64_t> holes;             ///< missing_bytes of each kHole
    std::vector<size_t> hole_at;             ///< bytes.size() when each hole came
    std::vector<StreamEvent> opens, closes;  ///< (bytes span cleared)
    std::vector<std::vector<uint8_t>> datagrams;
    std::vector<ModbusExchange> exchanges;

    CaptureSinks Sinks() {
        CaptureSinks s;
        s.on_m8_stream = [this](const StreamEvent& ev) {
            StreamEvent copy = ev;
            copy.bytes = {};
            switch (ev.kind) {
                case StreamEvent::Kind::kData:
                    bytes.insert(bytes.end(), ev.bytes.begin(), ev.bytes.end());
                    break;
                case StreamEvent::Kind::kHole:
                    holes.push_back(ev.missing_bytes);
                    hole_at.push_back(bytes.size());
                    break;
                case StreamEvent::Kind::kOpen:
                    opens.push_back(copy);
                    break;
                case StreamEvent::Kind::kClose:
                    closes.push_back(copy);
                    break;
            }
        };
        s.on_m8_datagram = [this](const Datagram& d) {
            datagrams.emplace_back(d.payload.begin(), d.payload.end());
        };
        s.on_modbus = [this](const ModbusExchange& ex) { exchanges.push_back(ex); };
        return s;
    }
};

/// Reads a capture image fully through the replayer.
inline ReplaySummary Replay(std::span<const uint8_t> image,
                            Collector& out,
                            const CaptureReplayConfig& config = {},
                            CaptureStats* stats = nullptr) {
    CaptureFileReader reader = CaptureFileReader::FromMemory(image);
    CaptureReplayer replayer(config, out.Sinks());
    const ReplaySummary s = replayer.Run(reader);
    if (stats != nullptr)
        *stats = replayer.stats();
    return s;
}

/// The usual M8 endpoints: the sensor serves on 4141, the crane PC is the client.
inline Endpoint M8Server() {
    return {Ipv4(10, 0, 0, 20), 4141, {0x00, 0x0A, 0x35, 0, 0, 0x14}};
}
inline Endpoint M8Client() {
    return {Ipv4(10, 0, 0, 1), 50123, {0x02, 0, 0, 0, 0, 0x01}};
}
inline Endpoint PtServer() {
    return {Ipv4(10, 0, 0, 30), 502, {0x00, 0x0B, 0, 0, 0, 0x1E}};
}
inline Endpoint PtClient() {
    return {Ipv4(10, 0, 0, 1), 40000, {0x02, 0, 0, 0, 0, 0x01}};
}

/// A unique path under the temp dir, removed by the destructor.
struct TempPath {
    std::string path;
    explicit TempPath(const std::string& suffix) {
        static int counter = 0;
        const char* dir = std::getenv("TMPDIR");
        path = std::string(dir != nullptr ? dir : "/tmp") + "/hatch_capture_" +
               std::to_string(::getpid()) + "_" + std::to_string(counter++) + suffix;
    }
    ~TempPath() { std::remove(path.c_str()); }
};

}  // namespace hatch::capture::test
