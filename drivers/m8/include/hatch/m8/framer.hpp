// Packet framing for the M8 byte stream (TCP :4141, or a reassembled capture) and for UDP
// datagrams (docs/m8-wire.md "Transport" and "Header"). The stream framer finds packets by
// signature and a size that must match the type, resyncs after garbage or a gap, never buffers
// more than one packet and never trusts a size field it has not checked. Pure.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <span>

#include "hatch/m8/codec.hpp"

namespace hatch::m8 {

struct FramerStats {
    uint64_t bytes_in = 0;     ///< bytes fed (gaps not included)
    uint64_t packets_out = 0;  ///< packets handed to the callback (types 0x00 and 0x04)
    uint64_t resyncs = 0;      ///< times the framer lost sync and had to hunt for a signature
    uint64_t gaps = 0;         ///< NoteGap calls
    uint64_t gap_bytes = 0;    ///< bytes announced missing by NoteGap
    /// kGarbage counts skipped bytes; kBadSize, kSizeTypeMismatch, kBadVersion and kUnknownType
    /// count signatures whose header did not make a packet; kUnsupportedType counts whole
    /// 0x01/0x06 packets skipped; kTruncatedByGap counts partial packets dropped at a gap or
    /// reset; kCutShort counts packets dropped because a valid header sat inside them (a packet
    /// cut short without notice: the stream resumes at that header).
    RejectCounters rejects;
};

class StreamFramer {
  public:
    StreamFramer() = default;

    /// Feeds one chunk of any size. Calls `on_packet(std::span<const uint8_t>)` for each
    /// complete packet of type 0x00 or 0x04 whose header passed CheckHeader; the span is valid
    /// only during the call (it points into `chunk` when the packet lies wholly inside it, else
    /// into the framer's own one-packet buffer).
    template <class OnPacket>
    void Feed(std::span<const uint8_t> chunk, OnPacket&& on_packet);

    /// The capture reassembler lost `bytes` bytes here: drop any partial packet and hunt.
    void NoteGap(uint64_t bytes);
    /// Start over (after a reconnect): drop any partial packet, keep the counters.
    void Reset();

    const FramerStats& stats() const { return stats_; }
    bool in_sync() const { return in_sync_; }

  private:
    // Offset of the first byte at or after `from` that may start a signature (a full match,
    // or a prefix of one running off the end), or data.size().
    static std::size_t FindSignature(std::span<const uint8_t> data, std::size_t from);
    // Offset > 0 of the first signature inside `packet` that starts a valid 0x00/0x04 header,
    // or 0. By chance that needs 32 signature bits and ~56 more of version/type/size: a hit
    // means the packet was cut short and the next one began inside it.
    static std::size_t FindEmbeddedHeader(std::span<const uint8_t> packet);
    void CountCutShort(std::size_t dropped);
    void LoseSync();
    void DropPartial();

    template <class OnPacket>
    void FeedHunting(std::span<const uint8_t> chunk, std::size_t& pos, OnPacket& on_packet);

    std::array<uint8_t, kMaxPacketBytes> buf_{};
    std::array<uint8_t, kMaxPacketBytes> scratch_{};  // the tail of a cut-short packet, re-fed
    std::size_t fill_ = 0;                            // bytes of a candidate packet in buf_
    std::size_t need_ = 0;  // its checked size once the header passed, else 0
    uint64_t skip_ = 0;     // bytes of an unsupported packet still to skip
    bool in_sync_ = true;
    FramerStats stats_;
};

/// UDP: one packet per datagram. Receive into a buffer of kDatagramBufferBytes so that an
/// oversized datagram shows up as too long instead of being silently truncated.
class DatagramFramer {
  public:
    static constexpr std::size_t kDatagramBufferBytes = kMaxPacketBytes + 1;

    /// kNone when the datagram is exactly one packet of type 0x00 or 0x04 (header checked,
    /// length equal to its size); otherwise the reason, counted.
    Reject Accept(std::span<const uint8_t> datagram);

    const FramerStats& stats() const { return stats_; }

