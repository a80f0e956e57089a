// IPv4 fragment reassembly: order, duplicates, overlaps, timeouts, bounds.
#include "hatch/capture/ipv4_defrag.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <random>

namespace hatch::capture {
namespace {

std::vector<uint8_t> Payload(size_t n) {
    std::vector<uint8_t> v(n);
    for (size_t i = 0; i < n; ++i)
        v[i] = static_cast<uint8_t>(i * 13 + 5);
    return v;
}

/// A fragment of `whole` covering [begin, end), as DecodeIpv4 would describe it.
Ipv4Packet Frag(const std::vector<uint8_t>& whole, size_t begin, size_t end, uint16_t id = 7) {
    Ipv4Packet p;
    p.src_addr = 1;
    p.dst_addr = 2;
    p.protocol = 17;
    p.id = id;
    p.fragment_offset_bytes = static_cast<uint32_t>(begin);
    p.more_fragments = end < whole.size();
    p.payload = std::span<const uint8_t>(whole).subspan(begin, end - begin);
    return p;
}

TEST(Ipv4Defrag, InOrderAndShuffledGiveTheDatagram) {
    const auto whole = Payload(4000);
    std::vector<std::pair<size_t, size_t>> parts;
    for (size_t off = 0; off < whole.size(); off += 1480)
        parts.emplace_back(off, std::min(off + 1480, whole.size()));
    std::mt19937 rng(5);
    for (int round = 0; round < 6; ++round) {
        Ipv4Defragmenter d;
        if (round > 0)
            std::shuffle(parts.begin(), parts.end(), rng);
        std::span<const uint8_t> out;
        int done = 0;
        for (auto [b, e] : parts)
            done += d.Add(100, Frag(whole, b, e), out) ? 1 : 0;
        ASSERT_EQ(done, 1);
        EXPECT_TRUE(std::equal(out.begin(), out.end(), whole.begin(), whole.end()));
        EXPECT_EQ(d.in_progress(), 0u);
        EXPECT_EQ(d.buffered_bytes(), 0u);
    }
}

TEST(Ipv4Defrag, DuplicatesAndOverlapsKeepTheFirstBytes) {
    const auto whole = Payload(3000);
    Ipv4Defragmenter d;
    std::span<const uint8_t> out;
    EXPECT_FALSE(d.Add(0, Frag(whole, 0, 1480), out));
    EXPECT_FALSE(d.Add(0, Frag(whole, 0, 1480), out));  // exact duplicate
    EXPECT_EQ(d.stats().duplicates, 1u);
    // An overlapping fragment with other bytes in the overlap: the first copy wins.
    std::vector<uint8_t> forged = whole;
    for (size_t i = 1000; i < 1480; ++i)
        forged[i] = 0xEE;
    EXPECT_FALSE(d.Add(0, Frag(forged, 1000, 2960), out));
    EXPECT_EQ(d.stats().overlaps, 1u);
    ASSERT_TRUE(d.Add(0, Frag(whole, 2960, 3000), out));
    EXPECT_TRUE(std::equal(out.begin(), out.end(), whole.begin(), whole.end()));
}

TEST(Ipv4Defrag, IncompleteDatagramsTimeOut) {
    const auto whole = Payload(3000);
    Ipv4DefragConfig cfg;
    cfg.timeout_ns = 1000;
    Ipv4Defragmenter d(cfg);
    std::span<const uint8_t> out;
    EXPECT_FALSE(d.Add(0, Frag(whole, 0, 1480), out));
    d.Expire(500);
    EXPECT_EQ(d.in_progress(), 1u);
    d.Expire(1001);
    EXPECT_EQ(d.in_progress(), 0u);
    EXPECT_EQ(d.stats().timed_out, 1u);
    // The late rest alone does not complete anything.
    EXPECT_FALSE(d.Add(2000, Frag(whole, 1480, 3000), out));
}

TEST(Ipv4Defrag, MemoryIsBoundedByDatagramsAndBytes) {
    Ipv4DefragConfig cfg;
    cfg.max_datagrams = 4;
    cfg.max_total_bytes = 10000;
    Ipv4Defragmenter d(cfg);
    const auto whole = Payload(60000);
    std::span<const uint8_t> out;
    for (uint16_t id = 0; id < 100; ++id) {
        (void)d.Add(id, Frag(whole, 0, 1480, id), out);  // never completed
        EXPECT_LE(d.in_progress(), 4u);
        EXPECT_LE(d.buffered_bytes(), 10000u);
    }
    EXPECT_GE(d.stats().evicted, 96u);
    // A datagram that alone exceeds the byte bound is dropped, not buffered.
    EXPECT_FALSE(d.Add(200, Frag(whole, 40000, 41480, 999), out));
    EXPECT_LE(d.buffered_bytes(), 10000u);
}

TEST(Ipv4Defrag, MalformedFragmentsAreCounted) {
    const auto whole = Payload(70000);
    Ipv4Defragmenter d;
    std::span<const uint8_t> out;
    EXPECT_FALSE(d.Add(0, Frag(whole, 64800, 66280), out));  // beyond 65535
    Ipv4Packet odd = Frag(whole, 0, 1001);  // a middle fragment not a multiple of 8
    odd.more_fragments = true;
    EXPECT_FALSE(d.Add(0, odd, out));
    // Two different ends for one datagram.
    const auto small = Payload(2000);
    EXPECT_FALSE(d.Add(0, Frag(small, 1480, 2000, 3), out));
    Ipv4Packet other_end = Frag(small, 1480, 1600, 3);
    other_end.more_fragments = false;
    EXPECT_FALSE(d.Add(0, other_end, out));
    EXPECT_EQ(d.stats().malformed, 3u);
}

}  // namespace
}  // namespace hatch::capture
