// Register map: the 123456.0 float vectors in all four orders, int32 in both word orders,
// round trips, config errors, read planning (drivers/pt/README.md "Register map", "Rules the code
// keeps").
#include "hatch/pt/register_map.hpp"

#include "../core/enum_table_check.hpp"

#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <numbers>
#include <random>
#include <stdexcept>
#include <string>

namespace hatch::pt {
namespace {

constexpr double kRadToDeg = 180.0 / std::numbers::pi;

struct OrderVector {
    const char* name;
    Order word_order;
    Order byte_order;
    std::uint16_t w0;
    std::uint16_t w1;
};

// 123456.0f = 0x47F12000 (drivers/pt/README.md "Rules the code keeps", the textbook layouts).
constexpr std::array<OrderVector, 4> kFloatVectors = {{
    {"ABCD", Order::kBig, Order::kBig, 0x47F1, 0x2000},
    {"CDAB", Order::kLittle, Order::kBig, 0x2000, 0x47F1},
    {"BADC", Order::kBig, Order::kLittle, 0xF147, 0x0020},
    {"DCBA", Order::kLittle, Order::kLittle, 0x0020, 0xF147},
}};

RegisterMapConfig FloatPanMap(Order word_order, Order byte_order) {
    RegisterMapConfig c = DefaultRegisterMapConfig();
    c[Signal::kPanPos].type = ValueType::kFloat32;
    c[Signal::kPanPos].scale = 1.0;
    c[Signal::kPanPos].wrap = false;
    c[Signal::kPanPos].word_order = word_order;
    c[Signal::kPanPos].byte_order = byte_order;
    return c;
}

TEST(RegisterMapSwaps, Float123456AllFourOrdersDecode) {
    for (const OrderVector& v : kFloatVectors) {
        EXPECT_EQ(U32FromWords(v.w0, v.w1, v.word_order, v.byte_order), 0x47F12000u) << v.name;
        const RegisterMap map(FloatPanMap(v.word_order, v.byte_order));
        const std::array<std::uint16_t, 2> words = {v.w0, v.w1};
        EXPECT_DOUBLE_EQ(map.DecodeValue(Signal::kPanPos, words), 123456.0) << v.name;
    }
}

TEST(RegisterMapSwaps, Float123456AllFourOrdersEncode) {
    for (const OrderVector& v : kFloatVectors) {
        const auto w = WordsFromU32(0x47F12000u, v.word_order, v.byte_order);
        EXPECT_EQ(w[0], v.w0) << v.name;
        EXPECT_EQ(w[1], v.w1) << v.name;
        const RegisterMap map(FloatPanMap(v.word_order, v.byte_order));
        std::array<std::uint16_t, 2> out{};
        ASSERT_EQ(map.EncodeValue(Signal::kPanPos, 123456.0, out), 2u) << v.name;
        EXPECT_EQ(out[0], v.w0) << v.name;
        EXPECT_EQ(out[1], v.w1) << v.name;
    }
}

TEST(RegisterMapSwaps, Int32BothWordOrders) {
    // -123456789 = 0xF8A432EB; high word first (Oriental Motor AZ) and low word first
    // (Inovance), drivers/pt/README.md "Register map".
    RegisterMapConfig c = DefaultRegisterMapConfig();
    c[Signal::kTiltPos].scale = 1.0;
    const std::array<std::uint16_t, 2> big = {0xF8A4, 0x32EB};
    const std::array<std::uint16_t, 2> little = {0x32EB, 0xF8A4};
    EXPECT_DOUBLE_EQ(RegisterMap(c).DecodeValue(Signal::kTiltPos, big), -123456789.0);
    c[Signal::kTiltPos].word_order = Order::kLittle;
    const RegisterMap lmap(c);
    EXPECT_DOUBLE_EQ(lmap.DecodeValue(Signal::kTiltPos, little), -123456789.0);
    std::array<std::uint16_t, 2> out{};
    ASSERT_EQ(lmap.EncodeValue(Signal::kTiltPos, -123456789.0, out), 2u);
    EXPECT_EQ(out, little);
}

TEST(RegisterMapNames, ConfigNamesRoundTrip) {
    for (std::size_t i = 0; i < kSignalCount; ++i) {
        const auto s = static_cast<Signal>(i);
        EXPECT_EQ(SignalFromName(SignalName(s)), s);
    }
    EXPECT_EQ(TableFromName("input"), Table::kInput);
    EXPECT_EQ(ValueTypeFromName("float32"), ValueType::kFloat32);
    EXPECT_EQ(OrderFromName("little"), Order::kLittle);
    EXPECT_FALSE(SignalFromName("pan").has_value());
    EXPECT_FALSE(TableFromName("").has_value());
    EXPECT_FALSE(ValueTypeFromName("int64").has_value());
    for (const OrderVector& v : kFloatVectors) {
        Order w = Order::kBig;
        Order b = Order::kBig;
        ASSERT_TRUE(OrdersFromLayout(v.name, w, b));
        EXPECT_EQ(w, v.word_order) << v.name;
        EXPECT_EQ(b, v.byte_order) << v.name;
    }
    Order w = Order::kBig;
    Order b = Order::kBig;
    EXPECT_FALSE(OrdersFromLayout("ACBD", w, b));
}

TEST(RegisterMapCodec, SixteenBitTypesScaleOffsetInvert) {
    RegisterMapConfig c = DefaultRegisterMapConfig();
    SignalSpec& t = c[Signal::kTiltPos];
    t.type = ValueType::kInt16;
    t.scale = 0.1;
    t.offset = 5.0;
    t.invert = true;
    const RegisterMap map(c);
    const std::array<std::uint16_t, 1> w = {0xFF9C};  // -100
    // -(0.1 * -100 + 5) = 5
    EXPECT_NEAR(map.DecodeValue(Signal::kTiltPos, w), 5.0, 1e-12);
    std::array<std::uint16_t, 2> out{};
    ASSERT_EQ(map.EncodeValue(Signal::kTiltPos, 5.0, out), 1u);
    EXPECT_EQ(out[0], 0xFF9C);
    // uint16 range check: a value that does not fit is refused (0 words), not wrapped.
    EXPECT_EQ(map.EncodeValue(Signal::kTiltPos, -5000.0, out), 0u);
}

TEST(RegisterMapCodec, WrapIntoRange) {
    const RegisterMap map(DefaultRegisterMapConfig());  // pan wraps into [0, 360)
    std::array<std::uint16_t, 2> w{};
    ASSERT_EQ(map.EncodeValue(Signal::kPanPos, -0.5, w), 2u);
    EXPECT_NEAR(map.DecodeValue(Signal::kPanPos, w), 359.5, 1e-9);
    ASSERT_EQ(map.EncodeValue(Signal::kPanPos, 720.25, w), 2u);
    EXPECT_NEAR(map.DecodeValue(Signal::kPanPos, w), 0.25, 1e-9);
}

TEST(RegisterMapCodec, RoundTripRandomAllTypesAndOrders) {
    std::mt19937 rng(0xC0FFEE);  // fixed seed: the test must be reproducible
    const std::array<ValueType, 5> types = {ValueType::kInt16, ValueType::kUint16,
                                            ValueType::kInt32, ValueType::kUint32,
                                            ValueType::kFloat32};
    std::uniform_real_distribution<double> deg(0.0, 300.0);
    for (ValueType type : types) {
        for (Order wo : {Order::kBig, Order::kLittle}) {
            for (Order bo : {Order::kBig, Order::kLittle}) {
                RegisterMapConfig c = DefaultRegisterMapConfig();
                SignalSpec& s = c[Signal::kTiltPos];
                s.type = type;
                s.word_order = wo;
                s.byte_order = bo;
                s.scale = 0.01;
                const RegisterMap map(c);
                for (int i = 0; i < 200; ++i) {
                    const double v = deg(rng);
                    std::array<std::uint16_t, 2> w{};
                    const std::size_t n = map.EncodeValue(Signal::kTiltPos, v, w);
                    ASSERT_GT(n, 0u);
                    const double back = map.DecodeValue(Signal::kTiltPos, std::span(w).first(n));
                    const double tol = type == ValueType::kFloat32 ? 1e-3 : 0.005 + 1e-9;
                    EXPECT_NEAR(back, v, tol);
                }
            }
        }
    }
}

TEST(RegisterMapDecode, BlockWithStartAddressYieldsReading) {
    const RegisterMap map(DefaultRegisterMapConfig());
    // pan 123.45 deg, tilt -7.5 deg, status moving + fault.
    const std::array<std::uint16_t, 5> regs = {0x0000, 12345, 0xFFFF, 0xFD12, 0x0005};
    PtReading r;
    ASSERT_EQ(map.Decode(Table::kHolding, 0, regs, r), DecodeStatus::kOk);
    EXPECT_EQ(r.present & (kHasPan | kHasTilt | kHasMoving | kHasInPosition | kHasFault),
              kHasPan | kHasTilt | kHasMoving | kHasInPosition | kHasFault);
    EXPECT_NEAR(r.pan_rad * kRadToDeg, 123.45, 1e-9);
    EXPECT_NEAR(r.tilt_rad * kRadToDeg, -7.5, 1e-9);
    EXPECT_TRUE(r.moving);
    EXPECT_FALSE(r.in_position);
    EXPECT_TRUE(r.fault);

    // A block starting at 2 holds tilt and status only; pan is left untouched.
    PtReading r2;
    ASSERT_EQ(map.Decode(Table::kHolding, 2, std::span(regs).subspan(2), r2), DecodeStatus::kOk);
    EXPECT_EQ(r2.present & kHasPan, 0u);
    EXPECT_NE(r2.present & kHasTilt, 0u);
    // A block that cuts a 32-bit value in half does not decode it.
    PtReading r3;
    EXPECT_EQ(map.Decode(Table::kHolding, 1, std::span(regs).subspan(1, 2), r3),
              DecodeStatus::kNoSignal);
    // The wrong table, and an empty block.
    PtReading r4;
    EXPECT_EQ(map.Decode(Table::kInput, 0, regs, r4), DecodeStatus::kNoSignal);
    EXPECT_EQ(map.Decode(Table::kHolding, 0, {}, r4), DecodeStatus::kNoSignal);
    EXPECT_EQ(r4.present, 0u);
    // A block at the very end of the address space must not overflow the range arithmetic.
    const std::array<std::uint16_t, 3> tail = {1, 2, 3};
    EXPECT_EQ(map.Decode(Table::kHolding, 65534, tail, r4), DecodeStatus::kNoSignal);
}

TEST(RegisterMapDecode, PlatformPositionInMetres) {
    // The crane's platform position beside the PT's registers (world.platform.source modbus):
    // x int32 in mm at 20-21, y float32 CDAB at 22-23 with a 100 m offset, z int16 in cm at 24.
    RegisterMapConfig c = DefaultRegisterMapConfig();
    SignalSpec x;
    x.enabled = true;
    x.address = 20;
    x.type = ValueType::kInt32;
    x.scale = 0.001;
    c[Signal::kPlatformX] = x;
    SignalSpec y = x;
    y.address = 22;
    y.type = ValueType::kFloat32;
    y.word_order = Order::kLittle;
    y.scale = 1.0;
    y.offset = 100.0;  // metres for a platform signal
    c[Signal::kPlatformY] = y;
    SignalSpec z = x;
    z.address = 24;
    z.type = ValueType::kInt16;
    z.scale = 0.01;
    c[Signal::kPlatformZ] = z;
    const RegisterMap map(c);
    // x = -123456 mm; y = 2.5 (float 0x40200000, words swapped) + 100; z = 150 cm.
    const std::array<std::uint16_t, 5> regs = {0xFFFE, 0x1DC0, 0x0000, 0x4020, 150};
    PtReading r;
    ASSERT_EQ(map.Decode(Table::kHolding, 20, regs, r), DecodeStatus::kOk);
    EXPECT_EQ(r.present, kHasPlatform);
    EXPECT_NEAR(r.platform_m[0], -123.456, 1e-12);
    EXPECT_NEAR(r.platform_m[1], 102.5, 1e-12);
    EXPECT_NEAR(r.platform_m[2], 1.5, 1e-12);
    // One poll reads pan..status and the platform: the plan merges them across the gap.
    ASSERT_EQ(map.read_plan().size(), 1u);
    EXPECT_EQ(map.read_plan()[0].start, 0);
    EXPECT_EQ(map.read_plan()[0].count, 25);
    // A platform position is metres: no wrap, no limits.
    c[Signal::kPlatformX].wrap = true;
    EXPECT_THROW(RegisterMap{c}, std::invalid_argument);
    c[Signal::kPlatformX].wrap = false;
    c[Signal::kPlatformX].has_limits = true;
    EXPECT_THROW(RegisterMap{c}, std::invalid_argument);
    EXPECT_FALSE(IsWritable(Signal::kPlatformX));
    EXPECT_TRUE(IsPlatformSignal(Signal::kPlatformZ));
    EXPECT_FALSE(IsPlatformSignal(Signal::kPanPos));
}

TEST(RegisterMapDecode, NonFiniteFloatIsReported) {
    const RegisterMap map(FloatPanMap(Order::kBig, Order::kBig));
    const std::array<std::uint16_t, 4> regs = {0x7FC0, 0x0000, 0, 0};  // NaN pan
    PtReading r;
    EXPECT_EQ(map.Decode(Table::kHolding, 0, regs, r), DecodeStatus::kNonFinite);
    EXPECT_EQ(r.present & kHasPan, 0u);
}

TEST(RegisterMapDecode, CoilStatusBits) {
    RegisterMapConfig c = DefaultRegisterMapConfig();
    c[Signal::kMoving].table = Table::kDiscrete;
    c[Signal::kMoving].address = 7;
    c[Signal::kMoving].active_high = false;
    const RegisterMap map(c);
    const std::array<std::uint16_t, 1> bits = {0};
    PtReading r;
    ASSERT_EQ(map.Decode(Table::kDiscrete, 7, bits, r), DecodeStatus::kOk);
    EXPECT_TRUE(r.moving);                 // active low
    ASSERT_FALSE(map.warnings().empty());  // moving cannot join the register read
}

TEST(RegisterMapWrite, LimitsClampAndRefuse) {
    const RegisterMap map(DefaultRegisterMapConfig());  // tilt target limits [-60, 60]
    RegisterWrite w;
    double sent = 0.0;
    EXPECT_EQ(map.EncodeWrite(Signal::kTiltTarget, -15.0, 0.5, w, &sent), EncodeStatus::kOk);
    EXPECT_EQ(w.address, 12);
    ASSERT_EQ(w.words.size(), 2u);
    EXPECT_EQ(w.words[0], 0xFFFF);  // -1500 = 0xFFFFFA24, high word first
    EXPECT_EQ(w.words[1], 0xFA24);
    EXPECT_EQ(map.EncodeWrite(Signal::kTiltTarget, 60.3, 0.5, w, &sent), EncodeStatus::kClamped);
    EXPECT_DOUBLE_EQ(sent, 60.0);
    EXPECT_EQ(map.EncodeWrite(Signal::kTiltTarget, 61.0, 0.5, w), EncodeStatus::kOutOfLimits);
    EXPECT_EQ(map.EncodeWrite(Signal::kTiltTarget, std::nan(""), 0.5, w), EncodeStatus::kNonFinite);
    EXPECT_EQ(map.EncodeWrite(Signal::kPanPos, 1.0, 0.5, w), EncodeStatus::kNotWritable);
}

TEST(RegisterMapWrite, MergeContiguousIntoOneFc16) {
    const RegisterMap map(DefaultRegisterMapConfig());
    RegisterWrite pan, tilt, speed;
    ASSERT_EQ(map.EncodeWrite(Signal::kPanTarget, 90.0, 0.0, pan), EncodeStatus::kOk);
    ASSERT_EQ(map.EncodeWrite(Signal::kTiltTarget, -15.0, 0.0, tilt), EncodeStatus::kOk);
    ASSERT_EQ(map.EncodeWrite(Signal::kPanSpeed, 8.0, 0.0, speed), EncodeStatus::kOk);
    const auto merged = MergeWrites({speed, tilt, pan});
    ASSERT_EQ(merged.size(), 1u);  // 10..14 contiguous
    EXPECT_EQ(merged[0].address, 10);
    const std::vector<std::uint16_t> expect = {0x0000, 9000, 0xFFFF, 0xFA24, 800};
    EXPECT_EQ(merged[0].words, expect);
}

void ExpectConfigError(const RegisterMapConfig& c, const std::string& needle) {
    try {
        const RegisterMap map(c);
        FAIL() << "expected std::invalid_argument mentioning " << needle;
    } catch (const std::invalid_argument& e) {
        EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
    }
}

TEST(RegisterMapConfigErrors, NameTheSignal) {
    RegisterMapConfig c = DefaultRegisterMapConfig();
    c[Signal::kTiltPos].address = 1;  // overlaps pan (0..1)
    ExpectConfigError(c, "tilt_pos");

    c = DefaultRegisterMapConfig();
    c[Signal::kPanTarget].has_limits = false;
    ExpectConfigError(c, "pan_target");

    c = DefaultRegisterMapConfig();
    c[Signal::kTiltPos].address = 200;  // pan 0..1 and tilt 200..201: 202 registers
    ExpectConfigError(c, "tilt_pos");

    c = DefaultRegisterMapConfig();
    c[Signal::kFault].bit = 0;  // same bit as moving
    ExpectConfigError(c, "fault");

    c = DefaultRegisterMapConfig();
    c[Signal::kInPosition].bit = 16;
    ExpectConfigError(c, "in_position");

    c = DefaultRegisterMapConfig();
    c[Signal::kTiltTarget].table = Table::kInput;
    ExpectConfigError(c, "tilt_target");

    c = DefaultRegisterMapConfig();
    c[Signal::kPanPos].scale = 0.0;
    ExpectConfigError(c, "pan_pos");

    c = DefaultRegisterMapConfig();
    c[Signal::kPanPos].wrap_max_deg = -1.0;
    ExpectConfigError(c, "pan_pos");

    c = DefaultRegisterMapConfig();
    c[Signal::kTiltPos].enabled = false;
    ExpectConfigError(c, "tilt_pos");

    c = DefaultRegisterMapConfig();
    c[Signal::kPanSpeed].address = 65535;
    c[Signal::kPanSpeed].type = ValueType::kInt32;  // 65535..65536
    ExpectConfigError(c, "pan_speed");

    c = DefaultRegisterMapConfig();
    c.max_read_registers = 126;
    ExpectConfigError(c, "max_read_registers");
}

TEST(RegisterMapPlan, DefaultIsOneContiguousRead) {
    const RegisterMap map(DefaultRegisterMapConfig());
    ASSERT_EQ(map.read_plan().size(), 1u);
    EXPECT_EQ(map.read_plan()[0].start, 0);
    EXPECT_EQ(map.read_plan()[0].count, 5);
    EXPECT_TRUE(map.read_plan()[0].essential);
    EXPECT_TRUE(map.warnings().empty());
}

TEST(RegisterMapPlan, FarSignalsSplitAndWarn) {
    RegisterMapConfig c = DefaultRegisterMapConfig();
    c[Signal::kMoving].address = 300;  // status far away: its own read, and a warning
    c[Signal::kInPosition].address = 300;
    c[Signal::kFault].address = 300;
    c[Signal::kPanVel].enabled = true;
    c[Signal::kPanVel].table = Table::kInput;
    c[Signal::kPanVel].address = 40;
    c[Signal::kPanVel].type = ValueType::kInt16;
    const RegisterMap map(c);
    ASSERT_EQ(map.read_plan().size(), 3u);
    EXPECT_EQ(map.read_plan()[0].count, 4);  // pan + tilt
    EXPECT_EQ(map.read_plan()[1].table, Table::kHolding);
    EXPECT_EQ(map.read_plan()[1].start, 300);
    EXPECT_EQ(map.read_plan()[2].table, Table::kInput);
    EXPECT_EQ(map.warnings().size(), 3u);  // one per status bit
}

TEST(RegisterMapPlan, PanAndTiltInDifferentTablesWarn) {
    RegisterMapConfig c = DefaultRegisterMapConfig();
    c[Signal::kTiltPos].table = Table::kInput;
    const RegisterMap map(c);
    EXPECT_EQ(map.read_plan().size(), 2u);
    EXPECT_FALSE(map.warnings().empty());
}

TEST(RegisterMapNames, TablesAreComplete) {
    test::ExpectCompleteTable(kSignalNames, kSignalCount);
    // By hand: the enumerators of each.
    test::ExpectCompleteTable(kTableNames, 4);
    test::ExpectCompleteTable(kValueTypeNames, 5);
    test::ExpectCompleteTable(kOrderNames, 2);
    test::ExpectCompleteTable(kEncodeStatusNames, 6);
    EXPECT_EQ(SignalName(static_cast<Signal>(kSignalCount)), "?");
}

}  // namespace
}  // namespace hatch::pt
