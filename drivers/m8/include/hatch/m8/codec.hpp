// Quanergy M8 packet codec: the wire format of docs/m8-wire.md, validated in the order its
// "Header" gives, decoded into a caller-owned DecodedPacket without allocating. Pure.
#pragma once

#include "hatch/enum_table.hpp"

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>
#include <string_view>

namespace hatch::m8 {

// ---------------------------------------------------------------- wire constants (docs/m8-wire.md)
inline constexpr uint32_t kSignature = 0x75BD7E97u;
inline constexpr std::size_t kHeaderBytes = 20;
inline constexpr std::size_t kType00Bytes = 6632;  ///< "Type 0x00"; the user guide's table 4
inline constexpr std::size_t kType04Bytes = 2224;  ///< "Type 0x04"; the user guide's table 6
inline constexpr std::size_t kMaxPacketBytes = kType00Bytes;
inline constexpr uint8_t kTypeM8Full = 0x00;
inline constexpr uint8_t kTypePointList = 0x01;
inline constexpr uint8_t kTypeM8Reduced = 0x04;
inline constexpr uint8_t kTypeM1 = 0x06;
inline constexpr int kFiringsPerPacket = 50;
inline constexpr int kLasers = 8;
inline constexpr int kReturns = 3;
inline constexpr int kEncoderCounts = 10400;      ///< "Geometry"
inline constexpr double kFiringRateHz = 53828.0;  ///< "Timing"
inline constexpr uint16_t kStatusBitVersionMismatch = 1u << 0;
inline constexpr uint16_t kStatusBitWatchdog = 1u << 1;

/// Default vertical angles of "Geometry", laser index 0 (lowest) to 7 (highest), radians.
inline constexpr std::array<double, kLasers> kDefaultVerticalAnglesRad = {
    -0.318505, -0.2692, -0.218009, -0.165195, -0.111003, -0.0557982, 0.0, 0.0557982};

/// Why a packet (or a stretch of stream bytes) was not turned into firings. Every rejection on
/// the data path is one of these and counted, so `status` can say what was lost and why.
enum class Reject : uint8_t {
    kNone = 0,               ///< accepted
    kTooShort,               ///< fewer bytes than a header
    kBadSignature,           ///< first 4 bytes are not 75 BD 7E 97
    kBadSize,                ///< size field < 20 or above any known packet size
    kLengthMismatch,         ///< buffer length differs from the size field (short, long, truncated)
    kSizeTypeMismatch,       ///< size field is not the fixed size of the packet's type ("Header")
    kBadVersion,             ///< header version is not exactly 0.1.0
    kUnsupportedType,        ///< a known Quanergy type this driver does not decode (0x01, 0x06)
    kUnknownType,            ///< any other type byte
    kStatusVersionMismatch,  ///< status bit 0: SW/FW version mismatch
    kStatusWatchdog,         ///< status bit 1: firmware watchdog violation
    kBadNanoseconds,         ///< the fractional stamp is not below one second
    kBadPosition,            ///< an encoder position ≥ 10400
    kBadReturnId,            ///< type 0x04 return_id above 2
    kReturnIdMismatch,  ///< type 0x04 return_id is not the explicit return selection ("Type 0x04")
    kGarbage,           ///< framer: a byte skipped while hunting for a signature
    kTruncatedByGap,    ///< framer: a partial packet cut short by a gap or a reset
    kCutShort,          ///< framer: a packet holding a valid header inside it, i.e. cut short
    kCount
};
inline constexpr std::size_t kRejectCount = static_cast<std::size_t>(Reject::kCount);

/// Stable snake_case names of the reasons, for status JSON and logs.
inline constexpr auto kRejectNames = std::to_array<EnumName<Reject>>({
    {Reject::kNone, "accepted"},
    {Reject::kTooShort, "too_short"},
    {Reject::kBadSignature, "bad_signature"},
    {Reject::kBadSize, "bad_size"},
    {Reject::kLengthMismatch, "length_mismatch"},
    {Reject::kSizeTypeMismatch, "size_type_mismatch"},
    {Reject::kBadVersion, "bad_version"},
    {Reject::kUnsupportedType, "unsupported_type"},
    {Reject::kUnknownType, "unknown_type"},
    {Reject::kStatusVersionMismatch, "status_version_mismatch"},
    {Reject::kStatusWatchdog, "status_watchdog"},
    {Reject::kBadNanoseconds, "bad_nanoseconds"},
    {Reject::kBadPosition, "bad_position"},
    {Reject::kBadReturnId, "bad_return_id"},
    {Reject::kReturnIdMismatch, "return_id_mismatch"},
    {Reject::kGarbage, "garbage_bytes"},
    {Reject::kTruncatedByGap, "truncated_by_gap"},
    {Reject::kCutShort, "cut_short"},
});
constexpr std::string_view RejectName(Reject r) {
    return NameOf(kRejectNames, r, "unknown");
}

/// Counters indexed by Reject; index kNone counts accepted packets.
struct RejectCounters {
    std::array<uint64_t, kRejectCount> by_reason{};

