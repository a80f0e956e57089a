#include "hatch/capture/pt_record.hpp"

#include <algorithm>

#include "bytes.hpp"

namespace hatch::capture {

using detail::LoadBe16;
using detail::LoadBe32;
using detail::StoreBe16;
using detail::StoreBe32;

namespace {
void StoreBe64(uint8_t* p, int64_t v) {
    const auto u = static_cast<uint64_t>(v);
    StoreBe32(p, static_cast<uint32_t>(u >> 32));
    StoreBe32(p + 4, static_cast<uint32_t>(u));
}
int64_t LoadBe64(const uint8_t* p) {
    return static_cast<int64_t>((static_cast<uint64_t>(LoadBe32(p)) << 32) | LoadBe32(p + 4));
}
}  // namespace

// Layout (README.md, "PT sample blocks"), all big-endian like Modbus itself:
//  0 u32 magic "HTPT" | 4 u8 version | 5 u8 unit | 6 u8 function | 7 u8 exception
//  8 u16 start | 10 u16 quantity | 12 i64 request ns | 20 i64 response ns
// 28 u16 register count | 30 u16 reserved (0) | 32 count x u16 registers
std::vector<uint8_t> EncodePtRecord(const ModbusExchange& exchange) {
    const size_t count = std::min(exchange.registers.size(), kPtRecordMaxRegisters);
    uint8_t h[kPtRecordHeaderBytes] = {};
    StoreBe32(h, kPtRecordMagic);
    h[4] = kPtRecordVersion;
    h[5] = exchange.unit_id;
    h[6] = exchange.function_code;
    h[7] = exchange.exception_code;
    StoreBe16(h + 8, exchange.start_address);
    StoreBe16(h + 10, exchange.quantity);
    StoreBe64(h + 12, exchange.request_time_ns);
    StoreBe64(h + 20, exchange.response_time_ns);
    StoreBe16(h + 28, static_cast<uint16_t>(count));
    std::vector<uint8_t> out(h, h + kPtRecordHeaderBytes);
    for (size_t i = 0; i < count; ++i) {
        out.push_back(static_cast<uint8_t>(exchange.registers[i] >> 8));
        out.push_back(static_cast<uint8_t>(exchange.registers[i]));
    }
    return out;
}

bool DecodePtRecord(std::span<const uint8_t> payload, ModbusExchange& exchange) {
    if (payload.size() < kPtRecordHeaderBytes)
        return false;
    const uint8_t* p = payload.data();
    if (LoadBe32(p) != kPtRecordMagic || p[4] != kPtRecordVersion)
        return false;
    const size_t count = LoadBe16(p + 28);
    if (count > kPtRecordMaxRegisters || payload.size() < kPtRecordHeaderBytes + 2 * count) {
        return false;
    }
    ModbusExchange ex;
    ex.source = ModbusExchange::Source::kSerialRecord;
    ex.unit_id = p[5];
    ex.function_code = p[6];
    ex.exception_code = p[7];
    ex.start_address = LoadBe16(p + 8);
    ex.quantity = LoadBe16(p + 10);
    ex.request_time_ns = LoadBe64(p + 12);
    ex.response_time_ns = LoadBe64(p + 20);
    ex.registers.resize(count);
    for (size_t i = 0; i < count; ++i)
        ex.registers[i] = LoadBe16(p + 32 + 2 * i);
    exchange = std::move(ex);
    return true;
}

}  // namespace hatch::capture
