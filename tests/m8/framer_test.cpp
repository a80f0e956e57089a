// Stream and datagram framer tests: whole packets, arbitrary splits, garbage, false headers,
// size lies, unsupported types, gaps, resets (docs/m8-wire.md "Transport", "Header").
#include "hatch/m8/framer.hpp"

#include <gtest/gtest.h>

#include <random>
#include <vector>

#include "hatch/m8/encoder.hpp"
#include "test_packets.hpp"

namespace hatch::m8 {
namespace {

using Bytes = std::vector<uint8_t>;

// N packets, alternating types by a seeded coin, each distinct.
std::vector<Bytes> MakePackets(std::mt19937& rng, int n) {
    std::vector<Bytes> out;
    std::bernoulli_distribution coin(0.7);
    for (int i = 0; i < n; ++i) {
        const uint8_t type = coin(rng) ? kTypeM8Full : kTypeM8Reduced;
        out.push_back(testing::Encode(testing::RandomSpec(rng, type, 5, 0)));
    }
    return out;
}

Bytes Concat(const std::vector<Bytes>& parts) {
    Bytes s;
    for (const auto& p : parts)
        s.insert(s.end(), p.begin(), p.end());
    return s;
}

// Garbage that holds no 0x75, so it never starts a signature.
Bytes Garbage(std::mt19937& rng, std::size_t n) {
    Bytes g(n);
    std::uniform_int_distribution<int> byte(0, 255);
    for (auto& b : g) {
        do {
            b = static_cast<uint8_t>(byte(rng));
        } while (b == 0x75);
    }
    return g;
}

struct Collector {
    std::vector<Bytes> packets;
    void operator()(std::span<const uint8_t> p) { packets.emplace_back(p.begin(), p.end()); }
};

void FeedInChunks(
    StreamFramer& f, const Bytes& s, std::mt19937& rng, std::size_t max_chunk, Collector& c) {
    std::uniform_int_distribution<std::size_t> len(1, max_chunk);
    std::size_t pos = 0;
    while (pos < s.size()) {
        const std::size_t n = std::min(len(rng), s.size() - pos);
        f.Feed(std::span<const uint8_t>(s.data() + pos, n), c);
        pos += n;
    }
}

TEST(M8Framer, EmptyFeedDoesNothing) {
    StreamFramer f;
    Collector c;
    f.Feed({}, c);
    EXPECT_TRUE(c.packets.empty());
    EXPECT_EQ(f.stats().bytes_in, 0u);
    EXPECT_EQ(f.stats().rejects.TotalRejected(), 0u);
}

TEST(M8Framer, WholeStreamInOneChunk) {
    std::mt19937 rng(1);
    const auto pk = MakePackets(rng, 20);
    StreamFramer f;
    Collector c;
    f.Feed(Concat(pk), c);
    EXPECT_EQ(c.packets, pk);
    EXPECT_EQ(f.stats().packets_out, 20u);
    EXPECT_EQ(f.stats().resyncs, 0u);
    EXPECT_EQ(f.stats().rejects.TotalRejected(), 0u);
    EXPECT_EQ(f.stats().rejects[Reject::kGarbage], 0u);
}

TEST(M8Framer, ArbitrarySplitsGiveTheSamePackets) {
    std::mt19937 rng(2);
    const auto pk = MakePackets(rng, 30);
    const Bytes s = Concat(pk);
    for (std::size_t max_chunk : {1u, 3u, 19u, 21u, 1500u, 9000u}) {
        StreamFramer f;
        Collector c;
        FeedInChunks(f, s, rng, max_chunk, c);
        EXPECT_EQ(c.packets, pk) << "max chunk " << max_chunk;
        EXPECT_EQ(f.stats().rejects.TotalRejected(), 0u);
        EXPECT_EQ(f.stats().bytes_in, s.size());
    }
}

TEST(M8Framer, GarbageBetweenPacketsIsSkippedAndCounted) {
    std::mt19937 rng(3);
    const auto pk = MakePackets(rng, 10);
    Bytes s = Garbage(rng, 37);  // a capture that starts mid-stream
    std::size_t garbage = 37;
    for (std::size_t i = 0; i < pk.size(); ++i) {
        s.insert(s.end(), pk[i].begin(), pk[i].end());
        if (i % 3 == 1) {
            const Bytes g = Garbage(rng, 100 + i);
            garbage += g.size();
            s.insert(s.end(), g.begin(), g.end());
        }
    }
    for (std::size_t max_chunk : {7u, 4096u, 100000u}) {
        StreamFramer f;
        Collector c;
        FeedInChunks(f, s, rng, max_chunk, c);
        EXPECT_EQ(c.packets, pk);
        EXPECT_EQ(f.stats().rejects[Reject::kGarbage], garbage);
        EXPECT_EQ(f.stats().resyncs, 4u);  // leading run + after packets 1, 4, 7
        EXPECT_EQ(f.stats().rejects.TotalRejected(), 0u);
    }
}

TEST(M8Framer, FalseHeadersAndSizeLiesResync) {
    std::mt19937 rng(4);
    const auto pk = MakePackets(rng, 4);
    Bytes s = pk[0];
    // A signature followed by a wrong version, then one with a size lie for type 00, then one
    // with an absurd size field: none is believed, nothing is allocated from them.
    Bytes bad = pk[1];
    bad.resize(20);
    bad[17] = 7;
    s.insert(s.end(), bad.begin(), bad.end());
    bad = Bytes(pk[0].begin(), pk[0].begin() + 20);
    StoreBe32(bad.data() + 4, 9999);
    s.insert(s.end(), bad.begin(), bad.end());
    StoreBe32(bad.data() + 4, 0xFFFFFFF0u);
    s.insert(s.end(), bad.begin(), bad.end());
    for (std::size_t i = 1; i < pk.size(); ++i)
        s.insert(s.end(), pk[i].begin(), pk[i].end());
    for (std::size_t max_chunk : {5u, 64u, 50000u}) {
        StreamFramer f;
        Collector c;
        FeedInChunks(f, s, rng, max_chunk, c);
        EXPECT_EQ(c.packets, pk) << max_chunk;
        EXPECT_EQ(f.stats().rejects[Reject::kBadVersion], 1u);
        EXPECT_EQ(f.stats().rejects[Reject::kSizeTypeMismatch], 1u);
        EXPECT_EQ(f.stats().rejects[Reject::kBadSize], 1u);
        EXPECT_EQ(f.stats().rejects[Reject::kGarbage], 60u);
    }
}

TEST(M8Framer, UnsupportedTypeSkippedWhole) {
    std::mt19937 rng(5);
    const auto pk = MakePackets(rng, 2);
    Bytes m1(1024, 0x11);  // a type-06 three-return packet (an M1's), not decoded here
    std::copy(pk[0].begin(), pk[0].begin() + 20, m1.begin());
    StoreBe32(m1.data() + 4, 1024);
    m1[19] = kTypeM1;
    // Its body holds a signature that must not be mistaken for a packet.
    StoreBe32(m1.data() + 500, kSignature);
    Bytes s = pk[0];
    s.insert(s.end(), m1.begin(), m1.end());
    s.insert(s.end(), pk[1].begin(), pk[1].end());
    StreamFramer f;
    Collector c;
    FeedInChunks(f, s, rng, 300, c);
    EXPECT_EQ(c.packets, pk);
    EXPECT_EQ(f.stats().rejects[Reject::kUnsupportedType], 1u);
    EXPECT_EQ(f.stats().rejects[Reject::kGarbage], 0u);
    EXPECT_TRUE(f.in_sync());
}

TEST(M8Framer, GapDropsPartialPacketAndResyncs) {
    std::mt19937 rng(6);
    const auto pk = MakePackets(rng, 6);
    StreamFramer f;
    Collector c;
    f.Feed(Concat({pk[0], pk[1]}), c);
    f.Feed(std::span<const uint8_t>(pk[2].data(), 1000), c);  // then a hole in the capture
    f.NoteGap(pk[2].size() - 1000 + 700);
    f.Feed(std::span<const uint8_t>(pk[3].data() + 700, pk[3].size() - 700), c);
    f.Feed(Concat({pk[4], pk[5]}), c);
    ASSERT_EQ(c.packets.size(), 4u);
    EXPECT_EQ(c.packets[0], pk[0]);
    EXPECT_EQ(c.packets[1], pk[1]);
    EXPECT_EQ(c.packets[2], pk[4]);
    EXPECT_EQ(c.packets[3], pk[5]);
    EXPECT_EQ(f.stats().rejects[Reject::kTruncatedByGap], 1u);
    EXPECT_EQ(f.stats().gaps, 1u);
    EXPECT_EQ(f.stats().rejects[Reject::kGarbage], pk[3].size() - 700);
}

TEST(M8Framer, PacketCutShortWithoutNoticeLosesOnlyItself) {
    std::mt19937 rng(10);
    auto spec00 = [&] { return testing::Encode(testing::RandomSpec(rng, kTypeM8Full, 5, 0)); };
    auto spec04 = [&] { return testing::Encode(testing::RandomSpec(rng, kTypeM8Reduced, 0, 0)); };
    const Bytes a = spec00(), b = spec00(), c = spec04(), d = spec04(), e = spec00();
    // b is cut at 1000 bytes and nothing says so; c and d (2224 each) then lie wholly inside
    // b's claimed 6632 bytes, e starts inside them.
    Bytes s = a;
    s.insert(s.end(), b.begin(), b.begin() + 1000);
    for (const Bytes* p : {&c, &d, &e})
        s.insert(s.end(), p->begin(), p->end());
    for (std::size_t max_chunk : {1u, 700u, 3000u, 100000u}) {
        StreamFramer f;
        Collector col;
        FeedInChunks(f, s, rng, max_chunk, col);
        EXPECT_EQ(col.packets, (std::vector<Bytes>{a, c, d, e})) << max_chunk;
        EXPECT_EQ(f.stats().rejects[Reject::kCutShort], 1u);
        EXPECT_EQ(f.stats().rejects[Reject::kGarbage], 1000u);
        EXPECT_EQ(f.stats().bytes_in, s.size());
    }
}

TEST(M8Framer, ResetAfterReconnectDropsPartial) {
    std::mt19937 rng(7);
    const auto pk = MakePackets(rng, 3);
    StreamFramer f;
    Collector c;
    f.Feed(std::span<const uint8_t>(pk[0].data(), 17), c);  // inside the header
    f.Reset();
    f.Feed(Concat({pk[1], pk[2]}), c);
    EXPECT_EQ(c.packets, (std::vector<Bytes>{pk[1], pk[2]}));
    EXPECT_EQ(f.stats().rejects[Reject::kTruncatedByGap], 1u);
}

TEST(M8Framer, SignaturePrefixAtChunkEndThenMismatch) {
    std::mt19937 rng(8);
    const auto pk = MakePackets(rng, 1);
    StreamFramer f;
    Collector c;
    const uint8_t tail[] = {0x01, 0x75, 0xBD};  // looks like the start of a signature…
    f.Feed(tail, c);
    const uint8_t next[] = {0x00, 0x75};  // …but is not; the 0x75 after it starts again
    f.Feed(next, c);
    f.Feed(std::span<const uint8_t>(pk[0].data() + 1, pk[0].size() - 1), c);
    // 0x01, then 75 BD 00 (first 75 buffered, then dropped in the header check); the last 75
    // plus the rest of pk[0] is a whole packet.
    ASSERT_EQ(c.packets.size(), 1u);
    EXPECT_EQ(c.packets[0], pk[0]);
    EXPECT_EQ(f.stats().rejects[Reject::kGarbage], 4u);
}

TEST(M8Datagram, OnePacketPerDatagram) {
    std::mt19937 rng(9);
    const auto pk = MakePackets(rng, 2);
    DatagramFramer d;
    EXPECT_EQ(d.Accept(pk[0]), Reject::kNone);
    EXPECT_EQ(d.Accept(pk[1]), Reject::kNone);
    Bytes longer = pk[0];
    longer.push_back(0);
    EXPECT_EQ(d.Accept(longer), Reject::kLengthMismatch);
    EXPECT_EQ(d.Accept(std::span<const uint8_t>(pk[1].data(), pk[1].size() - 1)),
              Reject::kLengthMismatch);
    EXPECT_EQ(d.Accept(std::span<const uint8_t>(pk[1].data(), 10)), Reject::kTooShort);
    const Bytes g = Garbage(rng, 100);
    EXPECT_EQ(d.Accept(g), Reject::kBadSignature);
    EXPECT_EQ(d.Accept({}), Reject::kTooShort);
    EXPECT_EQ(d.stats().packets_out, 2u);
    EXPECT_EQ(d.stats().rejects[Reject::kLengthMismatch], 2u);
    EXPECT_EQ(d.stats().rejects.TotalRejected(), 5u);
}

}  // namespace
}  // namespace hatch::m8
