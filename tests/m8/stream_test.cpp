// The whole receive chain: bytes with a hole and garbage → framed, decoded, loss counted from
// the stamps, every firing stamped with a host time next to its sensor time.
#include "hatch/m8/stream.hpp"

#include <gtest/gtest.h>

#include <random>
#include <vector>

#include "hatch/m8/encoder.hpp"
#include "test_packets.hpp"

namespace hatch::m8 {
namespace {

using Bytes = std::vector<uint8_t>;
constexpr int64_t kPeriodNs = 928'900;
constexpr int64_t kSensor0Ns = 1'700'000'000'000'000'000LL;
constexpr int64_t kHostMinusSensorNs = 3'000'000'000LL - kSensor0Ns;  // host = sensor + this

Bytes PacketAt(std::mt19937& rng, int i) {
    PacketSpec s =
        testing::RandomSpec(rng, kTypeM8Full, 5, 0, static_cast<uint16_t>((i * 97) % 10400), 2);
    const int64_t t = kSensor0Ns + i * kPeriodNs;
    s.stamp_seconds = static_cast<uint32_t>(t / 1'000'000'000);
    s.stamp_nanoseconds = static_cast<uint32_t>(t % 1'000'000'000);
    return testing::Encode(s);
}

TEST(M8Stream, EmptyInput) {
    DecodeStream stream;
    int n = 0;
    stream.FeedBytes({}, 0, [&](const DecodedPacket&) { ++n; });
    EXPECT_EQ(n, 0);
    EXPECT_EQ(stream.stats().decode[Reject::kNone], 0u);
}

TEST(M8Stream, HoleAndGarbageCountedFiringsStamped) {
    std::mt19937 rng(77);
    DecodeStream stream;
    stream.loss().BeginCycle();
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
    const StreamStats st = stream.stats();
    EXPECT_EQ(st.decode[Reject::kNone], 196u);
    EXPECT_EQ(st.loss.missing_packets, 4u);
    EXPECT_EQ(st.loss.gaps, 1u);
    EXPECT_EQ(st.framer.rejects[Reject::kTruncatedByGap], 1u);
    EXPECT_EQ(st.framer.rejects[Reject::kGarbage], 333u + (kType00Bytes - 500));
    EXPECT_DOUBLE_EQ(stream.loss().CycleCompleteness().Fraction(), 196.0 / 200.0);
    // The least-delayed packets arrive 50 µs after their stamp: the clock maps to that.
    const int64_t last_sensor = kSensor0Ns + 199 * kPeriodNs;
    EXPECT_NEAR(static_cast<double>(stream.clock().HostTimeNs(last_sensor) -
                                    (last_sensor + kHostMinusSensorNs)),
                50'000.0, 1'000.0);
}

}  // namespace
}  // namespace hatch::m8
