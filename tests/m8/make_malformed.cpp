// Writes the malformed corpus of tests/data/m8/malformed/ (run once; the files are committed):
//   m8_make_malformed <dir>
// Each file is <what>__<expected reject name>.bin; codec_test checks every one of them.
//   m8_make_malformed --fuzz-seeds <dir>
// writes the seed corpus of tests/fuzz/m8_fuzz.cpp instead (first byte: its chunking seed).
#include <cstdio>
#include <fstream>
#include <random>
#include <string>
#include <vector>

#include "hatch/m8/encoder.hpp"
#include "test_packets.hpp"

namespace {

using hatch::m8::StoreBe16;
using hatch::m8::StoreBe32;
using Bytes = std::vector<uint8_t>;

void Write(const std::string& dir, const std::string& name, const Bytes& b) {
    std::ofstream out(dir + "/" + name + ".bin", std::ios::binary);
    out.write(reinterpret_cast<const char*>(b.data()), static_cast<std::streamsize>(b.size()));
}

}  // namespace

int WriteFuzzSeeds(const std::string& dir) {
    namespace m8 = hatch::m8;
    std::mt19937 rng(0xF00D);
    const Bytes a = m8::testing::Encode(m8::testing::RandomSpec(rng, m8::kTypeM8Full, 5, 0));
    const Bytes b = m8::testing::Encode(m8::testing::RandomSpec(rng, m8::kTypeM8Reduced, 0, 1));
    const Bytes c = m8::testing::Encode(m8::testing::RandomSpec(rng, m8::kTypeM8Full, 2, 0));
    Bytes s{0x03};
    s.insert(s.end(), a.begin(), a.end());
    Write(dir, "type00_v5", s);
    s = {0x07};
    s.insert(s.end(), b.begin(), b.end());
    s.insert(s.end(), b.begin(), b.end());
    Write(dir, "type04_two", s);
    s = {0x80, 0x11, 0x75, 0xBD, 0x7E, 0x97, 0x00};
    s.insert(s.end(), c.begin(), c.end());
    s.insert(s.end(), {0x75, 0xBD, 0x7E});
    s.insert(s.end(), b.begin(), b.begin() + 600);
    Write(dir, "garbage_mix", s);
    return 0;
}

int main(int argc, char** argv) {
    if (argc == 3 && std::string(argv[1]) == "--fuzz-seeds") {
        return WriteFuzzSeeds(argv[2]);
    }
    if (argc != 2) {
        std::fprintf(stderr, "usage: %s DIR | --fuzz-seeds DIR\n", argv[0]);
        return 2;
    }
    const std::string dir = argv[1];
    namespace m8 = hatch::m8;
    std::mt19937 rng(0xC0FFEE);  // fixed: the corpus must not change between runs
    const Bytes t04 = m8::testing::Encode(m8::testing::RandomSpec(rng, m8::kTypeM8Reduced, 0, 0));
    const Bytes t00 = m8::testing::Encode(m8::testing::RandomSpec(rng, m8::kTypeM8Full, 5, 0));

    Write(dir, "empty__too_short", {});
    Write(dir, "three_bytes__too_short", Bytes(t04.begin(), t04.begin() + 3));
    Write(dir, "header_cut_at_12__too_short", Bytes(t04.begin(), t04.begin() + 12));
    Write(dir, "header_only__length_mismatch", Bytes(t04.begin(), t04.begin() + 20));
    Write(dir, "short_by_one__length_mismatch", Bytes(t04.begin(), t04.end() - 1));
    Bytes b = t04;
    b.push_back(0);
    Write(dir, "long_by_one__length_mismatch", b);
    Write(dir, "type00_truncated_mid_firing__length_mismatch",
          Bytes(t00.begin(), t00.begin() + 20 + 132 * 10 + 50));
    b = t04;
    b[3] = 0x96;
    Write(dir, "wrong_signature__bad_signature", b);
    b = t04;
    b[17] = 2;
    Write(dir, "version_0_2_0__bad_version", b);
    b = t04;
    b[16] = 1;
    Write(dir, "version_1_1_0__bad_version", b);
    b = t04;
    b[19] = 0x07;
    Write(dir, "type_0x07__unknown_type", b);
    b = Bytes(624, 0);
    std::copy(t04.begin(), t04.begin() + 20, b.begin());
    StoreBe32(b.data() + 4, 624);
    b[19] = 0x06;
    Write(dir, "type_0x06_m1__unsupported_type", b);
    b = t04;
    StoreBe16(b.data() + 20, 1);
    Write(dir, "status_bit0__status_version_mismatch", b);
    b = t04;
    StoreBe16(b.data() + 20, 2);
    Write(dir, "status_bit1__status_watchdog", b);
    b = t00;
    StoreBe16(b.data() + 6630, 3);
    Write(dir, "type00_status_bits01__status_version_mismatch", b);
    b = t04;
    StoreBe32(b.data() + 4, 6632);
    Write(dir, "size_lie_type04_says_6632__size_type_mismatch", b);
    b = t00;
    StoreBe32(b.data() + 4, 2224);
    Write(dir, "size_lie_type00_says_2224__size_type_mismatch", b);
    b = t04;
    StoreBe32(b.data() + 4, 8);
    Write(dir, "size_field_8__bad_size", b);
    b = t04;
    StoreBe32(b.data() + 4, 0xFFFFFFFFu);
    Write(dir, "size_field_4G__bad_size", b);
    b = t04;
    StoreBe32(b.data() + 24 + 44 * 17, 10400u << 16);
    Write(dir, "position_10400__bad_position", b);
    b = t04;
    StoreBe32(b.data() + 12, 1'000'000'000u);
    Write(dir, "nanoseconds_1e9__bad_nanoseconds", b);
    b = t04;
    b[22] = 3;
    Write(dir, "return_id_3__bad_return_id", b);
    b = t04;
    b[22] = 1;
    Write(dir, "return_id_1_vs_selection_0__return_id_mismatch", b);
    return 0;
}
