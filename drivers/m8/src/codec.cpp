#include "hatch/m8/codec.hpp"

#include <cmath>
#include <numbers>
#include <stdexcept>
#include <string>

namespace hatch::m8 {

namespace {

// The packet layouts of docs/m8-wire.md "Type 0x00" and "Type 0x04" as data. Offsets are
// absolute for packet fields and relative to the firing start for firing fields.
struct Layout {
    std::size_t packet_bytes;
    std::size_t first_firing;   // absolute offset of firing 0
    std::size_t firing_stride;  // bytes per firing
    std::size_t distance;       // rel: u32 distance[r][l] at distance + 4·(8r + l)
    std::size_t intensity;      // rel: u8 intensity[r][l] at intensity + 8r + l
    int returns;                // returns carried per laser
    std::size_t status;         // absolute offset of the u16 status
};

constexpr Layout kLayout00{kType00Bytes, 20, 132, 4, 100, kReturns, 6630};
constexpr Layout kLayout04{kType04Bytes, 24, 44, 4, 36, 1, 20};
constexpr std::size_t kBodyVersionOffset00 = 6628;  // u16 API version ("Type 0x00")
constexpr std::size_t kReturnIdOffset04 = 22;       // u8 return_id ("Type 0x04")

// A size field above this is never a packet (type 0x01 with ~87k points); rejecting it bounds
// what a framer may skip on the word of an unchecked field.
constexpr uint32_t kMaxSizeField = 1u << 20;

constexpr int64_t kNsPerSecond = 1'000'000'000;

static_assert(kLayout00.first_firing + kFiringsPerPacket * kLayout00.firing_stride + 12 ==
              kType00Bytes);
static_assert(kLayout04.first_firing + kFiringsPerPacket * kLayout04.firing_stride == kType04Bytes);
static_assert(kLayout00.intensity + kReturns * kLasers + kLasers == kLayout00.firing_stride);

// "Type 0x00": body versions 1–3 carry the fraction in 10 ns ticks; 0, 4, 5… in plain ns.
int64_t NanosecondsFromField(uint32_t field, uint8_t type, uint16_t body_version) {
    const bool ticks = type == kTypeM8Full && body_version >= 1 && body_version <= 3;
    return ticks ? static_cast<int64_t>(field) * 10 : static_cast<int64_t>(field);
}

// Fills distances, intensities and positions; returns kBadPosition on a count ≥ 10400.
Reject DecodeFirings(const uint8_t* base, const Layout& lay, int first_return, DecodedPacket& out) {
    for (int k = 0; k < kFiringsPerPacket; ++k) {
        const uint8_t* f =
            base + lay.first_firing + static_cast<std::size_t>(k) * lay.firing_stride;
        Firing& fo = out.firings[static_cast<std::size_t>(k)];
        fo.position = LoadBe16(f);
        if (fo.position >= kEncoderCounts) {
            return Reject::kBadPosition;
        }
        fo.host_time_ns = 0;
        for (int r = 0; r < kReturns; ++r) {
            auto& dist = fo.distance_raw[static_cast<std::size_t>(r)];
            auto& inten = fo.intensity[static_cast<std::size_t>(r)];
            const int wire_r = r - first_return;  // index of this return in the packet
            if (wire_r < 0 || wire_r >= lay.returns) {
                dist.fill(0);
                inten.fill(0);
                continue;
            }
            const uint8_t* d = f + lay.distance + static_cast<std::size_t>(wire_r) * 4 * kLasers;
            const uint8_t* in = f + lay.intensity + static_cast<std::size_t>(wire_r) * kLasers;
            for (std::size_t l = 0; l < kLasers; ++l) {
                dist[l] = LoadBe32(d + 4 * l);
                inten[l] = in[l];
            }
        }
    }
    return Reject::kNone;
}

}  // namespace

uint64_t RejectCounters::TotalRejected() const {
    uint64_t n = 0;
    for (std::size_t i = 1; i < kRejectCount; ++i) {
        if (i != static_cast<std::size_t>(Reject::kGarbage)) {
            n += by_reason[i];
        }
    }
    return n;
}

bool ReadHeader(std::span<const uint8_t> bytes, Header& out) {
    if (bytes.size() < kHeaderBytes) {
        return false;
    }
    const uint8_t* p = bytes.data();
    out.signature = LoadBe32(p);
    out.size = LoadBe32(p + 4);
    out.seconds = LoadBe32(p + 8);
    out.nanoseconds = LoadBe32(p + 12);
    out.version_major = p[16];
    out.version_minor = p[17];
    out.version_patch = p[18];
    out.type = p[19];
    return true;
}

Reject CheckHeader(const Header& h) {
    // The order of docs/m8-wire.md "Header": signature → size → version → type.
    if (h.signature != kSignature) {
        return Reject::kBadSignature;
    }
    if (h.size < kHeaderBytes || h.size > kMaxSizeField) {
        return Reject::kBadSize;
    }
    bool size_ok = true;
    switch (h.type) {
        case kTypeM8Full:
            size_ok = h.size == kType00Bytes;
            break;
        case kTypeM8Reduced:
            size_ok = h.size == kType04Bytes;
            break;
        case kTypeM1:
            size_ok = h.size == 624 || h.size == 1024;
            break;  // type 0x06: another sensor's
        case kTypePointList:
            size_ok = h.size >= 36 && (h.size - 36) % 12 == 0;
            break;  // type 0x01: not an M8's
        default:
            break;
    }
    if (!size_ok) {
        return Reject::kSizeTypeMismatch;
    }
    if (h.version_major != 0 || h.version_minor != 1 || h.version_patch != 0) {
        return Reject::kBadVersion;
    }
    if (h.type == kTypePointList || h.type == kTypeM1) {
        return Reject::kUnsupportedType;
    }
    if (h.type != kTypeM8Full && h.type != kTypeM8Reduced) {
        return Reject::kUnknownType;
    }
    return Reject::kNone;
}

double HorizontalAngleRad(uint16_t position) {
    const int p = (static_cast<int>(position) + kEncoderCounts / 2) % kEncoderCounts;
    return 2.0 * std::numbers::pi * static_cast<double>(p) / kEncoderCounts - std::numbers::pi;
}

Reject DecodePacket(std::span<const uint8_t> bytes,
                    const DecoderConfig& config,
                    DecodedPacket& out) {
    if (bytes.size() < 4) {
        return Reject::kTooShort;
    }
    if (LoadBe32(bytes.data()) != kSignature) {
        return Reject::kBadSignature;
    }
    Header h;
    if (!ReadHeader(bytes, h)) {
        return Reject::kTooShort;
    }
    // Size step of the check order, in three: the field is sane, it fits the type, the buffer holds
    // exactly that many bytes (a short buffer is never read past its end).
    Reject r = CheckHeader(h);
    if (r == Reject::kBadSize || r == Reject::kSizeTypeMismatch) {
        return r;
    }
    if (bytes.size() != h.size) {
        return Reject::kLengthMismatch;
    }
    if (r != Reject::kNone) {
        return r;
    }
    const uint8_t* p = bytes.data();
    const Layout& lay = h.type == kTypeM8Full ? kLayout00 : kLayout04;
    out.type = h.type;
    out.status = LoadBe16(p + lay.status);
    if ((out.status & kStatusBitVersionMismatch) != 0) {
        return Reject::kStatusVersionMismatch;
    }
    if ((out.status & kStatusBitWatchdog) != 0) {
        return Reject::kStatusWatchdog;
    }
    int first_return = 0;
    if (h.type == kTypeM8Full) {
        out.body_version = LoadBe16(p + kBodyVersionOffset00);
        out.return_id = 0;
        // "Type 0x00": 10 µm from API version 5 on, 10 mm before.
        out.distance_unit_m = out.body_version >= 5 ? 1e-5 : 1e-2;
    } else {
        out.body_version = 0;
        out.return_id = p[kReturnIdOffset04];
        out.distance_unit_m = 1e-5;  // "Type 0x04": always 10 µm
    }
    const int64_t ns = NanosecondsFromField(h.nanoseconds, h.type, out.body_version);
    if (ns >= kNsPerSecond) {
        return Reject::kBadNanoseconds;
    }
    if (h.type == kTypeM8Reduced) {
        if (out.return_id > 2) {
            return Reject::kBadReturnId;
        }
        if (config.return_selection != ReturnSelection::kAll &&
            static_cast<uint8_t>(config.return_selection) != out.return_id) {
            return Reject::kReturnIdMismatch;
        }
        first_return = out.return_id;
    }
    r = DecodeFirings(p, lay, first_return, out);
    if (r != Reject::kNone) {
        return r;
    }
    // "Timing": the stamp belongs to the last firing; the header copy is read, as the vendor's.
    out.stamp_ns = static_cast<int64_t>(h.seconds) * kNsPerSecond + ns;
    const auto spacing = static_cast<int64_t>(std::llround(config.firing_period_ns));
    out.firing_spacing_ns = spacing;
    for (int k = 0; k < kFiringsPerPacket; ++k) {
        out.firings[static_cast<std::size_t>(k)].sensor_time_ns =
            out.stamp_ns - static_cast<int64_t>(kFiringsPerPacket - 1 - k) * spacing;
    }
    return Reject::kNone;
}

PacketDecoder::PacketDecoder(const DecoderConfig& config) : config_(config) {
    if (!(config_.firing_period_ns > 0.0 && config_.firing_period_ns < 1e9)) {
        throw std::invalid_argument("m8 decoder: firing_period_ns must be in (0, 1e9), got " +
                                    std::to_string(config_.firing_period_ns));
    }
    if (!(config_.spacing_tolerance >= 0.0 && config_.spacing_tolerance < 1.0)) {
        throw std::invalid_argument("m8 decoder: spacing_tolerance must be in [0, 1), got " +
                                    std::to_string(config_.spacing_tolerance));
    }
    if (static_cast<unsigned>(config_.return_selection) > 3u) {
        throw std::invalid_argument("m8 decoder: return_selection must be 0, 1, 2 or all");
    }
}

Reject PacketDecoder::Decode(std::span<const uint8_t> bytes, DecodedPacket& out) {
    const Reject r = DecodePacket(bytes, config_, out);
    counters_.Add(r);
    if (r != Reject::kNone) {
        return r;
    }
    // "Timing": t_j = t_prev + (t_cur − t_prev)·(j + 1)/50 when the interval is plausible; a
    // loss or a clock jump falls back to the nominal spacing DecodePacket used.
    if (have_prev_) {
        const int64_t delta = out.stamp_ns - prev_stamp_ns_;
        const double nominal = config_.firing_period_ns * kFiringsPerPacket;
        const double lo = nominal * (1.0 - config_.spacing_tolerance);
        const double hi = nominal * (1.0 + config_.spacing_tolerance);
        const auto delta_d = static_cast<double>(delta);
        if (delta_d >= lo && delta_d <= hi) {
            for (int k = 0; k < kFiringsPerPacket; ++k) {
                out.firings[static_cast<std::size_t>(k)].sensor_time_ns =
                    prev_stamp_ns_ + delta * (k + 1) / kFiringsPerPacket;
            }
            out.firing_spacing_ns = delta / kFiringsPerPacket;
            ++measured_spacing_used_;
        } else {
            ++nominal_spacing_used_;
        }
    } else {
        ++nominal_spacing_used_;
    }
    have_prev_ = true;
    prev_stamp_ns_ = out.stamp_ns;
    return r;
}

}  // namespace hatch::m8
