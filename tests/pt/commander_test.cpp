// Commander: refusals with reasons, clamping, one FC16 write, done detection by angle, by the
// in-position bit (after its hold-off) and by timeout, and the sweep's two legs.
#include "hatch/pt/commander.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <stdexcept>

namespace hatch::pt {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;
constexpr std::int64_t kMs = 1'000'000;

PtSample At(std::int64_t t_ns, double pan_deg, double tilt_deg, std::uint32_t flags = 0) {
    return {t_ns, pan_deg * kDeg, tilt_deg * kDeg, 0, flags};
}

class CommanderTest : public ::testing::Test {
  protected:
    RegisterMap map_{DefaultRegisterMapConfig()};  // tilt [-60, 60], speeds [0.1, 30]
};

TEST_F(CommanderTest, MoveToWritesOneFc16WithTargetsAndSpeeds) {
    Commander c(map_);
    ASSERT_FALSE(c.OnSample(At(0, 0.0, 0.0)).has_value());  // known pose: (0, 0)
    const CommandOutcome o = c.MoveTo({90.0, -15.0}, 10.0, 0);
    ASSERT_TRUE(o.accepted) << o.reason;
    ASSERT_EQ(o.command.writes.size(), 1u);
    EXPECT_EQ(o.command.writes[0].address, 10);
    // Pan 9000, tilt −1500 (int32 ABCD), pan speed 10 deg/s, tilt 15/90 of it (arrive together).
    const std::vector<std::uint16_t> expect = {0, 9000, 0xFFFF, 0xFA24, 1000, 167};
    EXPECT_EQ(o.command.writes[0].words, expect);
    EXPECT_TRUE(o.command.expect_motion);
    EXPECT_EQ(c.phase(), CommandPhase::kMoving);
}

TEST_F(CommanderTest, RefusesOutOfLimitsWithReasonAndClampsNearMisses) {
    Commander c(map_);
    const CommandOutcome bad = c.MoveTo({10.0, 75.0}, 8.0, 0);
    EXPECT_FALSE(bad.accepted);
    EXPECT_NE(bad.reason.find("tilt_target"), std::string::npos) << bad.reason;
    EXPECT_NE(bad.reason.find("60"), std::string::npos) << bad.reason;
    EXPECT_EQ(c.phase(), CommandPhase::kIdle);
    EXPECT_FALSE(c.MoveTo({10.0, 0.0}, 0.0, 0).accepted);
    EXPECT_FALSE(c.MoveTo({10.0, std::nan("")}, 8.0, 0).accepted);
    // 60.3 is within the 0.5 deg clamp tolerance: sent as 60.
    const CommandOutcome near = c.MoveTo({10.0, 60.3}, 8.0, 0);
    ASSERT_TRUE(near.accepted) << near.reason;
    EXPECT_DOUBLE_EQ(c.target().tilt_deg, 60.0);
    // Speeds above the limit are clamped to it (30 deg/s = 3000).
    const CommandOutcome fast = c.MoveTo({10.0, 0.0}, 100.0, 0);
    ASSERT_TRUE(fast.accepted);
    EXPECT_EQ(fast.command.writes[0].words[4], 3000);
    // Pan wraps into [0, 360) before the limit check: −10 is 350.
    ASSERT_TRUE(c.MoveTo({-10.0, 0.0}, 8.0, 0).accepted);
    EXPECT_DOUBLE_EQ(c.target().pan_deg, 350.0);
}

TEST_F(CommanderTest, DoneByAngleWithinTolerance) {
    Commander c(map_);
    c.OnSample(At(0, 0.0, 0.0));
    ASSERT_TRUE(c.MoveTo({0.0, 10.0}, 10.0, 0).accepted);
    EXPECT_FALSE(c.OnSample(At(500 * kMs, 0.0, 5.0, kFlagMoving)).has_value());
    EXPECT_TRUE(c.busy());
    const auto clear = c.OnSample(At(1000 * kMs, 0.0, 9.95, kFlagMoving));
    ASSERT_TRUE(clear.has_value());
    EXPECT_FALSE(clear->expect_motion);
    EXPECT_TRUE(clear->writes.empty());
    EXPECT_EQ(c.phase(), CommandPhase::kDone);
}

TEST_F(CommanderTest, InPositionBitCountsOnlyAfterHoldoff) {
    Commander c(map_);
    c.OnSample(At(0, 0.0, 0.0));
    ASSERT_TRUE(c.MoveTo({0.0, 10.0}, 10.0, 0).accepted);
    // The previous move's bit is still up right after the command.
    c.OnSample(At(100 * kMs, 0.0, 0.5, kFlagInPosition));
    EXPECT_TRUE(c.busy());
    c.OnSample(At(300 * kMs, 0.0, 9.0, kFlagInPosition));
    EXPECT_EQ(c.phase(), CommandPhase::kDone);
}

TEST_F(CommanderTest, TimesOutWithoutProgress) {
    Commander c(map_);
    c.OnSample(At(0, 0.0, 0.0));
    ASSERT_TRUE(c.MoveTo({0.0, 10.0}, 10.0, 0).accepted);
    // Expected 1 s: timeout 1.5 × 1 s + 3 s margin.
    c.Tick(4'400 * kMs);
    EXPECT_TRUE(c.busy());
    c.Tick(4'600 * kMs);
    EXPECT_EQ(c.phase(), CommandPhase::kTimedOut);
}

TEST_F(CommanderTest, SweepHasTwoLegs) {
    Commander c(map_);
    c.OnSample(At(0, 0.0, 0.0));
    const CommandOutcome o = c.StartSweep({0.0, -20.0}, {0.0, 20.0}, 8.0, 0);
    ASSERT_TRUE(o.accepted) << o.reason;
    EXPECT_EQ(c.phase(), CommandPhase::kToSweepStart);
    EXPECT_EQ(o.command.writes[0].words[5], 2000);  // travel speed 20 deg/s on tilt
    const auto leg = c.OnSample(At(1'000 * kMs, 0.0, -20.0));
    ASSERT_TRUE(leg.has_value());
    EXPECT_EQ(c.phase(), CommandPhase::kSweeping);
    ASSERT_EQ(leg->writes.size(), 1u);
    EXPECT_EQ(leg->writes[0].words[3], 2000);  // tilt target 20 deg
    EXPECT_EQ(leg->writes[0].words[5], 800);   // sweep speed 8 deg/s on tilt
    c.OnSample(At(6'000 * kMs, 0.0, 20.0));
    EXPECT_EQ(c.phase(), CommandPhase::kDone);
    // A sweep whose far end is out of limits is refused before anything moves.
    const CommandOutcome bad = c.StartSweep({0.0, -20.0}, {0.0, 80.0}, 8.0, 0);
    EXPECT_FALSE(bad.accepted);
    EXPECT_NE(bad.reason.find("tilt_target"), std::string::npos);
}

TEST_F(CommanderTest, MapWithoutTargetsIsAConfigError) {
    RegisterMapConfig cfg = DefaultRegisterMapConfig();
    cfg[Signal::kPanTarget].enabled = false;
    const RegisterMap m(cfg);
    EXPECT_THROW(Commander{m}, std::invalid_argument);
}

}  // namespace
}  // namespace hatch::pt
