// MBAP framing and request/response matching.
#include "hatch/capture/modbus_tcp.hpp"

#include <gtest/gtest.h>

#include "hatch/capture/capture_writer.hpp"

namespace hatch::capture {
namespace {

std::vector<uint8_t> ReadReq(uint8_t fc, uint16_t start, uint16_t qty) {
    return {fc, static_cast<uint8_t>(start >> 8), static_cast<uint8_t>(start),
            static_cast<uint8_t>(qty >> 8), static_cast<uint8_t>(qty)};
}

struct Matched {
    ModbusStats stats;
    ModbusMatcher m{ModbusMatchConfig{}, &stats};
    std::vector<ModbusExchange> out;
    ModbusMatcher::ExchangeSink sink = [this](const ModbusExchange& e) { out.push_back(e); };
};

TEST(ModbusMatcher, ReadHoldingRegistersPairedWithItsRequest) {
    Matched t;
    t.m.OnRequest(1'000, 9, 1, ReadReq(3, 0x0100, 2));
    t.m.OnResponse(3'001, 9, 1, std::vector<uint8_t>{3, 4, 0x12, 0x34, 0xAB, 0xCD}, t.sink);
    ASSERT_EQ(t.out.size(), 1u);
    const ModbusExchange& e = t.out[0];
    EXPECT_EQ(e.function_code, 3);
    EXPECT_EQ(e.unit_id, 1);
    EXPECT_EQ(e.start_address, 0x0100);
    EXPECT_EQ(e.quantity, 2);
    EXPECT_EQ(e.registers, (std::vector<uint16_t>{0x1234, 0xABCD}));
    EXPECT_EQ(e.request_time_ns, 1'000);
    EXPECT_EQ(e.response_time_ns, 3'001);
    EXPECT_EQ(e.SampleTimeNs(), 2'000);  // midpoint (docs/frames.md), rounded toward the request
    EXPECT_FALSE(e.IsException());
    EXPECT_EQ(t.m.pending(), 0u);
}

TEST(ModbusMatcher, MatchesByTransactionAndUnitOutOfOrder) {
    Matched t;
    t.m.OnRequest(0, 1, 1, ReadReq(4, 10, 1));
    t.m.OnRequest(0, 2, 1, ReadReq(4, 20, 1));
    t.m.OnRequest(0, 1, 2, ReadReq(4, 30, 1));  // same tid, other unit
    t.m.OnResponse(5, 1, 2, std::vector<uint8_t>{4, 2, 0, 3}, t.sink);
    t.m.OnResponse(6, 2, 1, std::vector<uint8_t>{4, 2, 0, 2}, t.sink);
    t.m.OnResponse(7, 1, 1, std::vector<uint8_t>{4, 2, 0, 1}, t.sink);
    ASSERT_EQ(t.out.size(), 3u);
    EXPECT_EQ(t.out[0].start_address, 30);
    EXPECT_EQ(t.out[1].start_address, 20);
    EXPECT_EQ(t.out[2].start_address, 10);
}

TEST(ModbusMatcher, ExceptionsUnmatchedAndMalformedAreCounted) {
    Matched t;
    t.m.OnRequest(0, 1, 1, ReadReq(3, 0, 4));
    t.m.OnResponse(1, 1, 1, std::vector<uint8_t>{0x83, 0x02}, t.sink);  // illegal data address
    ASSERT_EQ(t.out.size(), 1u);
    EXPECT_TRUE(t.out[0].IsException());
    EXPECT_EQ(t.out[0].exception_code, 2);
    EXPECT_EQ(t.stats.exceptions, 1u);

    t.m.OnResponse(2, 77, 1, std::vector<uint8_t>{3, 2, 0, 0}, t.sink);  // nobody asked
    EXPECT_EQ(t.stats.unmatched_responses, 1u);

    t.m.OnRequest(3, 2, 1, ReadReq(3, 0, 2));
    t.m.OnResponse(4, 2, 1, std::vector<uint8_t>{3, 2, 0, 0}, t.sink);  // 1 register, not 2
    EXPECT_EQ(t.stats.malformed, 1u);
    t.m.OnRequest(5, 3, 1, ReadReq(3, 0, 200));  // quantity above 125
    EXPECT_EQ(t.stats.malformed, 2u);
    t.m.OnRequest(5, 4, 1, std::vector<uint8_t>{0x2B, 0x0E, 1, 0});  // device id: not ours
    EXPECT_EQ(t.stats.unsupported_function, 1u);

    t.m.OnRequest(10, 5, 1, ReadReq(3, 0, 1));
    t.m.Expire(10 + 5'000'000'001);
    EXPECT_EQ(t.stats.unmatched_requests, 1u);
    t.m.OnRequest(10, 6, 1, ReadReq(3, 0, 1));
    t.m.Finish();
    EXPECT_EQ(t.stats.unmatched_requests, 2u);
    EXPECT_EQ(t.out.size(), 1u);
}

TEST(ModbusMatcher, WritesAreReportedWithTheirValues) {
    Matched t;
    t.m.OnRequest(0, 8, 1, std::vector<uint8_t>{16, 0, 0x20, 0, 2, 4, 0x01, 0x02, 0x03, 0x04});
    t.m.OnResponse(10, 8, 1, std::vector<uint8_t>{16, 0, 0x20, 0, 2}, t.sink);
    t.m.OnRequest(20, 9, 1, std::vector<uint8_t>{6, 0, 0x30, 0xBE, 0xEF});
    t.m.OnResponse(30, 9, 1, std::vector<uint8_t>{6, 0, 0x30, 0xBE, 0xEF}, t.sink);
    ASSERT_EQ(t.out.size(), 2u);
    EXPECT_EQ(t.out[0].function_code, 16);
    EXPECT_EQ(t.out[0].start_address, 0x20);
    EXPECT_EQ(t.out[0].registers, (std::vector<uint16_t>{0x0102, 0x0304}));
    EXPECT_EQ(t.out[1].function_code, 6);
    EXPECT_EQ(t.out[1].registers, (std::vector<uint16_t>{0xBEEF}));
}

struct Framed {
    ModbusStats stats;
    MbapFramer f{&stats};
    std::vector<std::pair<uint16_t, std::vector<uint8_t>>> adus;
    MbapFramer::AduSink sink = [this](
                                   int64_t, uint16_t tid, uint8_t, std::span<const uint8_t> pdu) {
        adus.emplace_back(tid, std::vector<uint8_t>(pdu.begin(), pdu.end()));
    };
};

TEST(MbapFramer, SplitsCoalescedAndJoinsSegmentedAdus) {
    Framed t;
    std::vector<uint8_t> stream;
    for (uint16_t tid = 1; tid <= 3; ++tid) {
        const auto adu = BuildMbap(tid, 1, ReadReq(3, tid, 1));
        stream.insert(stream.end(), adu.begin(), adu.end());
    }
    // One byte at a time, then all at once.
    for (uint8_t b : stream)
        t.f.Add(0, std::span<const uint8_t>(&b, 1), t.sink);
    t.f.Add(0, stream, t.sink);
    ASSERT_EQ(t.adus.size(), 6u);
    EXPECT_EQ(t.adus[2].first, 3);
    EXPECT_EQ(t.adus[5].second, ReadReq(3, 3, 1));
}

TEST(MbapFramer, BadHeadersAndHolesResyncOnTheNextSegment) {
    Framed t;
    const auto good = BuildMbap(5, 1, ReadReq(3, 0, 1));
    auto bad = good;
    bad[2] = 1;  // protocol id must be 0
    t.f.Add(0, bad, t.sink);
    EXPECT_EQ(t.stats.malformed, 1u);
    t.f.Add(0, good, t.sink);
    ASSERT_EQ(t.adus.size(), 1u);
    t.f.Add(0, std::span<const uint8_t>(good).first(5), t.sink);  // half an ADU, then a hole
    t.f.Hole();
    EXPECT_EQ(t.stats.resyncs, 1u);
    t.f.Add(0, good, t.sink);
    EXPECT_EQ(t.adus.size(), 2u);
}

}  // namespace
}  // namespace hatch::capture
