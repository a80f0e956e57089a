// libFuzzer target for the capture reader and everything behind it: the
// reader never crashes and never reads outside its input (ASan/UBSan watch).
//
// Input: first byte even → the rest is a capture file image; odd → the rest is a sequence of
// frames [link-type index u8][length u16 LE][bytes], fed straight to the decoder and the
// reassemblers (deeper coverage than through the file framing).
#include <cstddef>
#include <cstdint>
#include <span>

#include "hatch/capture/capture_replay.hpp"

namespace {

constexpr uint32_t kLinkTypes[] = {0, 1, 101, 108, 113, 228, 276, 147};

hatch::capture::CaptureSinks Sinks(uint64_t& sum) {
    hatch::capture::CaptureSinks s;
    // Touch every handed-over byte so a span outside its buffer is caught.
    const auto touch = [&sum](std::span<const uint8_t> b) {
        for (uint8_t v : b)
            sum += v;
    };
    s.on_m8_stream = [touch, &sum](const hatch::capture::StreamEvent& ev) {
        touch(ev.bytes);
        sum += ev.missing_bytes;
    };
    s.on_m8_datagram = [touch](const hatch::capture::Datagram& d) { touch(d.payload); };
    s.on_modbus = [&sum](const hatch::capture::ModbusExchange& e) {
        for (uint16_t r : e.registers)
            sum += r;
    };
    return s;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    if (size == 0)
        return 0;
    uint64_t sum = 0;
    hatch::capture::CaptureReplayConfig cfg;
    cfg.tcp.max_held_bytes = 64 * 1024;  // small bounds reach the eviction paths quickly
    cfg.max_flows = 8;
    cfg.defrag.max_datagrams = 4;
    const std::span<const uint8_t> in(data + 1, size - 1);
    hatch::capture::CaptureReplayer replayer(cfg, Sinks(sum));
    if ((data[0] & 1u) == 0) {
        hatch::capture::FileReaderConfig rc;
        rc.max_block_bytes = 1u << 20;
        auto reader = hatch::capture::CaptureFileReader::FromMemory(in, rc);
        replayer.Run(reader);
    } else {
        size_t off = 0;
        int64_t t = 0;
        while (off + 3 <= in.size()) {
            const uint32_t link = kLinkTypes[in[off] % std::size(kLinkTypes)];
            const size_t len =
                static_cast<size_t>(in[off + 1]) | (static_cast<size_t>(in[off + 2]) << 8);
            off += 3;
            const size_t n = len < in.size() - off ? len : in.size() - off;
            t += static_cast<int64_t>(in[off - 3]) * 10'000'000;  // time moves with the input
            replayer.ProcessFrame(t, link, in.subspan(off, n), static_cast<uint32_t>(n));
            off += n;
        }
        replayer.Finish();
    }
    return sum == 0xFFFFFFFFFFFFFFFFull ? 1 : 0;  // keeps `sum` alive
}
