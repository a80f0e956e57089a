// ScanController against a PT modelled in the test: the controller's register writes (default
// map: targets int32 0.01 deg ABCD at 10–13, speeds 0.01 deg/s at 14–15) move two linear axes,
// and the samples it is fed come from those axes every 20 ms. Checks the sweeps the PT really
// runs: where they go, how fast, in which order, and what happens when the PT does not answer.
#include "scan_controller.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <optional>
#include <stdexcept>
#include <vector>

namespace hatch::daemon {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;
constexpr int64_t kMs = 1'000'000;
constexpr int64_t kStep = 20 * kMs;

struct Axis {
    double pos = 0.0, target = 0.0, speed = 0.0;
    void Step(double dt) {
        const double d = target - pos;
        const double m = speed * dt;
        pos = std::fabs(d) <= m ? target : pos + std::copysign(m, d);
    }
};

int32_t S32(uint16_t hi, uint16_t lo) {
    return static_cast<int32_t>((static_cast<uint32_t>(hi) << 16) | lo);
}

// A PT that follows FC16 writes to the default map's targets and speeds.
struct FakePt {
    Axis pan, tilt;
    bool frozen = false;  // ignores every command
    int commands = 0;

    void Apply(const pt::PtCommand& c) {
        ++commands;
        if (frozen) {
            return;
        }
        for (const pt::RegisterWrite& w : c.writes) {
            ASSERT_EQ(w.address, 10);
            ASSERT_EQ(w.words.size(), 6u);
            pan.target = S32(w.words[0], w.words[1]) * 0.01;
            tilt.target = S32(w.words[2], w.words[3]) * 0.01;
            pan.speed = w.words[4] * 0.01;
            tilt.speed = w.words[5] * 0.01;
        }
    }
    pt::PtSample Sample(int64_t t) const { return {t, pan.pos * kDeg, tilt.pos * kDeg, 0, 0}; }
};

ScanSection Swipe(ScanTrigger trigger, bool bidirectional = false, double pause_s = 0.5) {
    ScanSection s;
    s.trigger = trigger;
    s.from_deg = -10.0;
    s.to_deg = 20.0;
    s.speed_deg_s = 10.0;
    s.hold_pan_deg = 30.0;
    s.pause_s = pause_s;
    s.bidirectional = bidirectional;
    return s;
}

class Harness {
  public:
    explicit Harness(const ScanSection& scan)
        : ctl_(pt::DefaultRegisterMapConfig(), scan, pt::CommanderConfig{}, 200 * kMs) {}

    // Runs for `seconds`, feeding a sample every 20 ms; records the tilt at each sample.
    void Run(double seconds, bool samples = true) {
        const int64_t end = t_ + static_cast<int64_t>(seconds * 1e9);
        while (t_ < end) {
            t_ += kStep;
            pt_.pan.Step(0.02);
            pt_.tilt.Step(0.02);
            std::optional<pt::PtCommand> c =
                samples ? ctl_.OnSample(pt_.Sample(t_)) : ctl_.OnTick(t_);
            if (c) {
                pt_.Apply(*c);
            }
            tilts_.push_back(pt_.tilt.pos);
        }
    }
    ScanRequestReply Stop() {
        std::optional<pt::PtCommand> c;
        const ScanRequestReply r = ctl_.Stop(t_, c);
        if (c) {
            pt_.Apply(*c);
        }
        return r;
    }
    ScanRequestReply Request() {
        std::optional<pt::PtCommand> c;
        const ScanRequestReply r = ctl_.Request(t_, c);
        if (c) {
            pt_.Apply(*c);
        }
        return r;
    }

    // Monotonic runs of the tilt at the sweep speed (10 deg/s = 0.2 deg a step): [start, end].
    std::vector<std::pair<double, double>> Sweeps() const {
        std::vector<std::pair<double, double>> out;
        std::size_t i = 1;
        while (i < tilts_.size()) {
            const double d = tilts_[i] - tilts_[i - 1];
            if (std::fabs(std::fabs(d) - 0.2) > 1e-6) {
                ++i;
                continue;
            }
            const std::size_t b = i - 1;
            while (i < tilts_.size() && std::fabs((tilts_[i] - tilts_[i - 1]) - d) < 1e-6) {
                ++i;
            }
            if (i < tilts_.size()) {  // a sweep cut off by the end of the run does not count
                out.emplace_back(tilts_[b], tilts_[i - 1]);
            }
        }
        return out;
    }

