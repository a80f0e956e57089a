// M8 packet writer: the mirror of the codec (docs/m8-wire.md), shared with the simulator and
// the tests. Pure: writes into a caller-provided buffer.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>

#include "hatch/m8/codec.hpp"

namespace hatch::m8 {

/// One firing to write. For type 0x04 only return slot `PacketSpec::return_id` is written.
struct FiringSpec {
    uint16_t position = 0;
    std::array<std::array<uint32_t, kLasers>, kReturns> distance_raw{};
    std::array<std::array<uint8_t, kLasers>, kReturns> intensity{};
    std::array<uint8_t, kLasers> laser_status{};  ///< type 0x00 only; "always 0" ("Type 0x00")
};

/// Everything a packet carries. The stamp is given in plain nanoseconds; the writer puts it in
/// 10 ns ticks for type 0x00 body versions 1–3 (the quirk), identically in header and body.
struct PacketSpec {
    uint8_t type = kTypeM8Full;  ///< kTypeM8Full or kTypeM8Reduced
    uint32_t stamp_seconds = 0;
    uint32_t stamp_nanoseconds = 0;
    uint16_t body_version = 5;  ///< type 0x00 only
    uint16_t status = 0;
    uint8_t return_id = 0;                    ///< type 0x04 only
    std::array<uint8_t, 3> version{0, 1, 0};  ///< header API version; anything but 0.1.0 is invalid
    std::array<FiringSpec, kFiringsPerPacket> firings{};
};

/// Size of the packet `spec` describes (6632 or 2224), or 0 for a type the writer does not know.
std::size_t EncodedSize(const PacketSpec& spec);

/// Writes the packet; returns the bytes written, or 0 when `out` is too small or the type is
/// not 0x00/0x04 (nothing written then).
std::size_t EncodePacket(const PacketSpec& spec, std::span<uint8_t> out);

}  // namespace hatch::m8
