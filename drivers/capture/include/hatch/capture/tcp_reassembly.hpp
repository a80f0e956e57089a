// TCP byte-stream reassembly of one direction of one connection: what
// the receiving application would have read, plus explicit holes where the capture lost bytes,
// so the M8 framer resyncs on the packet signature after them (docs/m8-wire.md "Transport").
#pragma once

#include <cstdint>
#include <functional>
#include <span>
#include <vector>

#include "hatch/capture/handoff.hpp"

namespace hatch::capture {

/// Bounds on what is held back waiting for a missing segment (retransmissions after an RTO
/// arrive ~200 ms+ later, so the default waits longer than that).
struct TcpReassemblyConfig {
    uint32_t max_held_bytes = 4u << 20;   ///< out-of-order bytes held per stream
    uint32_t max_held_segments = 4096;    ///< out-of-order segments held per stream
    int64_t max_hold_ns = 1'000'000'000;  ///< oldest held segment age before the hole is given up
};

struct TcpReassemblyStats {
    uint64_t segments = 0;  ///< segments with payload, SYN, FIN or RST
    uint64_t bytes_delivered = 0;
    uint64_t retransmissions = 0;  ///< segments whose bytes were all delivered already
    uint64_t overlap_bytes = 0;    ///< bytes trimmed off segments that partly repeated old data
    uint64_t out_of_order = 0;     ///< segments held because an earlier one was missing
    uint64_t holes = 0;
    uint64_t hole_bytes = 0;
    uint64_t holes_acked = 0;  ///< holes given up at once: the peer's ACK covered them
    uint64_t after_close = 0;  ///< data after FIN/RST, ignored
};

/// One direction of a TCP connection. Events go to a callback; the kData spans point into the
/// segment given to Add (zero copy) or into the held buffer.
class TcpStreamReassembler {
  public:
    using Sink = std::function<void(const StreamEvent&)>;

    TcpStreamReassembler(const TcpReassemblyConfig& config,
                         uint32_t stream_id,
                         const FlowEnds& ends,
                         TcpReassemblyStats* stats);

    /// One segment of this direction: sequence number, flags (TcpSegment::k*), payload.
    void Add(int64_t time_ns,
             uint32_t seq,
             uint8_t flags,
             std::span<const uint8_t> payload,
             const Sink& sink);
    /// Gives up on holes whose held data is older than max_hold_ns.
    void Expire(int64_t now_ns, const Sink& sink);
    /// The receiver acknowledged everything before `ack`: a hole before held data that the ACK
    /// covers reached the receiving host and was lost by the capture alone (tcpdump's "dropped
    /// by kernel"). No retransmission will fill it: it is given up at once rather than holding
    /// the data behind it (for max_hold_ns, by when the scan it belongs to is over).
    void OnPeerAck(int64_t time_ns, uint32_t ack, const Sink& sink);
    /// End of capture: delivers what is held (reporting the holes before it) and closes.
    void Finish(int64_t time_ns, const Sink& sink);

    bool open() const { return state_ == State::kOpen; }
    bool closed() const { return state_ == State::kClosed; }
    uint32_t held_bytes() const { return held_bytes_; }
    uint32_t stream_id() const { return stream_id_; }

  private:
    enum class State : uint8_t { kIdle, kOpen, kClosed };
    struct Held {
        uint32_t seq;
        int64_t time_ns;
        std::vector<uint8_t> bytes;
    };

    StreamEvent Event(StreamEvent::Kind kind, int64_t time_ns) const;
    void Open(int64_t time_ns, bool mid_stream, const Sink& sink);
    void Close(int64_t time_ns, bool reset, const Sink& sink, bool end_of_capture = false);
    /// Delivers bytes starting at `seq`, trimming what was already delivered.
    void Deliver(int64_t time_ns, uint32_t seq, std::span<const uint8_t> bytes, const Sink& sink);
    void DrainHeld(const Sink& sink);
    /// Skips to the first held segment, reporting the hole before it.
    void SkipToHeld(int64_t time_ns, const Sink& sink);
    void Hold(int64_t time_ns, uint32_t seq, std::span<const uint8_t> bytes);
    void CheckFin(int64_t time_ns, const Sink& sink);

    TcpReassemblyConfig cfg_;
    uint32_t stream_id_;
    FlowEnds ends_;
    TcpReassemblyStats* stats_;
    State state_ = State::kIdle;
    uint32_t next_seq_ = 0;
    bool fin_seen_ = false;
    uint32_t fin_seq_ = 0;
    std::vector<Held> held_;  ///< sorted by sequence relative to next_seq_
    uint32_t held_bytes_ = 0;
    int64_t oldest_held_ns_ = INT64_MAX;  ///< earliest capture time among held_
};

}  // namespace hatch::capture
