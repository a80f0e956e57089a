// Configurable PT register map: per-signal layout, decode/encode with explicit word and byte
// swaps, and the read plan (drivers/pt/README.md "Register map").
// Pure: no I/O. Construction validates and throws std::invalid_argument naming the signal; the
// data path (Decode, Encode) returns a status and never throws.
#pragma once

#include "hatch/enum_table.hpp"

#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace hatch::pt {

/// Modbus data table (drivers/pt/README.md "Register map": holding FC03/06/16, input FC04, coil
/// FC01/05/15, discrete FC02).
enum class Table : std::uint8_t { kHolding, kInput, kCoil, kDiscrete };
inline constexpr auto kTableNames = std::to_array<EnumName<Table>>({
    {Table::kHolding, "holding"},
    {Table::kInput, "input"},
    {Table::kCoil, "coil"},
    {Table::kDiscrete, "discrete"},
});

/// Value type of a register signal. 32-bit types occupy two consecutive registers.
enum class ValueType : std::uint8_t { kInt16, kUint16, kInt32, kUint32, kFloat32 };
inline constexpr auto kValueTypeNames = std::to_array<EnumName<ValueType>>({
    {ValueType::kInt16, "int16"},
    {ValueType::kUint16, "uint16"},
    {ValueType::kInt32, "int32"},
    {ValueType::kUint32, "uint32"},
    {ValueType::kFloat32, "float32"},
});

/// Word order (which register holds the high word) and byte order (within each register).
/// ABCD = big/big, CDAB = word little, BADC = byte little, DCBA = little/little
/// (drivers/pt/README.md "Register map").
enum class Order : std::uint8_t { kBig, kLittle };
inline constexpr auto kOrderNames =
    std::to_array<EnumName<Order>>({{Order::kBig, "big"}, {Order::kLittle, "little"}});

/// Every signal the driver knows. Positions are in degrees, velocities and speeds in deg/s
/// (engineering units of the map); the bit signals carry 0/1. The platform signals are the
/// crane's position of the PT's platform in W, in metres (world.platform.source `modbus`): read
/// with the PT's polls from the same server, never written.
enum class Signal : std::uint8_t {
    kPanPos,
    kTiltPos,
    kPanVel,
    kTiltVel,
    kHeartbeat,
    kMoving,
    kInPosition,
    kFault,
    kPanTarget,
    kTiltTarget,
    kPanSpeed,
    kTiltSpeed,
    kPlatformX,
    kPlatformY,
    kPlatformZ,
};
inline constexpr std::size_t kSignalCount = 15;
inline constexpr auto kSignalNames = std::to_array<EnumName<Signal>>({
    {Signal::kPanPos, "pan_pos"},
    {Signal::kTiltPos, "tilt_pos"},
    {Signal::kPanVel, "pan_vel"},
    {Signal::kTiltVel, "tilt_vel"},
    {Signal::kHeartbeat, "heartbeat"},
    {Signal::kMoving, "moving"},
    {Signal::kInPosition, "in_position"},
    {Signal::kFault, "fault"},
    {Signal::kPanTarget, "pan_target"},
    {Signal::kTiltTarget, "tilt_target"},
    {Signal::kPanSpeed, "pan_speed"},
    {Signal::kTiltSpeed, "tilt_speed"},
    {Signal::kPlatformX, "platform_x"},
    {Signal::kPlatformY, "platform_y"},
    {Signal::kPlatformZ, "platform_z"},
});

constexpr std::string_view SignalName(Signal s) {
    return NameOf(kSignalNames, s);
}
constexpr std::string_view TableName(Table t) {
    return NameOf(kTableNames, t);
}
constexpr std::string_view ValueTypeName(ValueType t) {
    return NameOf(kValueTypeNames, t);
}

/// Config names → enums, for the daemon's YAML loader (names as in drivers/pt/README.md "Register
/// map" and pt.registers.signals in config/hatchd.yaml: `pan_pos`, `holding`, `int32`, `big`;
/// layouts `ABCD`, `CDAB`, `BADC`, `DCBA`).
constexpr std::optional<Signal> SignalFromName(std::string_view name) {
    return ValueOf(kSignalNames, name);
}
constexpr std::optional<Table> TableFromName(std::string_view name) {
    return ValueOf(kTableNames, name);
}
constexpr std::optional<ValueType> ValueTypeFromName(std::string_view name) {
    return ValueOf(kValueTypeNames, name);
}
constexpr std::optional<Order> OrderFromName(std::string_view name) {
    return ValueOf(kOrderNames, name);
}
/// Sets word and byte order from a four-letter layout; false when it is not one of the four.
bool OrdersFromLayout(std::string_view layout, Order& word_order, Order& byte_order);
bool IsWritable(Signal s);
bool IsBitSignal(Signal s);
/// platform_x/y/z: metres, no wrap, no limits.
bool IsPlatformSignal(Signal s);

