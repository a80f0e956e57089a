// The M8 receive chain in one object: decoding → loss tracking → sensor→host clock, for live
// links, replay and `hatchd decode` alike, so replay decodes exactly as a live run would. The
// scan engine owns one; decode runs one and stops before the PT track. Framing
// is not in it: it stays where the bytes arrive (TcpClient and UdpReceiver live, one framer per
// captured TCP stream in replay and decode), since a capture may carry several connections at
// once while the chain's loss and clock state belong to the one sensor.
// Pure: framed packets and their host receive times in, host-stamped DecodedPackets out.
#pragma once

#include <cstdint>
#include <span>

#include "hatch/m8/codec.hpp"
#include "hatch/m8/tracking.hpp"

namespace hatch::m8 {

struct StreamConfig {
    DecoderConfig decoder;
    LossConfig loss;
    ClockConfig clock;
};

struct StreamStats {
    RejectCounters decode;  ///< packet-level rejects; [kNone] counts decoded packets
    LossStats loss;
    ClockStats clock;
};

/// What the chain learnt of an accepted packet besides its firings.
struct Arrival {
    /// Packets the stamps say were lost just before this one (0 normally).
    uint64_t missing_before = 0;
    /// The sensor's time base changed at this packet (a reboot, a GPS lock).
    bool clock_jump = false;
};

class DecodeStream {
  public:
    /// @throw std::invalid_argument from the module configs (names the field).
    explicit DecodeStream(const StreamConfig& config = {})
        : decoder_(config.decoder), loss_(config.loss), clock_(config.clock) {}

    /// One framed packet, decoded into `out` (the caller's storage, so that a queue of packets
    /// waiting for their PT angles is filled in place), its loss observed and every firing
    /// given its host time. Returns why it was rejected (counted; `out` is then unspecified and
    /// nothing else changed), or kNone.
    Reject Decode(std::span<const uint8_t> packet,
                  int64_t host_rx_ns,
                  DecodedPacket& out,
                  Arrival& arrival) {
        const Reject r = decoder_.Decode(packet, out);
        if (r != Reject::kNone) {
            return r;
        }
        arrival.missing_before = loss_.Observe(out);
        arrival.clock_jump = clock_.Stamp(out, host_rx_ns) == ClockEstimator::Event::kJump;
        return r;
    }

    /// As Decode, into the chain's own packet: calls on_packet(const DecodedPacket&) when it
    /// was accepted.
    template <class OnPacket>
    Reject FeedPacket(std::span<const uint8_t> packet, int64_t host_rx_ns, OnPacket&& on_packet) {
        Arrival arrival;
        const Reject r = Decode(packet, host_rx_ns, packet_, arrival);
        if (r == Reject::kNone) {
            on_packet(static_cast<const DecodedPacket&>(packet_));
        }
        return r;
    }

    /// Data was lost before the next packet (a hole in a capture, a new connection): the
    /// firing spacing is measured afresh. The loss tracker keeps its continuity, so the next
    /// packet's stamp counts what went missing.
    void NoteGap() { decoder_.Reset(); }

    /// Per-cycle completeness: BeginCycle at scan start, CycleCompleteness at scan end.
    LossTracker& loss() { return loss_; }
    const ClockEstimator& clock() const { return clock_; }
    StreamStats stats() const { return {decoder_.counters(), loss_.stats(), clock_.stats()}; }

  private:
    PacketDecoder decoder_;
    LossTracker loss_;
    ClockEstimator clock_;
    DecodedPacket packet_;
};

}  // namespace hatch::m8
