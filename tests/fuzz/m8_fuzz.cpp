// libFuzzer target for the M8 framer + codec + point stage. The input is
// split into chunks by its own bytes so that splits, garbage and gaps are all explored:
//   byte 0: chunking seed; then the stream. Every framed packet is decoded, and decoded
//   packets run through the point stage and the loss/clock trackers. Each packet is also
//   decoded through the datagram path, and the whole input is parsed as a deviceInfo reply.
//   Nothing may crash, hang or read out of bounds.
#include <cstddef>
#include <cstdint>
#include <span>

#include "hatch/m8/codec.hpp"
#include "hatch/m8/device_info.hpp"
#include "hatch/m8/framer.hpp"
#include "hatch/m8/points.hpp"
#include "hatch/m8/tracking.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, std::size_t size) {
    using namespace hatch::m8;
    if (size == 0) {
        return 0;
    }
    static const PointProjector proj = [] {
        PointConfig c;
        c.return_selection = ReturnSelection::kAll;
        return PointProjector(c);
    }();
    const hatch::TransformPL T;
    const hatch::Geofence fence{-100, 100, -100, 100, -100, 100};
    DecoderConfig dcfg;
    dcfg.return_selection = static_cast<ReturnSelection>(data[0] & 3u);
    PacketDecoder decoder(dcfg);
    LossTracker loss;
    ClockEstimator clock;
    StreamFramer framer;
    DatagramFramer datagrams;
    DecodedPacket pkt;
    std::array<Eigen::Vector3f, PointProjector::kMaxPointsPerFiring> pts;
    std::array<LPoint, PointProjector::kMaxPointsPerFiring> lpts;
    PointCounters counters;
    int64_t host = 1'000'000'000;
    auto on_packet = [&](std::span<const uint8_t> p) {
        datagrams.Accept(p);
        if (decoder.Decode(p, pkt) != Reject::kNone) {
            return;
        }
        loss.Observe(pkt);
        host += 928'900;
        clock.Stamp(pkt, host);
        for (const Firing& f : pkt.firings) {
            proj.FiringToP(pkt, f, T, fence, pts, counters);
            proj.FiringToL(pkt, f, lpts, counters);
        }
    };
    const uint8_t seed = data[0];
    std::size_t pos = 1;
    std::size_t step = 1 + (seed >> 2);
    while (pos < size) {
        const std::size_t n = std::min(step * 37 % 9000 + 1, size - pos);
        framer.Feed(std::span<const uint8_t>(data + pos, n), on_packet);
        pos += n;
        step = step * 5 + 3;
        if ((seed & 0x80u) != 0 && step % 7 == 0) {
            framer.NoteGap(step % 100);
        }
    }
    // The whole input as one buffer and as one datagram, too.
    DecodePacket(std::span<const uint8_t>(data + 1, size - 1), dcfg, pkt);
    datagrams.Accept(std::span<const uint8_t>(data + 1, size - 1));
    // And as a deviceInfo HTTP reply (§6): the parser must stay inside the text.
    ParseDeviceInfoHttp(std::string_view(reinterpret_cast<const char*>(data), size));
    return 0;
}
