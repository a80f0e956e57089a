// Byte-order helpers: fields are read with memcpy and an explicit order, never by casting a
// pointer (no alignment or aliasing trap, any host's byte order). Private to the capture room.
#pragma once

#include <cstdint>
#include <cstring>

namespace hatch::capture::detail {

inline uint16_t Swap16(uint16_t v) {
    return static_cast<uint16_t>((v >> 8) | (v << 8));
}
inline uint32_t Swap32(uint32_t v) {
    return __builtin_bswap32(v);
}
inline uint64_t Swap64(uint64_t v) {
    return __builtin_bswap64(v);
}

inline uint16_t LoadBe16(const uint8_t* p) {
    return static_cast<uint16_t>((static_cast<unsigned>(p[0]) << 8) | p[1]);
}
inline uint32_t LoadBe32(const uint8_t* p) {
    uint32_t v;
    std::memcpy(&v, p, 4);
    return Swap32(v);
}
inline uint16_t LoadLe16(const uint8_t* p) {
    return static_cast<uint16_t>((static_cast<unsigned>(p[1]) << 8) | p[0]);
}
inline uint32_t LoadLe32(const uint8_t* p) {
    uint32_t v;
    std::memcpy(&v, p, 4);
    return v;
}
/// Loads in the file's order: `swap` is true when the file's order differs from the host's
/// (the host is little-endian: every Linux target of hatchd).
inline uint16_t Load16(const uint8_t* p, bool big_endian) {
    return big_endian ? LoadBe16(p) : LoadLe16(p);
}
inline uint32_t Load32(const uint8_t* p, bool big_endian) {
    return big_endian ? LoadBe32(p) : LoadLe32(p);
}
inline uint64_t Load64(const uint8_t* p, bool big_endian) {
    uint64_t v;
    std::memcpy(&v, p, 8);
    return big_endian ? Swap64(v) : v;
}

inline void StoreBe16(uint8_t* p, uint16_t v) {
    p[0] = static_cast<uint8_t>(v >> 8);
    p[1] = static_cast<uint8_t>(v);
}
inline void StoreBe32(uint8_t* p, uint32_t v) {
    v = Swap32(v);
    std::memcpy(p, &v, 4);
}
inline void Store16(uint8_t* p, uint16_t v, bool big_endian) {
    if (!big_endian) {
        std::memcpy(p, &v, 2);
    } else {
        StoreBe16(p, v);
    }
}
inline void Store32(uint8_t* p, uint32_t v, bool big_endian) {
    if (big_endian)
        v = Swap32(v);
    std::memcpy(p, &v, 4);
}
inline void Store64(uint8_t* p, uint64_t v, bool big_endian) {
    if (big_endian)
        v = Swap64(v);
    std::memcpy(p, &v, 8);
}

static_assert(__BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__, "hatchd targets little-endian Linux");

}  // namespace hatch::capture::detail
