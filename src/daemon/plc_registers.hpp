// The PLC's register map (docs/plc.md is its documentation, address by address): what hatchd's
// Modbus/TCP server serves. Pure: the daemon builds one image on its loop from the very cycle
// object the JSON socket sends (so both sides always say the same), the Modbus thread serves
// copies of it. No I/O, no libmodbus.
#pragma once

#include "hatch/enum_table.hpp"

#include <nlohmann/json.hpp>

#include <array>
#include <cstddef>
#include <cstdint>

namespace hatch::daemon::plc {

/// Which register of a 32-bit value comes first. kBig: the high word at the lower address
/// (ABCD, the Modbus convention); kLittle: the low word first (CDAB). Bytes within a register
/// are always big-endian, as Modbus sends them.
enum class WordOrder : uint8_t { kBig, kLittle };
/// The words of the config key plc.modbus.word_order.
inline constexpr auto kWordOrderNames =
    std::to_array<EnumName<WordOrder>>({{WordOrder::kBig, "big"}, {WordOrder::kLittle, "little"}});

/// Raised when a change could break a PLC program written for the previous map.
inline constexpr uint16_t kMapVersion = 1;
inline constexpr std::size_t kRegisterCount = 256;  ///< addresses 0..255 (0-based PDU)

// ---- header (read-only)
inline constexpr uint16_t kVersion = 0;          ///< u16: kMapVersion
inline constexpr uint16_t kHeartbeat = 1;        ///< u16: +1 every loop tick (wraps)
inline constexpr uint16_t kStatus = 2;           ///< u16: StatusBit
inline constexpr uint16_t kControllerState = 3;  ///< u16: ControllerStateCode
inline constexpr uint16_t kHeaderRunId = 4;      ///< u32
inline constexpr uint16_t kHeaderSeq = 6;        ///< u32: the newest cycle's seq (0: none)
inline constexpr uint16_t kUptime = 8;           ///< u32: seconds since start

enum StatusBit : uint16_t {
    kRunning = 1U << 0,
    kM8Ok = 1U << 1,
    kPtOk = 1U << 2,
    kScanActive = 1U << 3,
    kResultValid = 1U << 4,
    kFault = 1U << 5,
    kStopped = 1U << 6,
    kInhibited = 1U << 7,
    kControlAllowed = 1U << 8,
};

// ---- result block, integers (read-only): lengths in mm, σ in µm, yaw in millidegrees
inline constexpr uint16_t kIntBlock = 16;
inline constexpr uint16_t kIntBlockLength = 104;  ///< 16..119: one FC03 request
inline constexpr uint16_t kIRunId = 16;           ///< u32
inline constexpr uint16_t kISeq = 18;             ///< u32
inline constexpr uint16_t kIScanEndS = 20;        ///< u32 UNIX seconds
inline constexpr uint16_t kIScanEndMs = 22;       ///< u16 0..999
inline constexpr uint16_t kIValid = 23;           ///< u16 0/1
inline constexpr uint16_t kIFlags = 24;           ///< u16: ResultFlag
inline constexpr uint16_t kISource = 25;          ///< u16: 0 none, 1 track, 2 measurement
inline constexpr uint16_t kIWallsSeen = 26;       ///< u16 0..4
inline constexpr uint16_t kIWallState = 27;       ///< 4 × u16 (x_min, x_max, y_min, y_max)
inline constexpr uint16_t kIAgeCycles = 31;       ///< u16, saturating
inline constexpr uint16_t kIAgeMs = 32;           ///< i32
inline constexpr uint16_t kITrackId = 34;         ///< u32
inline constexpr uint16_t kICornersW = 36;        ///< 4 × (x, y) i32 mm
inline constexpr uint16_t kICornersP = 52;
inline constexpr uint16_t kICornersSafeW = 68;
inline constexpr uint16_t kICornersSafeP = 84;
inline constexpr uint16_t kISize = 100;         ///< (x, y) i32 mm
inline constexpr uint16_t kISizeSigma = 104;    ///< (x, y) i32 µm
inline constexpr uint16_t kICornerSigma = 108;  ///< 4 × i32 µm
inline constexpr uint16_t kIYaw = 116;          ///< i32 millidegrees
inline constexpr uint16_t kISeqEnd = 118;       ///< u32: equals kISeq

// ---- result block, float32 (read-only): metres, degrees, seconds
inline constexpr uint16_t kFloatBlock = 128;
inline constexpr uint16_t kFloatBlockLength = 92;  ///< 128..219: one FC03 request
inline constexpr uint16_t kFRunId = 128;           ///< u32
inline constexpr uint16_t kFSeq = 130;             ///< u32
inline constexpr uint16_t kFValid = 132;           ///< u16
inline constexpr uint16_t kFFlags = 133;           ///< u16: ResultFlag
inline constexpr uint16_t kFAgeS = 134;            ///< f32 s
inline constexpr uint16_t kFCornersW = 136;        ///< 4 × (x, y) f32 m
inline constexpr uint16_t kFCornersP = 152;
inline constexpr uint16_t kFCornersSafeW = 168;
inline constexpr uint16_t kFCornersSafeP = 184;
inline constexpr uint16_t kFSize = 200;         ///< (x, y) f32 m
inline constexpr uint16_t kFSizeSigma = 204;    ///< (x, y) f32 m
inline constexpr uint16_t kFCornerSigma = 208;  ///< 4 × f32 m
inline constexpr uint16_t kFYaw = 216;          ///< f32 deg
inline constexpr uint16_t kFSeqEnd = 218;       ///< u32: equals kFSeq

// ---- control block: 240 and 241 are the PLC's (writable with plc.modbus.allow_control), the
// rest is the daemon's answer.
inline constexpr uint16_t kCommand = 240;         ///< u16: CommandBit
inline constexpr uint16_t kCommandSeq = 241;      ///< u16: a new value executes kCommand once
inline constexpr uint16_t kCommandSeqEcho = 242;  ///< u16: the last kCommandSeq executed
inline constexpr uint16_t kCommandResult = 243;   ///< u16: CommandResult
inline constexpr uint16_t kWritableFirst = kCommand;
inline constexpr uint16_t kWritableLast = kCommandSeq;

enum ResultFlag : uint16_t {
    kHasCornersP = 1U << 0,
    kHasCornersW = 1U << 1,
    kHasSafeP = 1U << 2,
    kHasSafeW = 1U << 3,
    kScanFound = 1U << 4,      ///< this scan alone measured a hatch outline
    kScanEvaluated = 1U << 5,  ///< the scan's loss was within its limits
};

enum CommandBit : uint16_t {
    kCmdScan = 1U << 0,     ///< request a scan (as JSON `scan`)
    kCmdStop = 1U << 1,     ///< stop and park the PT; latched until kCmdAck (JSON `stop`)
    kCmdInhibit = 1U << 2,  ///< level: 1 = no automatic sweeps, 0 = allowed (JSON `inhibit`)
    kCmdAck = 1U << 3,      ///< acknowledge: clears a latched stop (JSON `resume`)
    /// save the recording ring as plc-<UTC time>-<command seq> (JSON `save_ring`)
    kCmdSaveRing = 1U << 4,
};
inline constexpr uint16_t kCommandBits = kCmdScan | kCmdStop | kCmdInhibit | kCmdAck | kCmdSaveRing;

enum class CommandResult : uint16_t {
    kNone = 0,  ///< nothing executed since start
    kOk = 1,
    kBusy = 2,         ///< a scan asked while one runs
    kUnavailable = 3,  ///< no fresh PT samples (or no controller)
    kStopped = 4,      ///< a scan asked while stopped: acknowledge first
    kBadCommand = 5,   ///< unknown bits, or stop together with scan
    kFailed = 6,
};

/// The value a missing int32 takes (a corner in W with no platform position, say).
inline constexpr int32_t kMissingInt = INT32_MIN;

/// One image of the whole map, as the PLC reads it.
struct RegisterImage {
    std::array<uint16_t, kRegisterCount> words{};
};

struct HeaderState {
    uint16_t heartbeat = 0;
    uint16_t status_bits = 0;
    uint16_t controller_state = 0;
    uint32_t run_id = 0;
    uint32_t uptime_s = 0;
};

/// Header registers (0..15) but the newest seq, which EncodeCycle writes.
void EncodeHeader(const HeaderState& h, WordOrder order, RegisterImage& image);
/// Both result blocks from a cycle object (docs/cycle-object.md), never throwing on its
/// content: a field missing or of the wrong type becomes the missing value.
void EncodeCycle(const nlohmann::json& cycle,
                 uint32_t run_id,
                 WordOrder order,
                 RegisterImage& image);
/// The daemon's answer to a command.
void EncodeCommandDone(uint16_t seq, CommandResult result, RegisterImage& image);

/// 32-bit values in and out of two registers (tests and the Python gateway decode the same).
void Put32(RegisterImage& image, uint16_t address, uint32_t value, WordOrder order);
uint32_t Get32(const RegisterImage& image, uint16_t address, WordOrder order);
void PutFloat(RegisterImage& image, uint16_t address, float value, WordOrder order);
float GetFloat(const RegisterImage& image, uint16_t address, WordOrder order);

/// 0 unknown, 1 seen, 2 carried, 3 inferred.
uint16_t WallStateCode(const nlohmann::json& state);

}  // namespace hatch::daemon::plc