    void Add(Reject r, uint64_t n = 1) { by_reason[static_cast<std::size_t>(r)] += n; }
    uint64_t operator[](Reject r) const { return by_reason[static_cast<std::size_t>(r)]; }
    /// All rejections except the byte-level kGarbage count (which counts bytes, not packets).
    uint64_t TotalRejected() const;
};

/// Which returns become points ("Geometry"). Numeric selection keeps one return; kAll keeps every
/// distinct nonzero return with the vendor's duplicate rule.
enum class ReturnSelection : uint8_t { kReturn0 = 0, kReturn1 = 1, kReturn2 = 2, kAll = 3 };
/// The words of the config key lidar.returns.
inline constexpr auto kReturnSelectionNames = std::to_array<EnumName<ReturnSelection>>({
    {ReturnSelection::kReturn0, "0"},
    {ReturnSelection::kReturn1, "1"},
    {ReturnSelection::kReturn2, "2"},
    {ReturnSelection::kAll, "all"},
});

/// Decoder configuration. Defaults follow the vendor client ("Geometry", "Timing").
struct DecoderConfig {
    /// Return kept by the point stage; for type 0x04 a numeric selection must equal the
    /// packet's return_id ("Type 0x04"), else the packet is rejected with kReturnIdMismatch.
    ReturnSelection return_selection = ReturnSelection::kReturn0;
    /// Nominal firing period ("Timing": 53 828 Hz), used to space firings when the previous
    /// packet's stamp is unknown or not plausible.
    double firing_period_ns = 1e9 / kFiringRateHz;
    /// The measured spacing (t_cur − t_prev)/50 is used only within this relative tolerance of
    /// the nominal period; outside it (loss, a clock jump: "Timing") the nominal period is used.
    double spacing_tolerance = 0.2;
};

/// One firing: 8 lasers × up to 3 returns at one encoder position.
struct Firing {
    int64_t sensor_time_ns = 0;  ///< sensor clock (GPS or since boot), ns since its epoch
    int64_t host_time_ns = 0;    ///< host monotonic clock; 0 until a clock estimator stamps it
    uint16_t position = 0;       ///< encoder count, 0…10399
    /// Raw distance per return r and laser l (unit: DecodedPacket::distance_unit_m); 0 = invalid.
    std::array<std::array<uint32_t, kLasers>, kReturns> distance_raw{};
    std::array<std::array<uint8_t, kLasers>, kReturns> intensity{};
};

/// A decoded packet. Type 0x04 fills only the slot of its return_id; the other slots are 0.
struct DecodedPacket {
    uint8_t type = 0;
    uint8_t return_id = 0;      ///< type 0x04 only
    uint16_t body_version = 0;  ///< type 0x00 only (0 for 0x04)
    uint16_t status = 0;
    double distance_unit_m = 1e-5;  ///< 10 µm, or 10 mm for type 0x00 body versions < 5
    int64_t stamp_ns = 0;           ///< packet stamp = time of the last firing ("Timing")
    int64_t firing_spacing_ns = 0;  ///< spacing used between this packet's firings
    std::array<Firing, kFiringsPerPacket> firings{};

