// Test helpers shared by the m8 tests: seeded random packet specs and the §7 worked example.
#pragma once

#include <cstdint>
#include <random>
#include <vector>

#include "hatch/m8/encoder.hpp"

namespace hatch::m8::testing {

/// A packet spec with random distances/intensities and a steady encoder run starting at
/// `position0`, stepping `step` counts per firing.
inline PacketSpec RandomSpec(std::mt19937& rng,
                             uint8_t type,
                             uint16_t body_version,
                             uint8_t return_id,
                             uint16_t position0 = 0,
                             int step = 2) {
    PacketSpec s;
    s.type = type;
    s.body_version = body_version;
    s.return_id = return_id;
    s.stamp_seconds = std::uniform_int_distribution<uint32_t>(0, 2'000'000'000u)(rng);
    // Multiples of 10 ns survive the 10 ns tick quirk exactly.
    s.stamp_nanoseconds = std::uniform_int_distribution<uint32_t>(0, 99'999'999u)(rng) * 10u;
    std::uniform_int_distribution<uint32_t> dist(0, 20'000'000u);
    std::uniform_int_distribution<int> inten(0, 255);
    std::bernoulli_distribution zero(0.1);
    for (std::size_t k = 0; k < s.firings.size(); ++k) {
        FiringSpec& f = s.firings[k];
        f.position =
            static_cast<uint16_t>((position0 + static_cast<int>(k) * step + 10400 * 4) % 10400);
        for (std::size_t r = 0; r < 3; ++r) {
            for (std::size_t l = 0; l < 8; ++l) {
                f.distance_raw[r][l] = zero(rng) ? 0u : dist(rng);
                f.intensity[r][l] = static_cast<uint8_t>(inten(rng));
            }
        }
    }
    return s;
}

inline std::vector<uint8_t> Encode(const PacketSpec& spec) {
    std::vector<uint8_t> out(EncodedSize(spec));
    EncodePacket(spec, out);
    return out;
}

/// The firing-0 values of the §7 worked example (type 00, body version 5).
inline PacketSpec WorkedExampleSpec() {
    PacketSpec s;
    s.type = kTypeM8Full;
    s.body_version = 5;
    s.stamp_seconds = 1'700'000'000u;
    s.stamp_nanoseconds = 123'456'000u;
    FiringSpec& f = s.firings[0];
    f.position = 1300;
    f.distance_raw[0][0] = 500'000;
    f.intensity[0][0] = 100;
    f.distance_raw[0][6] = 1'000'000;
    f.intensity[0][6] = 200;
    f.distance_raw[1][6] = 800'000;
    f.intensity[1][6] = 50;
    f.distance_raw[2][6] = 1'000'000;
    f.intensity[2][6] = 200;
    f.distance_raw[0][7] = 250'000;
    f.intensity[0][7] = 255;
    return s;
}

}  // namespace hatch::m8::testing
