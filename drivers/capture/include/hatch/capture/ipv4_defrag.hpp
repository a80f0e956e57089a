// IPv4 fragment reassembly (RFC 791 §3.2, RFC 815 hole tracking) with bounded memory:
// a fixed number of datagrams in progress, a byte budget, a timeout.
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include "hatch/capture/packet_decode.hpp"

namespace hatch::capture {

struct Ipv4DefragConfig {
    uint32_t max_datagrams = 64;          ///< datagrams in progress at once
    uint32_t max_total_bytes = 4u << 20;  ///< buffered fragment bytes, all datagrams
    int64_t timeout_ns = 2'000'000'000;   ///< a datagram incomplete this long is dropped
};

struct Ipv4DefragStats {
    uint64_t fragments = 0;
    uint64_t reassembled = 0;
    uint64_t duplicates = 0;  ///< fragments whose bytes were all already held, identical
    uint64_t overlaps = 0;    ///< fragments overlapping held bytes with other content
    uint64_t timed_out = 0;   ///< datagrams dropped incomplete after timeout_ns
    uint64_t evicted = 0;     ///< datagrams dropped for the datagram or byte bound
    uint64_t malformed = 0;   ///< beyond 65535 bytes, or inconsistent last fragment
};

/// Collects fragments; Add() returns true and fills `datagram` (the reassembled IP payload,
/// valid until the next call) when the fragment completed one.
class Ipv4Defragmenter {
  public:
    explicit Ipv4Defragmenter(const Ipv4DefragConfig& config = {});

    bool Add(int64_t time_ns, const Ipv4Packet& fragment, std::span<const uint8_t>& datagram);
    /// Drops datagrams older than the timeout; call with the capture clock.
    void Expire(int64_t now_ns);

    size_t in_progress() const { return entries_.size(); }
    uint64_t buffered_bytes() const { return buffered_bytes_; }
    const Ipv4DefragStats& stats() const { return stats_; }

  private:
    struct Range {
        uint32_t begin;
        uint32_t end;
    };
    struct Entry {
        uint32_t src = 0;
        uint32_t dst = 0;
        uint16_t id = 0;
        uint8_t protocol = 0;
        int64_t first_time_ns = 0;
        uint32_t total = 0;  ///< known once the last fragment (MF=0) arrived; 0 until then
        bool have_last = false;
        std::vector<uint8_t> bytes;
        std::vector<Range> ranges;  ///< held byte ranges, sorted, disjoint, merged
    };

    void Remove(size_t index);

    Ipv4DefragConfig cfg_;
    std::vector<Entry> entries_;
    std::vector<uint8_t> done_;  ///< last reassembled datagram
    uint64_t buffered_bytes_ = 0;
    Ipv4DefragStats stats_;
};

}  // namespace hatch::capture