  private:
    FramerStats stats_;
};

// ---------------------------------------------------------------- template implementation

inline std::size_t StreamFramer::FindSignature(std::span<const uint8_t> data, std::size_t from) {
    constexpr uint8_t kSig[4] = {0x75, 0xBD, 0x7E, 0x97};
    const std::size_t n = data.size();
    std::size_t i = from;
    while (i < n) {
        const void* hit = std::memchr(data.data() + i, kSig[0], n - i);
        if (hit == nullptr) {
            return n;
        }
        i = static_cast<std::size_t>(static_cast<const uint8_t*>(hit) - data.data());
        const std::size_t avail = n - i < 4 ? n - i : 4;
        if (std::memcmp(data.data() + i, kSig, avail) == 0) {
            return i;
        }
        ++i;
    }
    return n;
}

inline std::size_t StreamFramer::FindEmbeddedHeader(std::span<const uint8_t> packet) {
    if (packet.size() < 2 * kHeaderBytes) {
        return 0;
    }
    // Only offsets with a whole header after them; FindSignature's end-of-data prefix rule
    // cannot fire inside this range.
    const auto area = packet.first(packet.size() - kHeaderBytes + 4);
    for (std::size_t i = FindSignature(area, 1); i + kHeaderBytes <= packet.size();
         i = FindSignature(area, i + 1)) {
        Header h;
        ReadHeader(packet.subspan(i), h);
        if (CheckHeader(h) == Reject::kNone) {
            return i;
        }
    }
    return 0;
}

template <class OnPacket>
void StreamFramer::Feed(std::span<const uint8_t> chunk, OnPacket&& on_packet) {
    stats_.bytes_in += chunk.size();
    std::size_t pos = 0;
    while (pos < chunk.size()) {
        if (skip_ > 0) {
            const std::size_t n =
                skip_ < chunk.size() - pos ? static_cast<std::size_t>(skip_) : chunk.size() - pos;
            skip_ -= n;
            pos += n;
            continue;
        }
        if (fill_ == 0) {
            FeedHunting(chunk, pos, on_packet);
            continue;
        }
        // Completing a buffered candidate: first its header, then its body.
        const std::size_t target = need_ == 0 ? kHeaderBytes : need_;
        const std::size_t n =
            target - fill_ < chunk.size() - pos ? target - fill_ : chunk.size() - pos;
        std::memcpy(buf_.data() + fill_, chunk.data() + pos, n);
        fill_ += n;
        pos += n;
        if (fill_ < target) {
            continue;
        }
        if (need_ == 0) {
            Header h;
            ReadHeader(std::span<const uint8_t>(buf_.data(), fill_), h);
            const Reject r = CheckHeader(h);
            if (r == Reject::kNone) {
                need_ = h.size;  // checked: 6632 or 2224, fits buf_
                if (fill_ < need_) {
                    continue;
                }
            } else if (r == Reject::kUnsupportedType) {
                stats_.rejects.Add(r);
                skip_ = h.size - fill_;
                fill_ = 0;
                continue;
            } else {
                // Not a packet after all: rescan the 19 bytes after the false signature.
                stats_.rejects.Add(r);
                stats_.rejects.Add(Reject::kGarbage);
                LoseSync();
                std::array<uint8_t, kHeaderBytes - 1> rest{};
                std::memcpy(rest.data(), buf_.data() + 1, rest.size());
                fill_ = 0;
                stats_.bytes_in -= rest.size();  // counted once already
                Feed(std::span<const uint8_t>(rest), on_packet);
                continue;
            }
        }
        const std::size_t size = need_;
        fill_ = 0;
        need_ = 0;
        const std::size_t cut = FindEmbeddedHeader(std::span<const uint8_t>(buf_.data(), size));
        if (cut > 0) {
            // Re-feed from the inner header. Feed never buffers into scratch_ and only buffers
            // into buf_ at a chunk's end, so scratch_ is not overwritten while it is read.
            CountCutShort(cut);
            const std::size_t tail = size - cut;
            std::memcpy(scratch_.data(), buf_.data() + cut, tail);
            stats_.bytes_in -= tail;  // counted once already
            Feed(std::span<const uint8_t>(scratch_.data(), tail), on_packet);
            continue;
        }
        stats_.packets_out += 1;
        in_sync_ = true;
        on_packet(std::span<const uint8_t>(buf_.data(), size));
    }
}

template <class OnPacket>
void StreamFramer::FeedHunting(std::span<const uint8_t> chunk,
                               std::size_t& pos,
                               OnPacket& on_packet) {
    const std::size_t start = FindSignature(chunk, pos);
    if (start > pos) {
        LoseSync();
        stats_.rejects.Add(Reject::kGarbage, start - pos);
        pos = start;
        if (pos == chunk.size()) {
            return;
        }
    }
    const std::size_t avail = chunk.size() - pos;
    if (avail < kHeaderBytes) {
        std::memcpy(buf_.data(), chunk.data() + pos, avail);
        fill_ = avail;
        pos = chunk.size();
        return;
    }
    Header h;
    ReadHeader(chunk.subspan(pos), h);
    const Reject r = CheckHeader(h);
    if (r == Reject::kUnsupportedType) {
        stats_.rejects.Add(r);
        skip_ = h.size;
        return;
    }
    if (r != Reject::kNone) {
        stats_.rejects.Add(r);
        LoseSync();
        stats_.rejects.Add(Reject::kGarbage);
        pos += 1;
        return;
    }
    if (avail >= h.size) {
        // Zero-copy: the whole packet lies inside the chunk.
        const auto packet = chunk.subspan(pos, h.size);
        const std::size_t cut = FindEmbeddedHeader(packet);
        if (cut > 0) {
            CountCutShort(cut);
            pos += cut;
            return;
        }
        stats_.packets_out += 1;
        in_sync_ = true;
        pos += h.size;
        on_packet(packet);
        return;
    }
    std::memcpy(buf_.data(), chunk.data() + pos, avail);
    fill_ = avail;
    need_ = h.size;
    pos = chunk.size();
}

}  // namespace hatch::m8
