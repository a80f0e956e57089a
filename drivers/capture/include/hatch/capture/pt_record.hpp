// `record`'s form for PT samples that never crossed a network (a serial/RTU PT): one pcapng
// Custom Block per sample (layout in drivers/capture/README.md "PT sample blocks").
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include "hatch/capture/handoff.hpp"

namespace hatch::capture {

/// The block's Private Enterprise Number: 32473 is IANA's number reserved for documentation and
/// examples (RFC 5612). README.md says why, and that a registered PEN would replace it.
constexpr uint32_t kPtRecordPen = 32473;
/// The payload's first four bytes, "HTPT": tells our blocks from others under the same PEN.
constexpr uint32_t kPtRecordMagic = 0x48545054u;
constexpr uint8_t kPtRecordVersion = 1;
constexpr size_t kPtRecordHeaderBytes = 32;
constexpr size_t kPtRecordMaxRegisters = 125;

/// The custom-block payload (after the PEN) for one exchange; registers beyond 125 are an error
/// of the caller and are cut.
std::vector<uint8_t> EncodePtRecord(const ModbusExchange& exchange);
/// False for a payload that is not a well-formed version-1 record; `exchange` then unchanged.
bool DecodePtRecord(std::span<const uint8_t> payload, ModbusExchange& exchange);

}  // namespace hatch::capture
