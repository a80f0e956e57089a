// The M8 receive chain in one object: framing → decoding → loss tracking → sensor→host clock,
// for live links and replay alike (design.md: "Replay is the same graph with other sources").
// Pure: bytes and their host receive times in, host-stamped DecodedPackets out.
#pragma once

#include <cstdint>
#include <span>

#include "hatch/m8/codec.hpp"
#include "hatch/m8/framer.hpp"
#include "hatch/m8/tracking.hpp"

namespace hatch::m8 {

struct StreamConfig {
    DecoderConfig decoder;
    LossConfig loss;
    ClockConfig clock;
};

struct StreamStats {
    FramerStats framer;     ///< stream-level rejects (garbage, false headers, truncations)
    RejectCounters decode;  ///< packet-level rejects; [kNone] counts decoded packets
    LossStats loss;
    ClockStats clock;
};

class DecodeStream {
  public:
    /// @throw std::invalid_argument from the module configs (names the field).
    explicit DecodeStream(const StreamConfig& config = {})
        : decoder_(config.decoder), loss_(config.loss), clock_(config.clock) {}

    /// Bytes of a TCP stream (live, or a reassembled capture with its capture time as host
    /// time). Calls on_packet(const DecodedPacket&) for each packet decoded, firings stamped.
    template <class OnPacket>
    void FeedBytes(std::span<const uint8_t> bytes, int64_t host_rx_ns, OnPacket&& on_packet) {
        framer_.Feed(bytes,
                     [&](std::span<const uint8_t> p) { FeedPacket(p, host_rx_ns, on_packet); });
    }

    /// One framed packet (TcpClient, UdpReceiver). Returns why it was rejected, or kNone.
    template <class OnPacket>
    Reject FeedPacket(std::span<const uint8_t> packet, int64_t host_rx_ns, OnPacket&& on_packet) {
        const Reject r = decoder_.Decode(packet, packet_);
        if (r != Reject::kNone) {
            return r;
        }
        loss_.Observe(packet_);
        clock_.Stamp(packet_, host_rx_ns);
        on_packet(static_cast<const DecodedPacket&>(packet_));
        return r;
    }

    /// A hole of `bytes` in a reassembled capture: the framer resyncs, the firing spacing
    /// restarts. The loss tracker keeps its continuity, so the stamps count what went missing.
    void NoteGap(uint64_t bytes) {
        framer_.NoteGap(bytes);
        decoder_.Reset();
    }
    /// A new connection: as NoteGap, without a byte count.
    void Reset() {
        framer_.Reset();
        decoder_.Reset();
    }

    /// Per-cycle completeness: BeginCycle at scan start, CycleCompleteness at scan end.
    LossTracker& loss() { return loss_; }
    const ClockEstimator& clock() const { return clock_; }
    StreamStats stats() const {
        return {framer_.stats(), decoder_.counters(), loss_.stats(), clock_.stats()};
    }

  private:
    StreamFramer framer_;
    PacketDecoder decoder_;
    LossTracker loss_;
    ClockEstimator clock_;
    DecodedPacket packet_;
};

}  // namespace hatch::m8
