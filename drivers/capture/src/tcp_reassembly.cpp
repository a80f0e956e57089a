#include "hatch/capture/tcp_reassembly.hpp"

#include <algorithm>
#include <cstdint>

#include "hatch/capture/packet_decode.hpp"

namespace hatch::capture {

namespace {
/// Sequence-space difference a - b (RFC 9293 §3.4: comparisons are modulo 2^32), so streams
/// that wrap around 2^32 reassemble like any other.
int32_t SeqDiff(uint32_t a, uint32_t b) {
    return static_cast<int32_t>(a - b);
}
}  // namespace

TcpStreamReassembler::TcpStreamReassembler(const TcpReassemblyConfig& config,
                                           uint32_t stream_id,
                                           const FlowEnds& ends,
                                           TcpReassemblyStats* stats)
    : cfg_(config), stream_id_(stream_id), ends_(ends), stats_(stats) {}

StreamEvent TcpStreamReassembler::Event(StreamEvent::Kind kind, int64_t time_ns) const {
    StreamEvent ev;
    ev.kind = kind;
    ev.stream_id = stream_id_;
    ev.time_ns = time_ns;
    ev.seq = next_seq_;
    ev.ends = ends_;
    return ev;
}

void TcpStreamReassembler::Open(int64_t time_ns, bool mid_stream, const Sink& sink) {
    state_ = State::kOpen;
    fin_seen_ = false;
    held_.clear();
    oldest_held_ns_ = INT64_MAX;
    held_bytes_ = 0;
    StreamEvent ev = Event(StreamEvent::Kind::kOpen, time_ns);
    ev.mid_stream = mid_stream;
    if (sink)
        sink(ev);
}

void TcpStreamReassembler::Close(int64_t time_ns,
                                 bool reset,
                                 const Sink& sink,
                                 bool end_of_capture) {
    if (state_ != State::kOpen)
        return;
    state_ = State::kClosed;
    held_.clear();
    oldest_held_ns_ = INT64_MAX;
    held_bytes_ = 0;
    StreamEvent ev = Event(StreamEvent::Kind::kClose, time_ns);
    ev.reset = reset;
    ev.end_of_capture = end_of_capture;
    if (sink)
        sink(ev);
}

void TcpStreamReassembler::Deliver(int64_t time_ns,
                                   uint32_t seq,
                                   std::span<const uint8_t> bytes,
                                   const Sink& sink) {
    const int32_t rel = SeqDiff(seq, next_seq_);
    if (rel < 0) {
        const size_t trim = static_cast<size_t>(-static_cast<int64_t>(rel));
        if (trim >= bytes.size()) {
            ++stats_->retransmissions;
            return;
        }
        stats_->overlap_bytes += trim;
        bytes = bytes.subspan(trim);
    }
    if (bytes.empty())
        return;
    StreamEvent ev = Event(StreamEvent::Kind::kData, time_ns);
    ev.bytes = bytes;
    next_seq_ += static_cast<uint32_t>(bytes.size());
    stats_->bytes_delivered += bytes.size();
    if (sink)
        sink(ev);
}

void TcpStreamReassembler::DrainHeld(const Sink& sink) {
    size_t n = 0;
    while (n < held_.size() && SeqDiff(held_[n].seq, next_seq_) <= 0) {
        Deliver(held_[n].time_ns, held_[n].seq, held_[n].bytes, sink);
        held_bytes_ -= static_cast<uint32_t>(held_[n].bytes.size());
        ++n;
    }
    if (n > 0) {
        held_.erase(held_.begin(), held_.begin() + static_cast<std::ptrdiff_t>(n));
        oldest_held_ns_ = INT64_MAX;
        for (const Held& h : held_)
            oldest_held_ns_ = std::min(oldest_held_ns_, h.time_ns);
    }
}

void TcpStreamReassembler::SkipToHeld(int64_t time_ns, const Sink& sink) {
    if (held_.empty())
        return;
    const uint32_t gap = held_.front().seq - next_seq_;
    ++stats_->holes;
    stats_->hole_bytes += gap;
    StreamEvent ev = Event(StreamEvent::Kind::kHole, std::max(time_ns, held_.front().time_ns));
    ev.missing_bytes = gap;
    if (sink)
        sink(ev);
    next_seq_ = held_.front().seq;
    DrainHeld(sink);
}

void TcpStreamReassembler::Hold(int64_t time_ns, uint32_t seq, std::span<const uint8_t> bytes) {
    const uint32_t rel = seq - next_seq_;
    auto it = std::lower_bound(held_.begin(), held_.end(), rel,
                               [this](const Held& h, uint32_t r) { return h.seq - next_seq_ < r; });
    if (it != held_.end() && it->seq == seq && it->bytes.size() >= bytes.size()) {
        ++stats_->retransmissions;  // the same out-of-order segment twice
        return;
    }
    ++stats_->out_of_order;
    held_.insert(it, Held{seq, time_ns, std::vector<uint8_t>(bytes.begin(), bytes.end())});
    oldest_held_ns_ = std::min(oldest_held_ns_, time_ns);
    held_bytes_ += static_cast<uint32_t>(bytes.size());
}

void TcpStreamReassembler::CheckFin(int64_t time_ns, const Sink& sink) {
    if (fin_seen_ && held_.empty() && SeqDiff(next_seq_, fin_seq_) >= 0)
        Close(time_ns, false, sink);
}

void TcpStreamReassembler::Add(int64_t time_ns,
                               uint32_t seq,
                               uint8_t flags,
                               std::span<const uint8_t> payload,
                               const Sink& sink) {
    const bool syn = (flags & TcpSegment::kSyn) != 0;
    const bool fin = (flags & TcpSegment::kFin) != 0;
    const bool rst = (flags & TcpSegment::kRst) != 0;
    if (payload.empty() && !syn && !fin && !rst)
        return;  // a pure ACK
    ++stats_->segments;

    if (state_ == State::kClosed) {
        if (!syn || rst) {
            if (!payload.empty())
                ++stats_->after_close;
            return;
        }
        state_ = State::kIdle;  // the 4-tuple is reused by a new connection
    }
    if (syn && !rst) {
        if (state_ == State::kOpen) {
            if (seq + 1 == next_seq_ || SeqDiff(seq + 1, next_seq_) < 0) {
                // A retransmitted SYN of this connection: nothing new unless it carries data.
                if (payload.empty())
                    return;
            } else {
                // A new connection on the same 4-tuple: give up on the old one.
                Close(time_ns, true, sink);
                state_ = State::kIdle;
            }
        }
        if (state_ == State::kIdle) {
            next_seq_ = seq + 1;
            Open(time_ns, false, sink);
        }
    } else if (state_ == State::kIdle) {
        if (rst || payload.empty())
            return;  // nothing to start a stream from
        next_seq_ = seq;
        Open(time_ns, true, sink);
    }

    const uint32_t data_seq = syn ? seq + 1 : seq;
    if (!payload.empty()) {
        if (SeqDiff(data_seq, next_seq_) <= 0) {
            Deliver(time_ns, data_seq, payload, sink);
            DrainHeld(sink);
        } else {
            Hold(time_ns, data_seq, payload);
            while (!held_.empty() &&
                   (held_bytes_ > cfg_.max_held_bytes || held_.size() > cfg_.max_held_segments)) {
                SkipToHeld(time_ns, sink);
            }
        }
    }
    if (rst) {
        // The peer reset: what is held will never be completed.
        while (!held_.empty())
            SkipToHeld(time_ns, sink);
        Close(time_ns, true, sink);
        return;
    }
    if (fin) {
        fin_seen_ = true;
        fin_seq_ = data_seq + static_cast<uint32_t>(payload.size());
    }
    Expire(time_ns, sink);
    CheckFin(time_ns, sink);
}

void TcpStreamReassembler::Expire(int64_t now_ns, const Sink& sink) {
    // oldest_held_ns_ is kept by Hold and DrainHeld, so this is O(1) while nothing expires.
    while (!held_.empty() && now_ns - oldest_held_ns_ > cfg_.max_hold_ns)
        SkipToHeld(now_ns, sink);
    CheckFin(now_ns, sink);
}

void TcpStreamReassembler::OnPeerAck(int64_t time_ns, uint32_t ack, const Sink& sink) {
    while (state_ == State::kOpen && !held_.empty() && SeqDiff(ack, held_.front().seq) >= 0) {
        ++stats_->holes_acked;
        SkipToHeld(time_ns, sink);
    }
    CheckFin(time_ns, sink);
}

void TcpStreamReassembler::Finish(int64_t time_ns, const Sink& sink) {
    while (!held_.empty())
        SkipToHeld(time_ns, sink);
    Close(time_ns, false, sink, true);
}

}  // namespace hatch::capture