/// Layout of one signal. Engineering value = sign · (scale · raw + offset), sign = −1 when
/// `invert` (docs/frames.md "From a firing to a point in P, and to W": `angle_deg = scale · raw +
/// offset`); then wrapped into [wrap_min_deg, wrap_max_deg) when `wrap`.
struct SignalSpec {
    bool enabled = false;
    Table table = Table::kHolding;
    std::uint16_t address = 0;  ///< 0-based PDU address (mbpoll -0; "40001" is 0)
    ValueType type = ValueType::kInt32;
    Order word_order = Order::kBig;
    Order byte_order = Order::kBig;
    double scale = 1.0;  ///< engineering units (deg, deg/s, m) per raw count
    double offset =
        0.0;  ///< added after scaling, in the signal's unit: deg, deg/s for speeds, m for platform
    bool invert = false;          ///< flip the sign of the engineering value
    bool wrap = false;            ///< wrap the decoded value (a continuous-rotation pan axis)
    double wrap_min_deg = 0.0;    ///< wrap range lower bound, inclusive
    double wrap_max_deg = 360.0;  ///< wrap range upper bound, exclusive
    bool has_limits = false;      ///< required for writable signals
    double min_deg = 0.0;         ///< lowest allowed engineering value
    double max_deg = 0.0;         ///< highest allowed engineering value
    int bit = -1;                 ///< bit signals held in a register: bit index 0..15
    bool active_high = true;      ///< bit signals: 1 means asserted
};

/// The full map and its read-planning knobs.
struct RegisterMapConfig {
    std::array<SignalSpec, kSignalCount> signals{};
    std::uint16_t max_read_registers = 125;  ///< FC03/04 limit per request (1..125)
    std::uint16_t max_read_bits = 2000;      ///< FC01/02 limit per request (1..2000)
    std::uint16_t max_gap_registers = 16;    ///< merge reads across holes up to this size

    SignalSpec& operator[](Signal s) { return signals[static_cast<std::size_t>(s)]; }
    const SignalSpec& operator[](Signal s) const { return signals[static_cast<std::size_t>(s)]; }
};

/// The default layout (drivers/pt/README.md "Register map"): holding 0–1 pan int32 0.01 deg ABCD,
/// 2–3 tilt, 4 status (bit 0 moving, bit 1 in position, bit 2 fault), 10–11 pan target, 12–13 tilt
/// target, 14 pan speed, 15 tilt speed (uint16, 0.01 deg/s). Pan wraps into [0, 360).
RegisterMapConfig DefaultRegisterMapConfig();

/// One planned read request.
struct ReadGroup {
    Table table = Table::kHolding;
    std::uint16_t start = 0;
    std::uint16_t count = 0;
    bool essential = false;  ///< holds pan, tilt (and status when it can): timed for the sample
};

/// Bits of PtReading::present and of sample flags' status part.
enum ReadingField : std::uint32_t {
    kHasPan = 1u << 0,
    kHasTilt = 1u << 1,
    kHasPanVel = 1u << 2,
    kHasTiltVel = 1u << 3,
    kHasHeartbeat = 1u << 4,
    kHasMoving = 1u << 5,
    kHasInPosition = 1u << 6,
    kHasFault = 1u << 7,
    kHasPlatformX = 1u << 8,
    kHasPlatformY = 1u << 9,
    kHasPlatformZ = 1u << 10,
};
inline constexpr std::uint32_t kHasPlatform = kHasPlatformX | kHasPlatformY | kHasPlatformZ;

/// Decoded engineering values of one or more read responses (radians inside the code,
/// docs/frames.md "Units"). Fields are valid when their bit is set in `present`.
struct PtReading {
    std::uint32_t present = 0;
    double pan_rad = 0.0;
    double tilt_rad = 0.0;
    double pan_vel_rad_s = 0.0;
    double tilt_vel_rad_s = 0.0;
    double heartbeat = 0.0;
    bool moving = false;
    bool in_position = false;
    bool fault = false;
    std::array<double, 3> platform_m{};  ///< platform x, y, z in W (kHasPlatformX/Y/Z)
    /// The poller's stamp of the read that held the platform signals (its request/response
    /// midpoint, CLOCK_MONOTONIC ns; 0 when none): replay stamps that exchange the same way.
    std::int64_t platform_t_ns = 0;
    std::uint32_t pan_raw = 0;  ///< raw register bits, for frozen-value detection
    std::uint32_t tilt_raw = 0;
};