    /// Returns present in this packet: {0,1,2} for 0x00, {return_id} for 0x04.
    bool HasReturn(int r) const {
        return type == kTypeM8Full || (r >= 0 && r == static_cast<int>(return_id));
    }
};

/// The 20-byte header, read with explicit big-endian loads.
struct Header {
    uint32_t signature = 0;
    uint32_t size = 0;
    uint32_t seconds = 0;
    uint32_t nanoseconds = 0;
    uint8_t version_major = 0, version_minor = 0, version_patch = 0;
    uint8_t type = 0;
};

/// Reads the header of `bytes` (needs ≥ 20 bytes; returns false otherwise).
bool ReadHeader(std::span<const uint8_t> bytes, Header& out);

/// Header checks a stream framer can make before the body has arrived ("Header" order: signature,
/// size, version, type). kNone means `h.size` is the exact size of a packet of `h.type`; types
/// 0x01 and 0x06 pass here with kUnsupportedType so a framer can skip them whole.
Reject CheckHeader(const Header& h);

/// Stateless decode of one packet into `out` (all fields written; no allocation). Firing times
/// are spaced by the nominal period from the packet stamp. Never throws, never reads past
/// `bytes`. On rejection `out` is unspecified.
Reject DecodePacket(std::span<const uint8_t> bytes,
                    const DecoderConfig& config,
                    DecodedPacket& out);

/// Stateful decoder: DecodePacket plus per-firing spacing from the previous packet's stamp
/// ("Timing": t_j = t_prev + (t_cur − t_prev)·(j + 1)/50, used when plausible), and counters.
class PacketDecoder {
  public:
    /// @throw std::invalid_argument when a config field is out of range (names the field).
    explicit PacketDecoder(const DecoderConfig& config = {});

    Reject Decode(std::span<const uint8_t> bytes, DecodedPacket& out);
    /// Forget the previous stamp (after a reconnect or a gap).
    void Reset() { have_prev_ = false; }

    const RejectCounters& counters() const { return counters_; }
    uint64_t measured_spacing_used() const { return measured_spacing_used_; }
    uint64_t nominal_spacing_used() const { return nominal_spacing_used_; }
    const DecoderConfig& config() const { return config_; }

  private:
    DecoderConfig config_;
    RejectCounters counters_;
    bool have_prev_ = false;
    int64_t prev_stamp_ns_ = 0;
    uint64_t measured_spacing_used_ = 0;
    uint64_t nominal_spacing_used_ = 0;
};

// ---------------------------------------------------------------- big-endian helpers
/// Explicit byte-order loads and stores (never cast a packed struct).
inline uint16_t LoadBe16(const uint8_t* p) {
    return static_cast<uint16_t>((static_cast<unsigned>(p[0]) << 8) | static_cast<unsigned>(p[1]));
}
inline uint32_t LoadBe32(const uint8_t* p) {
    return (static_cast<uint32_t>(p[0]) << 24) | (static_cast<uint32_t>(p[1]) << 16) |
           (static_cast<uint32_t>(p[2]) << 8) | static_cast<uint32_t>(p[3]);
}
inline void StoreBe16(uint8_t* p, uint16_t v) {
    p[0] = static_cast<uint8_t>(v >> 8);
    p[1] = static_cast<uint8_t>(v);
}
inline void StoreBe32(uint8_t* p, uint32_t v) {
    p[0] = static_cast<uint8_t>(v >> 24);
    p[1] = static_cast<uint8_t>(v >> 16);
    p[2] = static_cast<uint8_t>(v >> 8);
    p[3] = static_cast<uint8_t>(v);
}

/// Horizontal angle of an encoder count ("Geometry"): h = 2π·((p + 5200) mod 10400)/10400 − π.
double HorizontalAngleRad(uint16_t position);

}  // namespace hatch::m8
