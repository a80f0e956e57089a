// Frozen-value detection: unchanged raw angles while moving, a stopped heartbeat, and what does
// not count (at rest, changing values).
#include "hatch/pt/sample_checks.hpp"

#include <gtest/gtest.h>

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

}  // namespace
}  // namespace hatch::pt