enum class DecodeStatus : std::uint8_t {
    kOk,         ///< at least one signal decoded
    kNoSignal,   ///< the block holds no complete mapped signal
    kNonFinite,  ///< a float32 signal decoded to NaN/Inf (skipped)
};

enum class EncodeStatus : std::uint8_t {
    kOk,
    kClamped,      ///< outside the limits by no more than the tolerance; clamped
    kNotWritable,  ///< the signal is not an enabled writable signal
    kNonFinite,
    kOutOfLimits,  ///< outside the limits by more than the tolerance: refused
    kOutOfRange,   ///< does not fit the register type
};
inline constexpr auto kEncodeStatusNames = std::to_array<EnumName<EncodeStatus>>({
    {EncodeStatus::kOk, "ok"},
    {EncodeStatus::kClamped, "clamped"},
    {EncodeStatus::kNotWritable, "not_writable"},
    {EncodeStatus::kNonFinite, "non_finite"},
    {EncodeStatus::kOutOfLimits, "out_of_limits"},
    {EncodeStatus::kOutOfRange, "out_of_range"},
});
constexpr std::string_view EncodeStatusName(EncodeStatus s) {
    return NameOf(kEncodeStatusNames, s);
}

/// A write ready for FC16: consecutive holding registers from `address`.
struct RegisterWrite {
    std::uint16_t address = 0;
    std::vector<std::uint16_t> words;
};

/// Explicit swaps (never libmodbus' float helpers, drivers/pt/README.md "Rules the code keeps").
std::array<std::uint16_t, 2> WordsFromU32(std::uint32_t v, Order word_order, Order byte_order);
std::uint32_t U32FromWords(std::uint16_t w0, std::uint16_t w1, Order word_order, Order byte_order);
std::uint16_t SwapBytesIf(std::uint16_t w, Order byte_order);

class RegisterMap {
  public:
    /// Validates: pan and tilt present; no overlap within a table; addresses inside 0..65535;
    /// bit index valid; writable signals in holding registers with limits; finite non-zero
    /// scale; a wrap range with max > min; pan + tilt + status within one read
    /// (`max_read_registers`) unless the map puts them in different tables (then a warning).
    /// @throw std::invalid_argument naming the signal.
    explicit RegisterMap(RegisterMapConfig config);

    const RegisterMapConfig& config() const { return config_; }
    const SignalSpec& spec(Signal s) const { return config_[s]; }
    const std::vector<ReadGroup>& read_plan() const { return plan_; }
    /// Planning diagnostics (e.g. "pan and tilt need two reads"): the caller logs them.
    const std::vector<std::string>& warnings() const { return warnings_; }

    /// Decodes every mapped readable signal wholly inside [start, start + regs.size()) of
    /// `table` into `out` (fields not in the block are left untouched). For coil/discrete
    /// tables each element of `regs` is one bit (0/1). The capture reader calls this with a
    /// Modbus/TCP response and its request's start address.
    DecodeStatus Decode(Table table,
                        std::uint16_t start,
                        std::span<const std::uint16_t> regs,
                        PtReading& out) const;

    /// Raw → engineering value of one register signal from its words (1 or 2).
    double DecodeValue(Signal s, std::span<const std::uint16_t> words) const;

    /// Engineering value → register words for `s` (any register signal; the simulator uses it
    /// for positions). No limit check. Returns the number of words (0 when it does not fit).
    std::size_t EncodeValue(Signal s, double value_deg, std::array<std::uint16_t, 2>& words) const;

    /// A writable signal → a write request, with the limit check: refused beyond
    /// `clamp_tolerance_deg` outside the limits, clamped within it.
    EncodeStatus EncodeWrite(Signal s,
                             double value_deg,
                             double clamp_tolerance_deg,
                             RegisterWrite& out,
                             double* sent_value_deg = nullptr) const;

    /// Number of registers a signal occupies (1 for 16-bit and bit-in-register, 2 for 32-bit;
    /// 1 bit for coil/discrete).
    static std::uint16_t Width(const SignalSpec& spec);

  private:
    void Validate() const;
    void Plan();

    RegisterMapConfig config_;
    std::vector<ReadGroup> plan_;
    std::vector<std::string> warnings_;
};

/// Merges writes to consecutive addresses into one FC16 request each (a 32-bit target and its
/// speed go out together, drivers/pt/README.md "Register map": one FC16 write).
std::vector<RegisterWrite> MergeWrites(std::vector<RegisterWrite> writes);

}  // namespace hatch::pt
