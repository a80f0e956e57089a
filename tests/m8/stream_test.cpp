// The receive chain: framed packets → decoded, loss counted from the stamps, every firing
// stamped with a host time next to its sensor time; decoded in place for a caller's queue, with
// what each packet told of loss and of the sensor's clock; bytes with a hole and garbage
// through a framer into it, as replay and decode feed it.
#include "hatch/m8/stream.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

#include "hatch/m8/encoder.hpp"
#include "hatch/m8/framer.hpp"
#include "test_packets.hpp"

namespace hatch::m8 {
namespace {

using Bytes = std::vector<uint8_t>;
constexpr int64_t kPeriodNs = 928'900;
constexpr int64_t kSensor0Ns = 1'700'000'000'000'000'000LL;
constexpr int64_t kHostMinusSensorNs = 3'000'000'000LL - kSensor0Ns;  // host = sensor + this

// Packet i of a stream stamped every period_ns from kSensor0Ns.
Bytes PacketAt(std::mt19937& rng, int i, int64_t period_ns = kPeriodNs) {
    PacketSpec s =
        testing::RandomSpec(rng, kTypeM8Full, 5, 0, static_cast<uint16_t>((i * 97) % 10400), 2);
    const int64_t t = kSensor0Ns + i * period_ns;
    s.stamp_seconds = static_cast<uint32_t>(t / 1'000'000'000);
    s.stamp_nanoseconds = static_cast<uint32_t>(t % 1'000'000'000);
    return testing::Encode(s);
}

// A byte stream through a framer into the chain, as replay and decode feed it.
class FramedChain {
  public:
    template <class OnPacket>
    void FeedBytes(std::span<const uint8_t> bytes, int64_t host_rx_ns, OnPacket&& on_packet) {
        framer.Feed(
            bytes, [&](std::span<const uint8_t> p) { chain.FeedPacket(p, host_rx_ns, on_packet); });
    }
    void NoteGap(uint64_t bytes) {
        framer.NoteGap(bytes);
        chain.NoteGap();
    }
    StreamFramer framer;
    DecodeStream chain;
};

TEST(M8Stream, EmptyInput) {
    FramedChain stream;
    int n = 0;
    stream.FeedBytes({}, 0, [&](const DecodedPacket&) { ++n; });
    EXPECT_EQ(n, 0);
    EXPECT_EQ(stream.chain.stats().decode[Reject::kNone], 0u);
}

TEST(M8Stream, DecodesInPlaceAndTellsWhatWasLostBeforeEachPacket) {
    std::mt19937 rng(5);
    DecodeStream chain;
    DecodedPacket out;
    std::vector<uint64_t> missing;
    for (int i : {0, 1, 2, 6, 7}) {  // packets 3, 4 and 5 never arrive
        Arrival a;
        const int64_t rx = kSensor0Ns + i * kPeriodNs + kHostMinusSensorNs + 50'000;
        ASSERT_EQ(chain.Decode(PacketAt(rng, i), rx, out, a), Reject::kNone);
        EXPECT_FALSE(a.clock_jump);
        EXPECT_EQ(out.stamp_ns, kSensor0Ns + i * kPeriodNs);
        // The first packet of an estimate maps its stamp to its own arrival (to the double
        // offset's precision at 1.7e18 ns).
        if (i == 0) {
            EXPECT_NEAR(static_cast<double>(out.firings[kFiringsPerPacket - 1].host_time_ns),
                        static_cast<double>(rx), 1000.0);
        }
        missing.push_back(a.missing_before);
    }
    EXPECT_EQ(missing, (std::vector<uint64_t>{0, 0, 0, 3, 0}));
    EXPECT_EQ(chain.stats().loss.missing_packets, 3u);
    EXPECT_EQ(chain.stats().decode[Reject::kNone], 5u);
}

TEST(M8Stream, ARejectedPacketLeavesLossAndClockAlone) {
    std::mt19937 rng(6);
    DecodeStream chain;
    DecodedPacket out;
    Arrival a;
    ASSERT_EQ(chain.Decode(PacketAt(rng, 0), 1000, out, a), Reject::kNone);
    Bytes bad = PacketAt(rng, 1);
    bad.pop_back();  // one byte short of its size
    Arrival b;
    b.missing_before = 99;
    EXPECT_NE(chain.Decode(bad, 2000, out, b), Reject::kNone);
    EXPECT_EQ(b.missing_before, 99u);  // untouched
    const StreamStats st = chain.stats();
    EXPECT_EQ(st.loss.packets, 1u);
    EXPECT_EQ(st.clock.samples, 1u);
    EXPECT_EQ(st.decode.TotalRejected(), 1u);
}

TEST(M8Stream, AClockJumpIsToldWithItsPacket) {
    std::mt19937 rng(7);
    DecodeStream chain;
    DecodedPacket out;
    std::vector<bool> jumps;
    for (int i = 0; i < 10; ++i) {
        // From packet 6 on the sensor's stamps run 5 s ahead (a GPS lock): the host − sensor
        // offset drops far below the estimate, a jump at once.
        const int64_t ahead_ns = i >= 6 ? 5'000'000'000 : 0;
        PacketSpec s = testing::RandomSpec(rng, kTypeM8Full, 5, 0, 0, 2);
        const int64_t t = kSensor0Ns + i * kPeriodNs + ahead_ns;
        s.stamp_seconds = static_cast<uint32_t>(t / 1'000'000'000);
        s.stamp_nanoseconds = static_cast<uint32_t>(t % 1'000'000'000);
        Arrival a;
        ASSERT_EQ(chain.Decode(testing::Encode(s), kSensor0Ns + i * kPeriodNs + kHostMinusSensorNs,
                               out, a),
                  Reject::kNone);
        jumps.push_back(a.clock_jump);
    }
    EXPECT_EQ(jumps, (std::vector<bool>{false, false, false, false, false, false, true, false,
                                        false, false}));
    EXPECT_EQ(chain.stats().clock.jumps, 1u);
}

TEST(M8Stream, AGapRestartsTheFiringSpacingButNotTheLossCount) {
    std::mt19937 rng(8);
    // Stamps 1 % further apart than nominal: plausible, so the decoder measures the spacing.
    const int64_t period = kPeriodNs + kPeriodNs / 100;
    DecodeStream chain;
    DecodedPacket out;
    Arrival a;
    ASSERT_EQ(chain.Decode(PacketAt(rng, 0, period), 1, out, a), Reject::kNone);
    ASSERT_EQ(chain.Decode(PacketAt(rng, 1, period), 2, out, a), Reject::kNone);
    EXPECT_EQ(out.firing_spacing_ns, period / kFiringsPerPacket);
    chain.NoteGap();
    // The next packet follows on at once (a reconnect that lost nothing): still the nominal
    // spacing, as the chain cannot tell.
    ASSERT_EQ(chain.Decode(PacketAt(rng, 2, period), 3, out, a), Reject::kNone);
    EXPECT_EQ(out.firing_spacing_ns, std::llround(DecoderConfig{}.firing_period_ns));
    EXPECT_EQ(a.missing_before, 0u);
    chain.NoteGap();
    // The stamps still count the packets a gap lost.
    ASSERT_EQ(chain.Decode(PacketAt(rng, 5, period), 6, out, a), Reject::kNone);
    EXPECT_EQ(a.missing_before, 2u);
}

TEST(M8Stream, HoleAndGarbageCountedFiringsStamped) {
    std::mt19937 rng(77);
    FramedChain stream;
    stream.chain.loss().BeginCycle();
    std::vector<int64_t> stamps;
    int64_t prev_host = 0;
    bool monotonic = true;
    auto on = [&](const DecodedPacket& p) {
        stamps.push_back(p.stamp_ns);
        for (const Firing& f : p.firings) {
            monotonic = monotonic && f.host_time_ns > prev_host;
            prev_host = f.host_time_ns;
        }
    };
    for (int i = 0; i < 200; ++i) {
        const Bytes b = PacketAt(rng, i);
        const int64_t rx =
            kSensor0Ns + i * kPeriodNs + kHostMinusSensorNs + 50'000 + (i % 7) * 10'000;
        if (i == 50) {
            // Capture hole: the end of packet 50, packets 51-52 and the start of 53 are missing.
            stream.FeedBytes(std::span<const uint8_t>(b.data(), 1000), rx, on);
            stream.NoteGap(b.size() - 1000 + 2 * b.size() + 500);
        } else if (i == 51 || i == 52) {
            continue;
        } else if (i == 53) {
            stream.FeedBytes(std::span<const uint8_t>(b.data() + 500, b.size() - 500), rx, on);
        } else {
            if (i == 120) {
                const Bytes junk(333, 0x42);
                stream.FeedBytes(junk, rx, on);
            }
            stream.FeedBytes(b, rx, on);
        }
    }
    ASSERT_EQ(stamps.size(), 196u);  // 200 − 50, 51, 52, 53
    EXPECT_TRUE(monotonic);
    const StreamStats st = stream.chain.stats();
    EXPECT_EQ(st.decode[Reject::kNone], 196u);
    EXPECT_EQ(st.loss.missing_packets, 4u);
    EXPECT_EQ(st.loss.gaps, 1u);
    EXPECT_EQ(stream.framer.stats().rejects[Reject::kTruncatedByGap], 1u);
    EXPECT_EQ(stream.framer.stats().rejects[Reject::kGarbage], 333u + (kType00Bytes - 500));
    EXPECT_DOUBLE_EQ(stream.chain.loss().CycleCompleteness().Fraction(), 196.0 / 200.0);
    // The least-delayed packets arrive 50 µs after their stamp: the clock maps to that.
    const int64_t last_sensor = kSensor0Ns + 199 * kPeriodNs;
    EXPECT_NEAR(static_cast<double>(stream.chain.clock().HostTimeNs(last_sensor) -
                                    (last_sensor + kHostMinusSensorNs)),
                50'000.0, 1'000.0);
}

}  // namespace
}  // namespace hatch::m8
