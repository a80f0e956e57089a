#include "hatch/m8/encoder.hpp"

#include <algorithm>

namespace hatch::m8 {

namespace {

void WriteHeader(const PacketSpec& spec, uint32_t size, uint32_t ns_field, uint8_t* p) {
    StoreBe32(p, kSignature);
    StoreBe32(p + 4, size);
    StoreBe32(p + 8, spec.stamp_seconds);
    StoreBe32(p + 12, ns_field);
    p[16] = spec.version[0];
    p[17] = spec.version[1];
    p[18] = spec.version[2];
    p[19] = spec.type;
}

}  // namespace

std::size_t EncodedSize(const PacketSpec& spec) {
    switch (spec.type) {
        case kTypeM8Full:
            return kType00Bytes;
        case kTypeM8Reduced:
            return kType04Bytes;
        default:
            return 0;
    }
}

std::size_t EncodePacket(const PacketSpec& spec, std::span<uint8_t> out) {
    const std::size_t size = EncodedSize(spec);
    if (size == 0 || out.size() < size) {
        return 0;
    }
    uint8_t* p = out.data();
    std::fill(p, p + size, uint8_t{0});
    if (spec.type == kTypeM8Full) {
        // The quirk (docs/m8-wire.md "Type 0x00"): body versions 1–3 count 10 ns ticks.
        const bool ticks = spec.body_version >= 1 && spec.body_version <= 3;
        const uint32_t ns_field = ticks ? spec.stamp_nanoseconds / 10 : spec.stamp_nanoseconds;
        WriteHeader(spec, static_cast<uint32_t>(size), ns_field, p);
        for (std::size_t k = 0; k < kFiringsPerPacket; ++k) {
            const FiringSpec& f = spec.firings[k];
            uint8_t* fp = p + 20 + 132 * k;
            StoreBe16(fp, f.position);
            for (std::size_t r = 0; r < kReturns; ++r) {
                for (std::size_t l = 0; l < kLasers; ++l) {
                    StoreBe32(fp + 4 + 4 * (8 * r + l), f.distance_raw[r][l]);
                    fp[100 + 8 * r + l] = f.intensity[r][l];
                }
            }
            for (std::size_t l = 0; l < kLasers; ++l) {
                fp[124 + l] = f.laser_status[l];
            }
        }
        StoreBe32(p + 6620, spec.stamp_seconds);
        StoreBe32(p + 6624, ns_field);
        StoreBe16(p + 6628, spec.body_version);
        StoreBe16(p + 6630, spec.status);
    } else {
        WriteHeader(spec, static_cast<uint32_t>(size), spec.stamp_nanoseconds, p);
        StoreBe16(p + 20, spec.status);
        p[22] = spec.return_id;
        const std::size_t r = std::min<std::size_t>(spec.return_id, kReturns - 1);
        for (std::size_t k = 0; k < kFiringsPerPacket; ++k) {
            const FiringSpec& f = spec.firings[k];
            uint8_t* fp = p + 24 + 44 * k;
            StoreBe16(fp, f.position);
            for (std::size_t l = 0; l < kLasers; ++l) {
                StoreBe32(fp + 4 + 4 * l, f.distance_raw[r][l]);
                fp[36 + l] = f.intensity[r][l];
            }
        }
    }
    return size;
}

}  // namespace hatch::m8
