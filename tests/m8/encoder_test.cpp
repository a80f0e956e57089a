// Encoder → decoder round trips over packet types × body versions × return ids/selections,
// with a fixed seed so a failure reproduces.
#include "hatch/m8/encoder.hpp"

#include <gtest/gtest.h>

#include <random>
#include <tuple>

#include "hatch/m8/codec.hpp"
#include "test_packets.hpp"

namespace hatch::m8 {
namespace {

// (type, body version, return id / selection)
using Param = std::tuple<uint8_t, uint16_t, uint8_t>;

class M8RoundTrip : public ::testing::TestWithParam<Param> {};

TEST_P(M8RoundTrip, EncodeDecodeIsIdentity) {
    const auto [type, version, rid] = GetParam();
    // Seed from the parameters: every case differs, every run is the same.
    std::mt19937 rng(0xdeadbeefu ^ (uint32_t{type} << 16) ^ (uint32_t{version} << 8) ^ rid);
    for (int rep = 0; rep < 20; ++rep) {
        const auto start = static_cast<uint16_t>(std::uniform_int_distribution<int>(0, 10399)(rng));
        const PacketSpec spec = testing::RandomSpec(rng, type, version, rid, start, 2);
        const auto bytes = testing::Encode(spec);
        ASSERT_EQ(bytes.size(), type == kTypeM8Full ? kType00Bytes : kType04Bytes);
        DecoderConfig cfg;
        cfg.return_selection =
            type == kTypeM8Full ? ReturnSelection::kAll : static_cast<ReturnSelection>(rid);
        DecodedPacket d;
        ASSERT_EQ(DecodePacket(bytes, cfg, d), Reject::kNone);
        EXPECT_EQ(d.type, type);
        EXPECT_EQ(d.stamp_ns, int64_t{spec.stamp_seconds} * 1'000'000'000 + spec.stamp_nanoseconds);
        if (type == kTypeM8Full) {
            EXPECT_EQ(d.body_version, version);
        } else {
            EXPECT_EQ(d.return_id, rid);
        }
        for (std::size_t k = 0; k < 50; ++k) {
            EXPECT_EQ(d.firings[k].position, spec.firings[k].position);
            for (std::size_t r = 0; r < 3; ++r) {
                const bool carried = type == kTypeM8Full || r == rid;
                for (std::size_t l = 0; l < 8; ++l) {
                    ASSERT_EQ(d.firings[k].distance_raw[r][l],
                              carried ? spec.firings[k].distance_raw[r][l] : 0u);
                    ASSERT_EQ(d.firings[k].intensity[r][l],
                              carried ? spec.firings[k].intensity[r][l] : 0);
                }
            }
        }
        // Re-encoding the decoded content reproduces the bytes exactly.
        PacketSpec again = spec;
        for (std::size_t k = 0; k < 50; ++k) {
            again.firings[k].position = d.firings[k].position;
            again.firings[k].distance_raw = d.firings[k].distance_raw;
            again.firings[k].intensity = d.firings[k].intensity;
        }
        EXPECT_EQ(testing::Encode(again), bytes);
    }
}

INSTANTIATE_TEST_SUITE_P(Type00,
                         M8RoundTrip,
                         ::testing::Combine(::testing::Values(kTypeM8Full),
                                            ::testing::Values(0, 1, 2, 3, 4, 5, 6),
                                            ::testing::Values(0)));
INSTANTIATE_TEST_SUITE_P(Type04,
                         M8RoundTrip,
                         ::testing::Combine(::testing::Values(kTypeM8Reduced),
                                            ::testing::Values(0),
                                            ::testing::Values(0, 1, 2)));

TEST(M8Encoder, RejectsSmallBufferAndUnknownType) {
    PacketSpec spec;
    std::vector<uint8_t> small(kType00Bytes - 1, 0xAA);
    EXPECT_EQ(EncodePacket(spec, small), 0u);
    EXPECT_EQ(small[0], 0xAA);  // nothing written
    spec.type = 0x06;
    std::vector<uint8_t> big(kType00Bytes);
    EXPECT_EQ(EncodedSize(spec), 0u);
    EXPECT_EQ(EncodePacket(spec, big), 0u);
}

TEST(M8Encoder, HeaderAndBodyStampsIdentical) {
    std::mt19937 rng(1);
    const auto spec = testing::RandomSpec(rng, kTypeM8Full, 2, 0);
    const auto b = testing::Encode(spec);
    // A simulator writes identical header and body stamps (docs/m8-wire.md "Type 0x00").
    EXPECT_TRUE(std::equal(b.begin() + 8, b.begin() + 16, b.begin() + 6620));
    EXPECT_EQ(LoadBe16(b.data() + 6628), 2);
}

}  // namespace
}  // namespace hatch::m8
