// TCP stream reassembly of one direction.
#include "hatch/capture/tcp_reassembly.hpp"

#include <gtest/gtest.h>

#include <utility>
#include <vector>

#include "hatch/capture/packet_decode.hpp"

namespace hatch::capture {
namespace {

constexpr uint8_t kSyn = TcpSegment::kSyn;
constexpr uint8_t kFin = TcpSegment::kFin;
constexpr uint8_t kRst = TcpSegment::kRst;
constexpr uint8_t kAck = TcpSegment::kAck;

std::vector<uint8_t> Data(size_t n) {
    std::vector<uint8_t> v(n);
    for (size_t i = 0; i < n; ++i)
        v[i] = static_cast<uint8_t>(i * 31 + 7);
    return v;
}

/// Drives one reassembler and records what it says.
struct Harness {
    TcpReassemblyStats stats;
    TcpStreamReassembler r;
    std::vector<uint8_t> bytes;
    std::vector<uint64_t> holes;
    std::vector<size_t> hole_at;
    int opens = 0, closes = 0;
    bool mid_stream = false, reset = false;
    std::vector<std::pair<StreamEvent::Kind, uint32_t>> seqs;  // each event's kind and seq
    TcpStreamReassembler::Sink sink;

    explicit Harness(const TcpReassemblyConfig& cfg = {}) : r(cfg, 3, FlowEnds{}, &stats) {
        sink = [this](const StreamEvent& ev) {
            EXPECT_EQ(ev.stream_id, 3u);
            seqs.emplace_back(ev.kind, ev.seq);
            switch (ev.kind) {
                case StreamEvent::Kind::kOpen:
                    ++opens;
                    mid_stream = ev.mid_stream;
                    break;
                case StreamEvent::Kind::kData:
                    bytes.insert(bytes.end(), ev.bytes.begin(), ev.bytes.end());
                    break;
                case StreamEvent::Kind::kHole:
                    holes.push_back(ev.missing_bytes);
                    hole_at.push_back(bytes.size());
                    break;
                case StreamEvent::Kind::kClose:
                    ++closes;
                    reset = ev.reset;
                    break;
            }
        };
    }
    /// Bytes [from, to) of `d` as a segment at isn + 1 + from.
    void Seg(int64_t t,
             uint32_t isn,
             const std::vector<uint8_t>& d,
             size_t from,
             size_t to,
             uint8_t flags = kAck) {
        r.Add(t, isn + 1 + static_cast<uint32_t>(from), flags,
              std::span<const uint8_t>(d).subspan(from, to - from), sink);
    }
};

TEST(TcpReassembly, HandshakeThenInOrderSegments) {
    Harness h;
    const auto d = Data(5000);
    h.r.Add(0, 100, kSyn, {}, h.sink);
    for (size_t off = 0; off < d.size(); off += 1448)
        h.Seg(1, 100, d, off, std::min(off + 1448, d.size()));
    h.Seg(2, 100, d, 5000, 5000, kFin | kAck);
    EXPECT_EQ(h.opens, 1);
    EXPECT_FALSE(h.mid_stream);
    EXPECT_EQ(h.bytes, d);
    EXPECT_EQ(h.closes, 1);
    EXPECT_FALSE(h.reset);
    EXPECT_TRUE(h.holes.empty());
}

TEST(TcpReassembly, MidStreamStartBeginsAtTheFirstSegment) {
    Harness h;
    const auto d = Data(3000);
    h.Seg(0, 7, d, 1000, 2000);
    h.Seg(0, 7, d, 2000, 3000);
    EXPECT_EQ(h.opens, 1);
    EXPECT_TRUE(h.mid_stream);
    EXPECT_EQ(h.bytes, std::vector<uint8_t>(d.begin() + 1000, d.end()));
    // Pure ACKs before the stream has data do not open it.
    Harness idle;
    idle.r.Add(0, 5, kAck, {}, idle.sink);
    EXPECT_EQ(idle.opens, 0);
}

// Every event says where in the sequence space it lies: what a later part of the same recording
// is recognised by (its sequence numbers going on from there).
TEST(TcpReassembly, EveryEventCarriesTheSequenceNumberOfItsFirstByte) {
    using Kind = StreamEvent::Kind;
    TcpReassemblyConfig cfg;
    cfg.max_held_bytes = 1500;
    Harness h(cfg);
    const auto d = Data(5000);
    h.r.Add(0, 100, kSyn, {}, h.sink);  // the first byte is 101
    h.Seg(1, 100, d, 0, 1000);
    h.Seg(2, 100, d, 2000, 3000);  // held: 1000..2000 missing
    h.Seg(3, 100, d, 3000, 4000);  // over the bound: the hole is given up
    h.Seg(4, 100, d, 4000, 5000, kFin | kAck);
    EXPECT_EQ(h.seqs, (std::vector<std::pair<Kind, uint32_t>>{{Kind::kOpen, 101},
                                                              {Kind::kData, 101},
                                                              {Kind::kHole, 1101},
                                                              {Kind::kData, 2101},
                                                              {Kind::kData, 3101},
                                                              {Kind::kData, 4101},
                                                              {Kind::kClose, 5101}}));
    Harness late;
    late.Seg(0, 7, d, 1000, 2000);  // no handshake: the stream begins at this segment
    EXPECT_EQ(late.seqs,
              (std::vector<std::pair<Kind, uint32_t>>{{Kind::kOpen, 1008}, {Kind::kData, 1008}}));
}

TEST(TcpReassembly, RetransmissionsDroppedOverlapsTrimmedReorderingRepaired) {
    Harness h;
    const auto d = Data(6000);
    h.r.Add(0, 0, kSyn, {}, h.sink);
    h.Seg(1, 0, d, 0, 1000);
    h.Seg(2, 0, d, 0, 1000);     // full retransmission
    h.Seg(3, 0, d, 500, 1500);   // overlaps 500 delivered bytes
    h.Seg(4, 0, d, 2500, 3500);  // out of order: 1500..2500 missing for now
    h.Seg(5, 0, d, 2500, 3500);  // the held one again
    h.Seg(6, 0, d, 1500, 2500);  // fills the gap
    h.Seg(7, 0, d, 4000, 6000);
    h.Seg(8, 0, d, 3000, 4500);  // overlaps both sides
    EXPECT_EQ(h.bytes, d);
    EXPECT_TRUE(h.holes.empty());
    EXPECT_EQ(h.stats.retransmissions, 2u);
    EXPECT_EQ(h.stats.overlap_bytes, 500u + 500u + 500u);
    EXPECT_EQ(h.stats.out_of_order, 2u);
    EXPECT_EQ(h.r.held_bytes(), 0u);
}

TEST(TcpReassembly, HoleReportedWhenTheByteBoundIsExceeded) {
    TcpReassemblyConfig cfg;
    cfg.max_held_bytes = 4000;
    Harness h(cfg);
    const auto d = Data(12000);
    h.r.Add(0, 0, kSyn, {}, h.sink);
    h.Seg(0, 0, d, 0, 1000);
    for (size_t off = 2000; off < 12000; off += 1000)
        h.Seg(0, 0, d, off, off + 1000);
    ASSERT_EQ(h.holes.size(), 1u);
    EXPECT_EQ(h.holes[0], 1000u);
    EXPECT_EQ(h.hole_at[0], 1000u);
    std::vector<uint8_t> expect(d.begin(), d.begin() + 1000);
    expect.insert(expect.end(), d.begin() + 2000, d.end());
    EXPECT_EQ(h.bytes, expect);
    EXPECT_LE(h.r.held_bytes(), 4000u);
}

TEST(TcpReassembly, HoleReportedWhenTheTimeBoundIsExceeded) {
    TcpReassemblyConfig cfg;
    cfg.max_hold_ns = 1000;
    Harness h(cfg);
    const auto d = Data(3000);
    h.r.Add(0, 0, kSyn, {}, h.sink);
    h.Seg(0, 0, d, 0, 1000);
    h.Seg(10, 0, d, 2000, 3000);
    h.r.Expire(500, h.sink);
    EXPECT_TRUE(h.holes.empty());
    h.r.Expire(1011, h.sink);
    ASSERT_EQ(h.holes.size(), 1u);
    EXPECT_EQ(h.holes[0], 1000u);
    EXPECT_EQ(h.bytes.size(), 2000u);
    // The retransmission arriving after the hole was given up is old data now.
    h.Seg(2000, 0, d, 1000, 2000);
    EXPECT_EQ(h.bytes.size(), 2000u);
    EXPECT_EQ(h.stats.retransmissions, 1u);
}

TEST(TcpReassembly, AHoleThePeerAcknowledgedIsGivenUpAtOnce) {
    // tcpdump dropped bytes 1000..2000 that the client did receive: its ACK of 2500 says so.
    // An ACK that stops short of the held data (a real loss, a retransmission to come) does not.
    Harness h;  // max_hold_ns 1 s: the time bound alone would hold the data that long
    const auto d = Data(4000);
    h.r.Add(0, 0, kSyn, {}, h.sink);
    h.Seg(0, 0, d, 0, 1000);
    h.Seg(10, 0, d, 2000, 3000);
    h.r.OnPeerAck(20, 1 + 1000, h.sink);  // only up to the hole
    EXPECT_TRUE(h.holes.empty());
    EXPECT_EQ(h.bytes.size(), 1000u);
    h.r.OnPeerAck(30, 1 + 2500, h.sink);
    ASSERT_EQ(h.holes.size(), 1u);
    EXPECT_EQ(h.holes[0], 1000u);
    EXPECT_EQ(h.hole_at[0], 1000u);
    EXPECT_EQ(h.bytes.size(), 2000u);
    EXPECT_EQ(h.stats.holes_acked, 1u);
    // The stream goes on in order after it.
    h.Seg(40, 0, d, 3000, 4000);
    EXPECT_EQ(h.bytes.size(), 3000u);
    EXPECT_EQ(std::vector<uint8_t>(h.bytes.begin() + 1000, h.bytes.end()),
              std::vector<uint8_t>(d.begin() + 2000, d.end()));
}

TEST(TcpReassembly, SequenceNumbersWrapAround) {
    Harness h;
    const auto d = Data(8000);
    const uint32_t isn = 0xFFFFF000u;  // the stream crosses 2^32 after 4095 bytes
    h.r.Add(0, isn, kSyn, {}, h.sink);
    h.Seg(0, isn, d, 0, 3000);
    h.Seg(0, isn, d, 5000, 8000);  // out of order across the wrap
    h.Seg(0, isn, d, 3000, 5000);
    h.Seg(0, isn, d, 2000, 4500);  // retransmission across the wrap
    EXPECT_EQ(h.bytes, d);
    EXPECT_TRUE(h.holes.empty());
}

TEST(TcpReassembly, RstDeliversHeldDataAfterItsHoleAndCloses) {
    Harness h;
    const auto d = Data(3000);
    h.r.Add(0, 0, kSyn, {}, h.sink);
    h.Seg(0, 0, d, 0, 1000);
    h.Seg(0, 0, d, 2000, 3000);
    h.Seg(0, 0, d, 3000, 3000, kRst);
    ASSERT_EQ(h.holes.size(), 1u);
    EXPECT_EQ(h.holes[0], 1000u);
    EXPECT_EQ(h.bytes.size(), 2000u);
    EXPECT_EQ(h.closes, 1);
    EXPECT_TRUE(h.reset);
    h.Seg(0, 0, d, 1000, 2000);  // after the close: ignored
    EXPECT_EQ(h.stats.after_close, 1u);
}

TEST(TcpReassembly, FinWaitsForMissingDataAndFinishFlushesIt) {
    Harness h;
    const auto d = Data(3000);
    h.r.Add(0, 0, kSyn, {}, h.sink);
    h.Seg(0, 0, d, 0, 1000);
    h.Seg(0, 0, d, 2000, 3000, kFin | kAck);
    EXPECT_EQ(h.closes, 0);  // 1000..2000 may still come
    h.r.Finish(5, h.sink);
    EXPECT_EQ(h.holes, std::vector<uint64_t>{1000});
    EXPECT_EQ(h.closes, 1);
}

TEST(TcpReassembly, NewSynOnTheSameTupleStartsANewStream) {
    Harness h;
    const auto d = Data(2000);
    h.r.Add(0, 0, kSyn, {}, h.sink);
    h.Seg(0, 0, d, 0, 1000);
    h.r.Add(1, 0, kSyn, {}, h.sink);  // retransmitted SYN: ignored
    EXPECT_EQ(h.opens, 1);
    h.r.Add(2, 900000, kSyn, {}, h.sink);
    EXPECT_EQ(h.opens, 2);
    EXPECT_EQ(h.closes, 1);
    EXPECT_TRUE(h.reset);
    h.Seg(3, 900000, d, 0, 2000);
    EXPECT_EQ(h.bytes.size(), 3000u);
}

TEST(TcpReassembly, SegmentCountBoundHoldsMemory) {
    TcpReassemblyConfig cfg;
    cfg.max_held_segments = 10;
    Harness h(cfg);
    const auto d = Data(100000);
    h.r.Add(0, 0, kSyn, {}, h.sink);
    for (size_t off = 1000; off + 10 <= d.size(); off += 20)
        h.Seg(0, 0, d, off, off + 10);
    EXPECT_LE(h.r.held_bytes(), 110u);
    EXPECT_GT(h.holes.size(), 1000u);
}

}  // namespace
}  // namespace hatch::capture
