// Codec tests (docs/m8-wire.md): a packet worked out by hand byte for byte, the angle tables, the
// check order, the distance unit and the 10 ns quirk of type 0x00, the per-firing times,
// and the malformed corpus in tests/data/m8/malformed/.
#include "hatch/m8/codec.hpp"

#include "../core/enum_table_check.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <numbers>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "hatch/m8/encoder.hpp"
#include "test_packets.hpp"

namespace hatch::m8 {
namespace {

// Bytes from whitespace-separated hex pairs.
std::vector<uint8_t> Hex(const std::string& text) {
    std::vector<uint8_t> out;
    std::istringstream in(text);
    std::string tok;
    while (in >> tok) {
        out.push_back(static_cast<uint8_t>(std::stoul(tok, nullptr, 16)));
    }
    return out;
}

// The hand-made packet, byte by byte: header, firing 0, the trailer; the 49 other firings
// (free to be anything) left zero, which the encoder also writes for a default FiringSpec.
std::vector<uint8_t> WorkedExampleFromHex() {
    std::vector<uint8_t> p(kType00Bytes, 0);
    const auto head =
        Hex("75 BD 7E 97 00 00 19 E8 65 53 F1 00 07 5B CA 00"
            " 00 01 00 00"
            " 05 14 00 00 00 07 A1 20 00 00 00 00 00 00 00 00"
            " 00 00 00 00 00 00 00 00 00 00 00 00 00 0F 42 40"
            " 00 03 D0 90 00 00 00 00 00 00 00 00 00 00 00 00"
            " 00 00 00 00 00 00 00 00 00 00 00 00 00 0C 35 00"
            " 00 00 00 00 00 00 00 00 00 00 00 00 00 00 00 00"
            " 00 00 00 00 00 00 00 00 00 00 00 00 00 0F 42 40"
            " 00 00 00 00 64 00 00 00 00 00 C8 FF 00 00 00 00"
            " 00 00 32 00 00 00 00 00 00 00 C8 00 00 00 00 00"
            " 00 00 00 00");
    EXPECT_EQ(head.size(), 152u);
    std::copy(head.begin(), head.end(), p.begin());
    const auto tail = Hex("65 53 F1 00 07 5B CA 00 00 05 00 00");
    std::copy(tail.begin(), tail.end(), p.begin() + 6620);
    return p;
}

TEST(M8Codec, WorkedExampleEncoderMatchesDocBytes) {
    const auto doc = WorkedExampleFromHex();
    const auto enc = testing::Encode(testing::WorkedExampleSpec());
    ASSERT_EQ(enc.size(), doc.size());
    for (std::size_t i = 0; i < doc.size(); ++i) {
        ASSERT_EQ(enc[i], doc[i]) << "byte " << i;
    }
}

TEST(M8Codec, WorkedExampleDecodes) {
    const auto bytes = WorkedExampleFromHex();
    DecodedPacket d;
    ASSERT_EQ(DecodePacket(bytes, {}, d), Reject::kNone);
    EXPECT_EQ(d.type, kTypeM8Full);
    EXPECT_EQ(d.body_version, 5);
    EXPECT_EQ(d.status, 0);
    EXPECT_DOUBLE_EQ(d.distance_unit_m, 1e-5);
    // Packet stamp 1 700 000 000 123 456 µs, belonging to the last firing.
    EXPECT_EQ(d.stamp_ns, 1'700'000'000'123'456'000LL);
    EXPECT_EQ(d.firings[49].sensor_time_ns, d.stamp_ns);
    EXPECT_EQ(d.firings[0].position, 1300);
    EXPECT_EQ(d.firings[0].distance_raw[0][0], 500'000u);
    EXPECT_EQ(d.firings[0].distance_raw[0][6], 1'000'000u);
    EXPECT_EQ(d.firings[0].distance_raw[0][7], 250'000u);
    EXPECT_EQ(d.firings[0].distance_raw[1][6], 800'000u);
    EXPECT_EQ(d.firings[0].distance_raw[2][6], 1'000'000u);
    EXPECT_EQ(d.firings[0].intensity[0][0], 100);
    EXPECT_EQ(d.firings[0].intensity[0][6], 200);
    EXPECT_EQ(d.firings[0].intensity[0][7], 255);
    EXPECT_EQ(d.firings[0].intensity[1][6], 50);
    EXPECT_EQ(d.firings[0].intensity[2][6], 200);
    for (int l = 1; l <= 5; ++l) {
        EXPECT_EQ(d.firings[0].distance_raw[0][static_cast<std::size_t>(l)], 0u);
    }
    EXPECT_NEAR(HorizontalAngleRad(1300), std::numbers::pi / 4, 1e-12);
}

TEST(M8Codec, HorizontalAngleTableOfSection7) {
    const std::pair<uint16_t, double> cases[] = {
        {0, 0.0},           {1, 0.00060415},    {2600, 1.5707963},   {5199, 3.1409885},
        {5200, -3.1415927}, {7800, -1.5707963}, {10399, -0.00060415}};
    for (const auto& [p, h] : cases) {
        EXPECT_NEAR(HorizontalAngleRad(p), h, 1e-7) << "p = " << p;
    }
}

TEST(M8Codec, EmptyAndTinyInputsRejected) {
    DecodedPacket d;
    EXPECT_EQ(DecodePacket({}, {}, d), Reject::kTooShort);
    const uint8_t three[3] = {0x75, 0xBD, 0x7E};
    EXPECT_EQ(DecodePacket(three, {}, d), Reject::kTooShort);
    const uint8_t sig_only[4] = {0x75, 0xBD, 0x7E, 0x97};
    EXPECT_EQ(DecodePacket(sig_only, {}, d), Reject::kTooShort);
    const uint8_t wrong[4] = {0x75, 0xBD, 0x7E, 0x96};
    EXPECT_EQ(DecodePacket(wrong, {}, d), Reject::kBadSignature);
}

TEST(M8Codec, ValidationOrderFollowsSection6) {
    std::mt19937 rng(7);
    auto base = testing::Encode(testing::RandomSpec(rng, kTypeM8Full, 5, 0));
    DecodedPacket d;
    ASSERT_EQ(DecodePacket(base, {}, d), Reject::kNone);
    // Several faults at once: the earliest check in the order names the reason.
    auto p = base;
    p[0] = 0;     // signature
    p[16] = 1;    // version
    p[6631] = 3;  // status
    EXPECT_EQ(DecodePacket(p, {}, d), Reject::kBadSignature);
    p[0] = 0x75;
    EXPECT_EQ(DecodePacket(p, {}, d), Reject::kBadVersion);
    p[16] = 0;
    EXPECT_EQ(DecodePacket(p, {}, d), Reject::kStatusVersionMismatch);
    p[6631] = 2;
    EXPECT_EQ(DecodePacket(p, {}, d), Reject::kStatusWatchdog);
    p[6631] = 4;  // other status bits are ignored
    EXPECT_EQ(DecodePacket(p, {}, d), Reject::kNone);
    // Size before version: a type-00 header claiming 2224 bytes.
    p = base;
    StoreBe32(p.data() + 4, kType04Bytes);
    p[17] = 9;
    EXPECT_EQ(DecodePacket(p, {}, d), Reject::kSizeTypeMismatch);
    // Type after version: an unknown type with a version fault reports the version.
    p = base;
    p[19] = 0x07;
    p[18] = 1;
    EXPECT_EQ(DecodePacket(p, {}, d), Reject::kBadVersion);
    p[18] = 0;
    EXPECT_EQ(DecodePacket(p, {}, d), Reject::kUnknownType);
}

TEST(M8Codec, DistanceUnitAndTickQuirkByBodyVersion) {
    std::mt19937 rng(11);
    for (uint16_t v = 0; v <= 6; ++v) {
        auto spec = testing::RandomSpec(rng, kTypeM8Full, v, 0);
        spec.stamp_nanoseconds = 987'654'320;
        auto bytes = testing::Encode(spec);
        // The wire field: 10 ns ticks for versions 1-3 ("Type 0x00"), plain ns otherwise.
        const uint32_t field = LoadBe32(bytes.data() + 12);
        EXPECT_EQ(field, (v >= 1 && v <= 3) ? 98'765'432u : 987'654'320u) << "version " << v;
        EXPECT_EQ(LoadBe32(bytes.data() + 6624), field);
        DecodedPacket d;
        ASSERT_EQ(DecodePacket(bytes, {}, d), Reject::kNone);
        EXPECT_DOUBLE_EQ(d.distance_unit_m, v >= 5 ? 1e-5 : 1e-2) << "version " << v;
        EXPECT_EQ(d.stamp_ns,
                  static_cast<int64_t>(spec.stamp_seconds) * 1'000'000'000 + 987'654'320);
    }
    // A plain-ns field ≥ 1e9 is corrupt; the same number of ticks for version 3 is not valid
    // either (≥ 1e8 ticks).
    auto spec = testing::RandomSpec(rng, kTypeM8Full, 5, 0);
    auto bytes = testing::Encode(spec);
    StoreBe32(bytes.data() + 12, 1'000'000'000u);
    DecodedPacket d;
    EXPECT_EQ(DecodePacket(bytes, {}, d), Reject::kBadNanoseconds);
    spec.body_version = 3;
    bytes = testing::Encode(spec);
    StoreBe32(bytes.data() + 12, 100'000'000u);
    EXPECT_EQ(DecodePacket(bytes, {}, d), Reject::kBadNanoseconds);
    StoreBe32(bytes.data() + 12, 99'999'999u);
    EXPECT_EQ(DecodePacket(bytes, {}, d), Reject::kNone);
}

TEST(M8Codec, Type04ReturnIdAndSelection) {
    std::mt19937 rng(3);
    for (uint8_t rid = 0; rid < 3; ++rid) {
        const auto spec = testing::RandomSpec(rng, kTypeM8Reduced, 0, rid);
        const auto bytes = testing::Encode(spec);
        ASSERT_EQ(bytes.size(), kType04Bytes);
        DecodedPacket d;
        for (uint8_t sel = 0; sel < 4; ++sel) {
            DecoderConfig cfg;
            cfg.return_selection = static_cast<ReturnSelection>(sel);
            const Reject want =
                (sel == 3 || sel == rid) ? Reject::kNone : Reject::kReturnIdMismatch;
            EXPECT_EQ(DecodePacket(bytes, cfg, d), want) << int(rid) << " " << int(sel);
        }
        DecoderConfig all;
        all.return_selection = ReturnSelection::kAll;
        ASSERT_EQ(DecodePacket(bytes, all, d), Reject::kNone);
        EXPECT_EQ(d.return_id, rid);
        EXPECT_DOUBLE_EQ(d.distance_unit_m, 1e-5);
        for (std::size_t r = 0; r < 3; ++r) {
            for (std::size_t l = 0; l < 8; ++l) {
                const uint32_t want = r == rid ? spec.firings[7].distance_raw[r][l] : 0u;
                EXPECT_EQ(d.firings[7].distance_raw[r][l], want);
            }
        }
    }
}

TEST(M8Codec, FiringTimesNominalThenMeasured) {
    std::mt19937 rng(5);
    auto spec = testing::RandomSpec(rng, kTypeM8Full, 5, 0);
    spec.stamp_seconds = 100;
    spec.stamp_nanoseconds = 0;
    PacketDecoder dec;
    DecodedPacket d;
    ASSERT_EQ(dec.Decode(testing::Encode(spec), d), Reject::kNone);
    // First packet: nominal spacing 1e9/53828 ≈ 18578 ns back from the stamp ("Timing").
    EXPECT_EQ(d.firing_spacing_ns, 18578);
    EXPECT_EQ(d.firings[49].sensor_time_ns, 100'000'000'000LL);
    EXPECT_EQ(d.firings[0].sensor_time_ns, 100'000'000'000LL - 49 * 18578);
    // Second packet 930 000 ns later (plausible): t_j = t_prev + Δ·(j+1)/50.
    spec.stamp_nanoseconds = 930'000;
    ASSERT_EQ(dec.Decode(testing::Encode(spec), d), Reject::kNone);
    EXPECT_EQ(d.firing_spacing_ns, 18600);
    EXPECT_EQ(d.firings[0].sensor_time_ns, 100'000'000'000LL + 18600);
    EXPECT_EQ(d.firings[49].sensor_time_ns, 100'000'930'000LL);
    // A jump of 5 s (lost packets or a new time base): back to the nominal spacing.
    spec.stamp_seconds = 105;
    ASSERT_EQ(dec.Decode(testing::Encode(spec), d), Reject::kNone);
    EXPECT_EQ(d.firing_spacing_ns, 18578);
    // Backwards in time: nominal as well, never a negative spacing.
    spec.stamp_seconds = 50;
    ASSERT_EQ(dec.Decode(testing::Encode(spec), d), Reject::kNone);
    EXPECT_EQ(d.firing_spacing_ns, 18578);
    EXPECT_EQ(dec.measured_spacing_used(), 1u);
    EXPECT_EQ(dec.nominal_spacing_used(), 3u);
    EXPECT_EQ(dec.counters()[Reject::kNone], 4u);
}

TEST(M8Codec, DecoderConfigValidated) {
    DecoderConfig bad;
    bad.firing_period_ns = 0;
    EXPECT_THROW(PacketDecoder{bad}, std::invalid_argument);
    bad = {};
    bad.spacing_tolerance = 1.5;
    EXPECT_THROW(PacketDecoder{bad}, std::invalid_argument);
}

TEST(M8Codec, RejectNamesAreDistinct) {
    std::set<std::string_view> names;
    for (std::size_t i = 0; i < kRejectCount; ++i) {
        names.insert(RejectName(static_cast<Reject>(i)));
    }
    EXPECT_EQ(names.size(), kRejectCount);
    EXPECT_EQ(names.count("unknown"), 0u);
}

// ---------------------------------------------------------------- malformed corpus
// Each file is named <what>__<expected reason>.bin (generated by tests/m8/make_malformed.cpp).

std::vector<uint8_t> ReadFile(const std::filesystem::path& p) {
    std::ifstream in(p, std::ios::binary);
    return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

TEST(M8Codec, MalformedCorpusRejectedWithExpectedReason) {
    const std::filesystem::path dir = std::filesystem::path(HATCH_TEST_DATA_DIR) / "m8/malformed";
    ASSERT_TRUE(std::filesystem::is_directory(dir)) << dir;
    std::size_t files = 0;
    for (const auto& e : std::filesystem::directory_iterator(dir)) {
        if (e.path().extension() != ".bin") {
            continue;
        }
        const std::string stem = e.path().stem().string();
        const auto sep = stem.find("__");
        ASSERT_NE(sep, std::string::npos) << stem;
        const std::string want = stem.substr(sep + 2);
        const auto bytes = ReadFile(e.path());
        DecodedPacket d;
        const Reject r = DecodePacket(bytes, {}, d);
        EXPECT_EQ(RejectName(r), want) << e.path().filename();
        ++files;
    }
    EXPECT_GE(files, 15u);
}

TEST(M8Codec, NameTablesAreComplete) {
    test::ExpectCompleteTable(kRejectNames, kRejectCount);
    test::ExpectCompleteTable(kReturnSelectionNames, 4);  // kReturn0..kAll, by hand
    EXPECT_EQ(RejectName(Reject::kGarbage), "garbage_bytes");
    EXPECT_EQ(RejectName(Reject::kCount), "unknown");
}

}  // namespace
}  // namespace hatch::m8
