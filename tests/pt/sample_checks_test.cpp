// Frozen-value detection: unchanged raw angles while moving, a stopped heartbeat, and what does
// not count (at rest, changing values). Sample assembly: a poll's reads → the sample, its stamp
// and flags worked out by hand from the registers and the request/response times.
#include "hatch/pt/sample_checks.hpp"

#include <gtest/gtest.h>

#include <array>
#include <numbers>
#include <vector>

namespace hatch::pt {
namespace {

PtReading Reading(std::uint32_t pan_raw, std::uint32_t tilt_raw, bool moving) {
    PtReading r;
    r.present = kHasPan | kHasTilt | kHasMoving;
    r.pan_raw = pan_raw;
    r.tilt_raw = tilt_raw;
    r.moving = moving;
    return r;
}

TEST(FrozenDetector, UnchangedWhileMovingAfterNPolls) {
    FrozenDetector d(3);
    EXPECT_FALSE(d.Update(Reading(1, 1, true), false));  // first: nothing to compare
    EXPECT_FALSE(d.Update(Reading(1, 1, true), false));
    EXPECT_FALSE(d.Update(Reading(1, 1, true), false));
    EXPECT_TRUE(d.Update(Reading(1, 1, true), false));   // third unchanged poll
    EXPECT_FALSE(d.Update(Reading(2, 1, true), false));  // a change clears it
}

TEST(FrozenDetector, AtRestIsNotFrozen) {
    FrozenDetector d(2);
    for (int i = 0; i < 10; ++i)
        EXPECT_FALSE(d.Update(Reading(5, 5, false), false));
}

TEST(FrozenDetector, WithoutMovingBitTheCommandedMotionCounts) {
    FrozenDetector d(2);
    PtReading r = Reading(7, 7, false);
    r.present = kHasPan | kHasTilt;  // no moving bit mapped
    EXPECT_FALSE(d.Update(r, false));
    EXPECT_FALSE(d.Update(r, false));
    EXPECT_FALSE(d.Update(r, false));
    EXPECT_FALSE(d.Update(r, true));
    EXPECT_TRUE(d.Update(r, true));
}

TEST(FrozenDetector, StoppedHeartbeatAtRest) {
    FrozenDetector d(2);
    PtReading r = Reading(1, 1, false);
    r.present |= kHasHeartbeat;
    r.heartbeat = 1.0;
    EXPECT_FALSE(d.Update(r, false));
    r.heartbeat = 2.0;
    EXPECT_FALSE(d.Update(r, false));
    EXPECT_FALSE(d.Update(r, false));
    EXPECT_TRUE(d.Update(r, false));
    d.Reset();
    EXPECT_FALSE(d.frozen());
    EXPECT_FALSE(d.Update(r, false));
}

constexpr double kRadToDeg = 180.0 / std::numbers::pi;

// The default map's block at 0: pan (0.01 deg int32 at 0-1), tilt (2-3), status bits (4).
std::array<std::uint16_t, 5> Block(std::int32_t pan_centideg,
                                   std::int32_t tilt_centideg,
                                   std::uint16_t status) {
    const auto hi = [](std::int32_t v) {
        return static_cast<std::uint16_t>(static_cast<std::uint32_t>(v) >> 16);
    };
    const auto lo = [](std::int32_t v) {
        return static_cast<std::uint16_t>(static_cast<std::uint32_t>(v) & 0xFFFF);
    };
    return {hi(pan_centideg), lo(pan_centideg), hi(tilt_centideg), lo(tilt_centideg), status};
}

// Maps one more register signal into `c`.
void AddSignal(RegisterMapConfig& c,
               Signal signal,
               std::uint16_t address,
               ValueType type,
               double scale = 1.0) {
    SignalSpec s;
    s.enabled = true;
    s.address = address;
    s.type = type;
    s.scale = scale;
    c[signal] = s;
}

TEST(SampleAssembler, OneReadGivesTheSampleAtItsMidpointWithItsStatusAsFlags) {
    const RegisterMap map(DefaultRegisterMapConfig());
    SampleAssembler a(map, 10);
    a.Begin();
    // pan 123.45 deg, tilt −7.5 deg, moving + fault; asked at 1000 ns, answered at 3001 ns.
    a.AddRead(Table::kHolding, 0, Block(12345, -750, 0x5), 1000, 3001, true);
    const std::optional<PtSample> s = a.Finish(false);
    ASSERT_TRUE(s.has_value());
    EXPECT_EQ(s->t_ns, 2000);            // 1000 + 2001 / 2, in integers
    EXPECT_EQ(s->uncertainty_ns, 1000);  // half the round trip
    EXPECT_NEAR(s->pan_rad * kRadToDeg, 123.45, 1e-9);
    EXPECT_NEAR(s->tilt_rad * kRadToDeg, -7.5, 1e-9);
    EXPECT_EQ(s->flags, kFlagMoving | kFlagFault);
}

TEST(SampleAssembler, TheTimedReadStampsTheSampleAndThePlatformReadItsPosition) {
    RegisterMapConfig c = DefaultRegisterMapConfig();
    AddSignal(c, Signal::kPlatformX, 20, ValueType::kInt16, 0.01);
    AddSignal(c, Signal::kPlatformY, 21, ValueType::kInt16, 0.01);
    const RegisterMap map(c);
    SampleAssembler a(map, 10);
    a.Begin();
    a.AddRead(Table::kHolding, 0, Block(100, 200, 0), 10'000, 12'000, true);
    const std::array<std::uint16_t, 2> platform = {250, 125};  // 2.5 m, 1.25 m
    a.AddRead(Table::kHolding, 20, platform, 20'000, 30'000, false);
    const std::optional<PtSample> s = a.Finish(false);
    ASSERT_TRUE(s.has_value());
    EXPECT_EQ(s->t_ns, 11'000);
    EXPECT_EQ(s->uncertainty_ns, 1'000);
    EXPECT_EQ(a.reading().platform_t_ns, 25'000);
    EXPECT_NEAR(a.reading().platform_m[0], 2.5, 1e-12);
    EXPECT_NEAR(a.reading().platform_m[1], 1.25, 1e-12);
    // The next poll starts afresh: a read without pan makes no sample from the last one's.
    a.Begin();
    EXPECT_EQ(a.reading().platform_t_ns, 0);
    const std::array<std::uint16_t, 5> block = Block(100, 200, 0);
    a.AddRead(Table::kHolding, 2, std::span(block).subspan(2), 40'000, 41'000, true);
    EXPECT_FALSE(a.Finish(false).has_value());
}

TEST(SampleAssembler, UnchangedAnglesWhileMovingAreFlaggedFrozenUntilAReset) {
    const RegisterMap map(DefaultRegisterMapConfig());
    SampleAssembler a(map, 2);
    std::vector<bool> frozen;
    for (int i = 0; i < 5; ++i) {
        if (i == 4) {
            a.Reset();  // a reconnect
        }
        a.Begin();
        a.AddRead(Table::kHolding, 0, Block(500, 500, 0x1), i * 100, i * 100 + 10, true);
        const std::optional<PtSample> s = a.Finish(false);
        ASSERT_TRUE(s.has_value());
        frozen.push_back((s->flags & kFlagFrozen) != 0);
    }
    EXPECT_EQ(frozen, (std::vector<bool>{false, false, true, true, false}));
}

TEST(SampleAssembler, WithoutAMovingBitTheExpectedMotionDecidesFrozen) {
    RegisterMapConfig c = DefaultRegisterMapConfig();
    c[Signal::kMoving].enabled = false;
    const RegisterMap map(c);
    SampleAssembler a(map, 1);
    const auto poll = [&](bool motion_expected) {
        a.Begin();
        a.AddRead(Table::kHolding, 0, Block(500, 500, 0), 0, 10, true);
        return (a.Finish(motion_expected)->flags & kFlagFrozen) != 0;
    };
    EXPECT_FALSE(poll(true));   // nothing to compare yet
    EXPECT_FALSE(poll(false));  // unchanged, but at rest
    EXPECT_TRUE(poll(true));
}

TEST(SampleAssembler, ANonFiniteValueMakesNoSampleAndIsNotSeenByTheFrozenCheck) {
    RegisterMapConfig c = DefaultRegisterMapConfig();
    AddSignal(c, Signal::kHeartbeat, 6, ValueType::kFloat32);
    const RegisterMap map(c);
    SampleAssembler a(map, 2);
    const auto poll = [&](std::uint16_t hb_high) {
        const std::array<std::uint16_t, 5> b = Block(500, 500, 0);
        // Heartbeat float32 at 6-7: 0x3F80 0000 is 1.0, 0x7FC0 0000 a NaN.
        const std::array<std::uint16_t, 8> regs = {b[0], b[1], b[2], b[3], b[4], 0, hb_high, 0};
        a.Begin();
        a.AddRead(Table::kHolding, 0, regs, 0, 10, true);
        return a.Finish(false);
    };
    ASSERT_TRUE(poll(0x3F80).has_value());
    EXPECT_FALSE(poll(0x7FC0).has_value());  // pan and tilt decoded, yet no sample
    // The heartbeat stopped at 1.0: frozen on the second unchanged poll after the first, the
    // NaN poll not counted among them.
    std::optional<PtSample> s = poll(0x3F80);
    ASSERT_TRUE(s.has_value());
    EXPECT_EQ(s->flags & kFlagFrozen, 0u);
    s = poll(0x3F80);
    ASSERT_TRUE(s.has_value());
    EXPECT_NE(s->flags & kFlagFrozen, 0u);
}

}  // namespace
}  // namespace hatch::pt
