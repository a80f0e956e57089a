// Frozen-value detection: unchanged raw angles while moving, a stopped heartbeat, and what does
// not count (at rest, changing values). Sample assembly: a poll's reads → the sample, its stamp
// and flags worked out by hand from the registers and the request/response times. Recorded
// polls: hand-made sequences of read responses, as a capture holds them, → the polls and
// samples the poller made of them.
#include "hatch/pt/sample_checks.hpp"

#include <gtest/gtest.h>

#include <array>
#include <numbers>
#include <tuple>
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

// What RecordedPolls hands on, one entry per poll: which of pan and tilt its reading holds, its
// sample's stamp (-1: no sample) and its platform stamp.
struct PollLog {
    using Poll = std::tuple<std::uint32_t, std::int64_t, std::int64_t>;
    std::vector<Poll> polls;
    RecordedPolls::OnPoll Sink() {
        return [this](const PtReading& r, const std::optional<PtSample>& s) {
            polls.emplace_back(r.present & (kHasPan | kHasTilt), s ? s->t_ns : -1, r.platform_t_ns);
        };
    }
};

constexpr std::uint32_t kPanTilt = kHasPan | kHasTilt;

TEST(RecordedPolls, WithAOneReadPlanEveryReadIsASampleOfItsOwn) {
    const RegisterMap map(DefaultRegisterMapConfig());
    ASSERT_EQ(map.read_plan().size(), 1U);
    PollLog log;
    RecordedPolls polls(map, 10, log.Sink());
    polls.AddRead(Table::kHolding, 0, Block(100, 200, 0), 1000, 3000);
    polls.AddRead(Table::kHolding, 0, Block(101, 200, 0), 11'000, 12'000);
    EXPECT_EQ(log.polls, (std::vector<PollLog::Poll>{{kPanTilt, 2000, 0}, {kPanTilt, 11'500, 0}}));
    polls.Flush();  // nothing is open
    EXPECT_EQ(log.polls.size(), 2U);
}

// Pan, tilt and the status word at holding 0-4, the platform at holding 40-41: too far to share
// the read, so each poll is two reads, the second ending it.
TEST(RecordedPolls, TheReadsOfOnePollAreOneSampleWithThePlatformFromItsOwnRead) {
    RegisterMapConfig c = DefaultRegisterMapConfig();
    AddSignal(c, Signal::kPlatformX, 40, ValueType::kInt16, 0.01);
    AddSignal(c, Signal::kPlatformY, 41, ValueType::kInt16, 0.01);
    const RegisterMap map(c);
    ASSERT_EQ(map.read_plan().size(), 2U);
    ASSERT_EQ(map.read_plan()[1].start, 40U);
    PollLog log;
    std::vector<double> platform_x;
    RecordedPolls polls(map, 10, [&](const PtReading& r, const std::optional<PtSample>& s) {
        log.Sink()(r, s);
        platform_x.push_back(r.platform_m[0]);
    });
    const std::array<std::uint16_t, 2> platform = {250, 125};
    polls.AddRead(Table::kHolding, 0, Block(100, 200, 0), 1000, 3000);
    EXPECT_TRUE(log.polls.empty());  // the poll waits for its platform read
    polls.AddRead(Table::kHolding, 40, platform, 5000, 7000);
    // The next poll's platform read was lost: its pan read ends it when the one after begins.
    polls.AddRead(Table::kHolding, 0, Block(100, 200, 0), 11'000, 13'000);
    polls.AddRead(Table::kHolding, 0, Block(100, 200, 0), 21'000, 23'000);
    polls.AddRead(Table::kHolding, 40, platform, 25'000, 27'000);
    EXPECT_EQ(log.polls,
              (std::vector<PollLog::Poll>{
                  {kPanTilt, 2000, 6000}, {kPanTilt, 12'000, 0}, {kPanTilt, 22'000, 26'000}}));
    EXPECT_EQ(platform_x, (std::vector<double>{2.5, 0.0, 2.5}));
}

// Tilt in the input table, the fault bit a coil: a poll is the pan read, the tilt read and a
// coil read no capture of Modbus/TCP registers holds, so the tilt read ends it.
TEST(RecordedPolls, APollEndsAtItsLastRegisterReadAndALostReadCostsItsSample) {
    RegisterMapConfig c = DefaultRegisterMapConfig();
    c[Signal::kTiltPos].table = Table::kInput;
    c[Signal::kTiltPos].address = 0;
    c[Signal::kFault].table = Table::kCoil;
    c[Signal::kFault].address = 0;
    c[Signal::kFault].bit = -1;
    const RegisterMap map(c);
    ASSERT_EQ(map.read_plan().size(), 3U);
    ASSERT_EQ(map.read_plan()[1].table, Table::kInput);
    ASSERT_EQ(map.read_plan()[2].table, Table::kCoil);
    PollLog log;
    RecordedPolls polls(map, 10, log.Sink());
    const std::array<std::uint16_t, 5> block = Block(1000, -500, 0x1);  // 10°, −5°, moving
    const std::span<const std::uint16_t> pan = std::span(block).first(2);
    const std::span<const std::uint16_t> tilt = std::span(block).subspan(2, 2);
    ASSERT_EQ(map.read_plan()[0].count, 5U);  // pan with the status word at 4
    polls.AddRead(Table::kHolding, 0, block, 1000, 3000);
    polls.AddRead(Table::kInput, 0, tilt, 4000, 6000);
    ASSERT_EQ(log.polls.size(), 1U);
    // This poll's tilt read was lost: the next pan read ends it, without a sample.
    polls.AddRead(Table::kHolding, 0, block, 11'000, 13'000);
    polls.AddRead(Table::kHolding, 0, block, 21'000, 23'000);
    polls.AddRead(Table::kInput, 0, tilt, 24'000, 26'000);
    // Another client's read of pan alone is no read of the plan: it ends the open poll and is
    // a poll of its own, stamped by itself (without tilt, no sample either).
    polls.AddRead(Table::kHolding, 0, block, 31'000, 33'000);
    polls.AddRead(Table::kHolding, 0, pan, 41'000, 43'000);
    // The end of the recording ends the poll it cut.
    polls.AddRead(Table::kHolding, 0, block, 51'000, 53'000);
    polls.Flush();
    polls.Flush();
    EXPECT_EQ(log.polls, (std::vector<PollLog::Poll>{{kPanTilt, 2000, 0},
                                                     {kHasPan, -1, 0},
                                                     {kPanTilt, 22'000, 0},
                                                     {kHasPan, -1, 0},
                                                     {kHasPan, -1, 0},
                                                     {kHasPan, -1, 0}}));
}

}  // namespace
}  // namespace hatch::pt
