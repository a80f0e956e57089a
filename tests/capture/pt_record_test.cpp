// The PT sample record (pt_record.hpp) against its layout in drivers/capture/README.md "PT
// sample blocks": every byte below is written out from that table by hand.
#include "hatch/capture/pt_record.hpp"

#include <gtest/gtest.h>

#include <cstdint>
#include <vector>

namespace hatch::capture {
namespace {

// A read of two registers at 0x0010 from unit 1, requested at 0x0123456789ABCDEF ns and answered
// 0x100 ns later, the words 0x1234 and 0xABCD.
ModbusExchange Read() {
    ModbusExchange ex;
    ex.source = ModbusExchange::Source::kSerialRecord;
    ex.unit_id = 1;
    ex.function_code = 3;
    ex.start_address = 0x0010;
    ex.quantity = 2;
    ex.registers = {0x1234, 0xABCD};
    ex.request_time_ns = 0x0123456789ABCDEF;
    ex.response_time_ns = 0x0123456789ABCEEF;
    return ex;
}

// The same exchange as the README's table lays it out, big-endian.
const std::vector<uint8_t> kReadBytes = {
    0x48, 0x54, 0x50, 0x54,                          //  0: magic "HTPT"
    0x01,                                            //  4: version 1
    0x01,                                            //  5: unit id
    0x03,                                            //  6: function code
    0x00,                                            //  7: exception code
    0x00, 0x10,                                      //  8: start register
    0x00, 0x02,                                      // 10: quantity
    0x01, 0x23, 0x45, 0x67, 0x89, 0xAB, 0xCD, 0xEF,  // 12: request time, ns
    0x01, 0x23, 0x45, 0x67, 0x89, 0xAB, 0xCE, 0xEF,  // 20: response time, ns
    0x00, 0x02,                                      // 28: register words that follow
    0x00, 0x00,                                      // 30: reserved
    0x12, 0x34, 0xAB, 0xCD,                          // 32: the words
};

void ExpectSame(const ModbusExchange& a, const ModbusExchange& b) {
    EXPECT_EQ(a.source, b.source);
    EXPECT_EQ(a.unit_id, b.unit_id);
    EXPECT_EQ(a.function_code, b.function_code);
    EXPECT_EQ(a.exception_code, b.exception_code);
    EXPECT_EQ(a.start_address, b.start_address);
    EXPECT_EQ(a.quantity, b.quantity);
    EXPECT_EQ(a.registers, b.registers);
    EXPECT_EQ(a.request_time_ns, b.request_time_ns);
    EXPECT_EQ(a.response_time_ns, b.response_time_ns);
}

TEST(PtRecordTest, EncodesTheDocumentedLayout) {
    EXPECT_EQ(EncodePtRecord(Read()), kReadBytes);
}

TEST(PtRecordTest, DecodesTheDocumentedLayout) {
    ModbusExchange ex;
    ASSERT_TRUE(DecodePtRecord(kReadBytes, ex));
    ExpectSame(ex, Read());
    // Its sample time is the exchange's midpoint: 0x80 ns after the request.
    EXPECT_EQ(ex.SampleTimeNs(), 0x0123456789ABCE6F);
}

TEST(PtRecordTest, ATimeBeforeTheEpochAndAnExceptionRoundTrip) {
    // An exception reply carries no words; −1 ns is eight 0xFF bytes in two's complement.
    ModbusExchange ex;
    ex.unit_id = 247;
    ex.function_code = 16;
    ex.exception_code = 2;
    ex.start_address = 0xFFFF;
    ex.quantity = 125;
    ex.request_time_ns = -1;
    ex.response_time_ns = 1;
    const std::vector<uint8_t> bytes = EncodePtRecord(ex);
    ASSERT_EQ(bytes.size(), kPtRecordHeaderBytes);
    EXPECT_EQ(bytes[5], 247);
    EXPECT_EQ(bytes[6], 16);
    EXPECT_EQ(bytes[7], 2);
    for (std::size_t i = 12; i < 20; ++i) {
        EXPECT_EQ(bytes[i], 0xFF) << i;
    }
    EXPECT_EQ(bytes[27], 0x01);
    ModbusExchange back;
    ASSERT_TRUE(DecodePtRecord(bytes, back));
    ex.source = ModbusExchange::Source::kSerialRecord;  // what a record always is
    ExpectSame(back, ex);
    EXPECT_TRUE(back.IsException());
}

TEST(PtRecordTest, WordsBeyondAHundredAndTwentyFiveAreCut) {
    ModbusExchange ex = Read();
    ex.registers.assign(130, 0x0102);
    const std::vector<uint8_t> bytes = EncodePtRecord(ex);
    ASSERT_EQ(bytes.size(), kPtRecordHeaderBytes + 2 * 125);
    EXPECT_EQ(bytes[28], 0x00);
    EXPECT_EQ(bytes[29], 125);
    ModbusExchange back;
    ASSERT_TRUE(DecodePtRecord(bytes, back));
    EXPECT_EQ(back.registers.size(), 125U);
}

TEST(PtRecordTest, PaddingAfterTheWordsIsIgnored) {
    // The custom block pads its payload to 4 bytes: readers use n, not the length.
    std::vector<uint8_t> padded = kReadBytes;
    padded.insert(padded.end(), {0x00, 0x00, 0x00, 0x00});
    ModbusExchange ex;
    ASSERT_TRUE(DecodePtRecord(padded, ex));
    EXPECT_EQ(ex.registers, (std::vector<uint16_t>{0x1234, 0xABCD}));
}

TEST(PtRecordTest, AMalformedPayloadIsRefusedAndLeavesTheExchangeAlone) {
    auto refused = [](const std::vector<uint8_t>& payload) {
        ModbusExchange ex;
        ex.unit_id = 99;  // a mark: a refused payload must not touch it
        const bool ok = DecodePtRecord(payload, ex);
        return !ok && ex.unit_id == 99 && ex.registers.empty();
    };
    std::vector<uint8_t> b = kReadBytes;
    b[3] = 0x55;  // "HTPU"
    EXPECT_TRUE(refused(b));
    b = kReadBytes;
    b[4] = 2;  // a version this reader does not know
    EXPECT_TRUE(refused(b));
    b = kReadBytes;
    b[29] = 3;  // three words announced, two present
    EXPECT_TRUE(refused(b));
    b = kReadBytes;
    b[28] = 0x00;
    b[29] = 126;  // more than a Modbus read can carry
    b.resize(kPtRecordHeaderBytes + 2 * 126, 0);
    EXPECT_TRUE(refused(b));
    EXPECT_TRUE(refused(std::vector<uint8_t>(kReadBytes.begin(), kReadBytes.begin() + 31)));
    EXPECT_TRUE(refused({}));
}

}  // namespace
}  // namespace hatch::capture