    ScanController ctl_;
    FakePt pt_;
    int64_t t_ = 0;
    std::vector<double> tilts_;
};

TEST(ScanController, AutoSweepsFromToAtTheScanSpeedAgainAndAgain) {
    Harness h(Swipe(ScanTrigger::kAuto));
    EXPECT_EQ(h.ctl_.state(), ControllerState::kWaitingForPt);
    h.Run(12.0);
    // Travel from (0, 0) to (30, −10) at 20 deg/s, sweep to 20 in 3 s, pause 0.5 s, travel
    // back at 20 deg/s (1.5 s), sweep again: at least two sweeps in 12 s, each from −10 to 20.
    const auto sweeps = h.Sweeps();
    ASSERT_GE(sweeps.size(), 2u);
    for (const auto& [a, b] : sweeps) {
        EXPECT_NEAR(a, -10.0, 0.21);
        EXPECT_NEAR(b, 20.0, 1e-9);
    }
    EXPECT_NEAR(h.pt_.pan.pos, 30.0, 1e-9);  // the held axis
    EXPECT_GE(h.ctl_.stats().sweeps_done, 2u);
    EXPECT_EQ(h.ctl_.stats().sweeps_timed_out, 0u);
}

TEST(ScanController, BidirectionalAlternatesWithoutAReturnLeg) {
    Harness h(Swipe(ScanTrigger::kAuto, true, 0.0));
    h.Run(12.0);
    const auto sweeps = h.Sweeps();
    ASSERT_GE(sweeps.size(), 3u);
    for (std::size_t i = 0; i < sweeps.size(); ++i) {
        const bool forward = i % 2 == 0;
        EXPECT_NEAR(sweeps[i].first, forward ? -10.0 : 20.0, 0.21) << i;
        EXPECT_NEAR(sweeps[i].second, forward ? 20.0 : -10.0, 1e-9) << i;
    }
}

TEST(ScanController, CommandModeSweepsOnlyWhenAskedAndIsBusyMeanwhile) {
    Harness h(Swipe(ScanTrigger::kCommand));
    h.Run(2.0);
    EXPECT_EQ(h.ctl_.state(), ControllerState::kIdle);
    EXPECT_EQ(h.pt_.commands, 0);
    const ScanRequestReply r = h.Request();
    ASSERT_TRUE(r.accepted) << r.message;
    EXPECT_DOUBLE_EQ(r.expected_duration_s, 3.0);
    const ScanRequestReply busy = h.Request();
    EXPECT_FALSE(busy.accepted);
    EXPECT_EQ(busy.code, "busy");
    h.Run(10.0);
    EXPECT_EQ(h.ctl_.state(), ControllerState::kIdle);
    ASSERT_EQ(h.Sweeps().size(), 1u);  // one request, one sweep
    EXPECT_EQ(h.ctl_.stats().sweeps_done, 1u);
    EXPECT_EQ(h.ctl_.stats().requests, 2u);
    EXPECT_EQ(h.ctl_.stats().requests_refused, 1u);
}

TEST(ScanController, NoSamplesMeansNothingCommandedAndRequestsRefused) {
    Harness h(Swipe(ScanTrigger::kCommand));
    h.Run(1.0, /*samples=*/false);
    EXPECT_EQ(h.ctl_.state(), ControllerState::kWaitingForPt);
    const ScanRequestReply r = h.Request();
    EXPECT_FALSE(r.accepted);
    EXPECT_EQ(r.code, "unavailable");
    EXPECT_EQ(h.pt_.commands, 0);
}

TEST(ScanController, APtThatNeverMovesTimesOutThenIsRetried) {
    Harness h(Swipe(ScanTrigger::kAuto));
    h.pt_.frozen = true;
    // Travel to (30, −10) at 20 deg/s: 1.5 s expected → timeout 1.5 × 1.5 + 3 = 5.25 s; then a
    // 2 s backoff.
    h.Run(5.0);
    EXPECT_EQ(h.ctl_.stats().sweeps_timed_out, 0u);
    h.Run(0.5);
    EXPECT_EQ(h.ctl_.stats().sweeps_timed_out, 1u);
    EXPECT_EQ(h.ctl_.state(), ControllerState::kBackoff);
    EXPECT_NE(h.ctl_.stats().last_problem.find("timed out"), std::string::npos);
    h.pt_.frozen = false;
    h.Run(2.5);
    EXPECT_EQ(h.ctl_.stats().sweeps_started, 2u);  // retried after the backoff
    h.Run(6.0);
    EXPECT_GE(h.ctl_.stats().sweeps_done, 1u);
}

TEST(ScanController, SweepEndsTheMapRefusesAreStartupErrors) {
    ScanSection s = Swipe(ScanTrigger::kAuto);
    s.to_deg = 75.0;  // the default map limits tilt to [−60, 60]
    try {
        ScanController c(pt::DefaultRegisterMapConfig(), s, pt::CommanderConfig{}, 200 * kMs);
        FAIL() << "accepted a sweep end beyond the tilt limit";
    } catch (const std::invalid_argument& e) {
        EXPECT_NE(std::string(e.what()).find("scan.to_deg"), std::string::npos) << e.what();
    }
    pt::RegisterMapConfig no_targets = pt::DefaultRegisterMapConfig();
    no_targets.signals[static_cast<std::size_t>(pt::Signal::kTiltTarget)].enabled = false;
    EXPECT_THROW(ScanController(no_targets, Swipe(ScanTrigger::kAuto), pt::CommanderConfig{}, 1),
                 std::invalid_argument);
}

// Stop and park: the sweep is abandoned at once, the PT goes to the park pose, and nothing moves
// it again (no automatic sweep, no requested one) until Resume.
TEST(ScanController, StopAbandonsTheSweepParksAndLatchesUntilResume) {
    ScanSection scan = Swipe(ScanTrigger::kAuto);
    scan.has_park = true;
    scan.park_pan_deg = 0.0;
    scan.park_tilt_deg = 5.0;
    Harness h(scan);
    // Into the first sweep: travel to (30, -10) takes 1.5 s, then tilt moves at 10 deg/s.
    h.Run(2.5);
    ASSERT_EQ(h.ctl_.state(), ControllerState::kSweeping);
    const double tilt_at_stop = h.pt_.tilt.pos;
    ASSERT_GT(tilt_at_stop, -10.0);
    ASSERT_LT(tilt_at_stop, 20.0);
    const ScanRequestReply r = h.Stop();
    EXPECT_TRUE(r.accepted);
    EXPECT_EQ(h.ctl_.state(), ControllerState::kStopped);
    EXPECT_TRUE(h.ctl_.stopped());
    h.Run(8.0);
    EXPECT_NEAR(h.pt_.pan.pos, 0.0, 1e-9);  // parked
    EXPECT_NEAR(h.pt_.tilt.pos, 5.0, 1e-9);
    EXPECT_EQ(h.ctl_.state(), ControllerState::kStopped);
    // The sweep cut short is the only one, and it never reached its end.
    ASSERT_EQ(h.Sweeps().size(), 1u);
    EXPECT_NEAR(h.Sweeps()[0].second, tilt_at_stop, 0.21) << "the sweep ran on after the stop";
    EXPECT_EQ(h.ctl_.stats().sweeps_aborted, 1u);
    EXPECT_EQ(h.ctl_.stats().sweeps_done, 0u);
    const ScanRequestReply refused = h.Request();
    EXPECT_FALSE(refused.accepted);
    EXPECT_EQ(refused.code, "stopped");
    h.ctl_.Resume(h.t_);
    h.Run(8.0);
    EXPECT_FALSE(h.ctl_.stopped());
    // (The travel from the park pose to the start can look like a sweep here: 10 deg/s too.)
    ASSERT_GE(h.Sweeps().size(), 2u);
    EXPECT_NEAR(h.Sweeps().back().first, -10.0, 0.21);  // from the first end again
    EXPECT_NEAR(h.Sweeps().back().second, 20.0, 1e-9);
}

TEST(ScanController, WithoutAParkPoseStopGoesToTheSweepStart) {
    Harness h(Swipe(ScanTrigger::kAuto));
    h.Run(2.5);
    (void)h.Stop();
    h.Run(6.0);
    EXPECT_NEAR(h.pt_.pan.pos, 30.0, 1e-9);
    EXPECT_NEAR(h.pt_.tilt.pos, -10.0, 1e-9);
    // Acknowledge clears the stop as Resume does, but keeps an inhibit.
    h.ctl_.Inhibit(true);
    h.ctl_.Acknowledge(h.t_);
    EXPECT_FALSE(h.ctl_.stopped());
    EXPECT_TRUE(h.ctl_.inhibited());
    const std::size_t before = h.Sweeps().size();
    h.Run(6.0);
    EXPECT_EQ(h.Sweeps().size(), before);
}

// Inhibit: the running sweep finishes, no automatic one follows; a requested one still runs.
TEST(ScanController, InhibitStopsAutomaticSweepsButNotRequestedOnes) {
    Harness h(Swipe(ScanTrigger::kAuto));
    h.Run(2.5);
    ASSERT_EQ(h.ctl_.state(), ControllerState::kSweeping);
    h.ctl_.Inhibit(true);
    h.Run(10.0);
    EXPECT_EQ(h.Sweeps().size(), 1u);  // the one that was running
    EXPECT_EQ(h.ctl_.state(), ControllerState::kIdle);
    const ScanRequestReply r = h.Request();
    ASSERT_TRUE(r.accepted) << r.message;
    h.Run(10.0);
    EXPECT_EQ(h.Sweeps().size(), 2u);
    h.ctl_.Inhibit(false);
    h.Run(10.0);
    EXPECT_GE(h.Sweeps().size(), 4u);
}

// The park pose is checked at start-up like the sweep's ends.
TEST(ScanController, AParkPoseThePtRefusesIsAStartupError) {
    ScanSection scan = Swipe(ScanTrigger::kAuto);
    scan.has_park = true;
    scan.park_tilt_deg = 170.0;
    try {
        ScanController c(pt::DefaultRegisterMapConfig(), scan, pt::CommanderConfig{}, 200 * kMs);
        FAIL() << "accepted";
    } catch (const std::invalid_argument& e) {
        EXPECT_NE(std::string(e.what()).find("scan.park_deg"), std::string::npos) << e.what();
    }
}

}  // namespace
}  // namespace hatch::daemon
