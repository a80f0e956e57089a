// Poller against Modbus peers: the project's simulator (TCP and RTU over a socat pty pair) and
// pymodbus 3.0.0 (TCP and RTU), sweeping at 8 deg/s; faults: late replies, exceptions, a killed
// and restarted server, dropped connections, frozen values, impossible jumps.
//
// Accuracy budget (stated, drivers/pt/README.md "Accuracy budget (what the tests assert)"): a
// sample's value was taken by the server at some instant inside its request/response window, so
// against the truth at the midpoint it is off by at most |ω|·(RTT/2) plus the 0.01 deg register
// resolution (±0.005 deg rounding). Between two samples the linear interpolation adds the chord
// error a·h²/8 (≤ 0.003 deg at 60 deg/s², 20 ms). We allow |ω|·(uncertainty + 0.5 ms) + 0.006 deg
// per sample and + 0.004 deg between samples.
#include "hatch/pt/poller.hpp"

#include "../core/enum_table_check.hpp"

#include <gtest/gtest.h>
#include <netinet/in.h>
#include <sys/socket.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <functional>
#include <limits>
#include <memory>
#include <numbers>
#include <string>

#include "child_process.hpp"
#include "hatch/pt/angle_track.hpp"
#include "hatch/pt/bounded_queue.hpp"
#include "hatch/pt/commander.hpp"
#include "hatch/pt/pt_sim.hpp"

namespace hatch::pt {
namespace {

using std::chrono::milliseconds;
using testing::ChildProcess;
using testing::PtyPair;

constexpr double kRadToDeg = 180.0 / std::numbers::pi;
constexpr std::int64_t kMs = 1'000'000;

double WrapDiffDeg(double a, double b) {
    return std::remainder(a - b, 360.0);
}

/// Collects samples from the poller thread; waits on its condition variable.
class Collector {
  public:
    SampleCallback Callback() {
        return [this](const PtSample& s, const PtReading&) { queue_.TryPush(s); };
    }
    /// Up to `n` samples, waiting at most `timeout` in all.
    std::vector<PtSample> Take(std::size_t n, milliseconds timeout) {
        std::vector<PtSample> out;
        const auto end = std::chrono::steady_clock::now() + timeout;
        while (out.size() < n) {
            const auto left = end - std::chrono::steady_clock::now();
            if (left <= std::chrono::steady_clock::duration::zero())
                break;
            if (auto s = queue_.WaitPop(left))
                out.push_back(*s);
        }
        return out;
    }
    /// Waits for `pred`, re-checking whenever a sample arrives (or every 10 ms without one).
    bool Until(const std::function<bool()>& pred, milliseconds timeout) {
        const auto end = std::chrono::steady_clock::now() + timeout;
        while (!pred()) {
            if (std::chrono::steady_clock::now() > end)
                return false;
            if (auto s = queue_.WaitPop(milliseconds(10)))
                last_ = *s;
        }
        return true;
    }
    std::optional<PtSample> WaitOne(milliseconds timeout) { return queue_.WaitPop(timeout); }

  private:
    BoundedQueue<PtSample> queue_{100000};
    PtSample last_;
};

PollerConfig TcpConfig(int port) {
    PollerConfig c;
    c.link = LinkKind::kTcp;
    c.tcp.port = port;
    return c;
}

/// RTU at 19200 8N1. `wire_time_emulated`: the peer delays its replies by the wire time (a pty
/// has none), so the too-fast-reply guard can stay on.
PollerConfig RtuConfig(const std::string& device, bool wire_time_emulated = false) {
    PollerConfig c;
    c.link = LinkKind::kRtu;
    c.rtu.device = device;
    c.rtu.baud = 19200;
    if (!wire_time_emulated)
        c.rtu_min_rtt_fraction = 0.0;
    return c;
}

/// Every sample against the truth at its own stamp: a stale value with a fresh stamp would be
/// off by a whole poll (8 deg/s × 20 ms = 0.16 deg), far outside the budget.
void ExpectSamplesMatch(const std::vector<PtSample>& samples,
                        const std::function<double(std::int64_t)>& pan_deg,
                        const std::function<double(std::int64_t)>& tilt_deg,
                        double max_rate_deg_s) {
    for (const PtSample& s : samples) {
        const double budget =
            max_rate_deg_s * (static_cast<double>(s.uncertainty_ns) * 1e-9 + 5e-4) + 0.006;
        EXPECT_NEAR(WrapDiffDeg(s.pan_rad * kRadToDeg, pan_deg(s.t_ns)), 0.0, budget)
            << "t=" << s.t_ns << " unc=" << s.uncertainty_ns;
        EXPECT_NEAR(s.tilt_rad * kRadToDeg, tilt_deg(s.t_ns), budget) << "t=" << s.t_ns;
    }
}

/// The track between samples (midpoints) against the truth.
void ExpectTrackMatches(const std::vector<PtSample>& samples,
                        const std::function<double(std::int64_t)>& pan_deg,
                        const std::function<double(std::int64_t)>& tilt_deg,
                        double max_rate_deg_s,
                        const std::function<bool(std::int64_t)>& skip = {}) {
    AngleTrack track;
    std::int64_t max_unc = 0;
    for (const PtSample& s : samples) {
        ASSERT_EQ(track.Insert(s), InsertStatus::kAccepted);
        max_unc = std::max(max_unc, s.uncertainty_ns);
    }
    const double budget =
        max_rate_deg_s * (static_cast<double>(max_unc) * 1e-9 + 5e-4) + 0.006 + 0.004;
    int checked = 0;
    for (std::size_t i = 1; i < samples.size(); ++i) {
        const std::int64_t t = (samples[i - 1].t_ns + samples[i].t_ns) / 2;
        if (skip && skip(t))
            continue;
        const AngleQuery q = track.Query(t, std::numeric_limits<std::int64_t>::max());
        if (samples[i].t_ns - samples[i - 1].t_ns > track.config().max_gap_ns) {
            // Timeouts in a row left a hole: the track must refuse, not guess.
            EXPECT_EQ(q.reason, NeverReason::kGap);
            continue;
        }
        ASSERT_EQ(q.status, QueryStatus::kOk);
        EXPECT_NEAR(WrapDiffDeg(q.pan_rad * kRadToDeg, pan_deg(t)), 0.0, budget);
        EXPECT_NEAR(q.tilt_rad * kRadToDeg, tilt_deg(t), budget);
        ++checked;
    }
    EXPECT_GT(checked, static_cast<int>(samples.size()) / 2);
}

int UnusedTcpPort() {
    const int fd = socket(AF_INET, SOCK_STREAM, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    socklen_t len = sizeof a;
    bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a);
    getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len);
    close(fd);
    return ntohs(a.sin_port);
}

// ------------------------------------------------------------------ simulator over TCP

class SimTcp : public ::testing::Test {
  protected:
    void SetUp() override {
        PtSimConfig sc;
        sc.pan0_deg = 350.0;
        sc.tilt0_deg = -10.0;
        sim_ = std::make_unique<PtSimServer>(sc);
        sim_->Start();
        // Sweep both axes at 8 deg/s; pan crosses 360 → 0 on the way.
        sim_->Command(370.0, 30.0, 8.0, 8.0);
    }
    std::function<double(std::int64_t)> Pan() {
        return [this](std::int64_t t) { return sim_->PanAt(t).pos; };
    }
    std::function<double(std::int64_t)> Tilt() {
        return [this](std::int64_t t) { return sim_->TiltAt(t).pos; };
    }
    /// A poller on the simulator with the default map (the port is filled in).
    Poller& StartPoller(PollerConfig pc) {
        pc.tcp.port = sim_->port();
        poller_ =
            std::make_unique<Poller>(RegisterMap(DefaultRegisterMapConfig()), pc, col_.Callback());
        poller_->Start();
        return *poller_;
    }
    std::unique_ptr<PtSimServer> sim_;
    Collector col_;  // outlives the poller that calls into it
    std::unique_ptr<Poller> poller_;
};

TEST_F(SimTcp, SweepMatchesTruthAt50Hz) {
    Poller& poller = StartPoller(PollerConfig{});
    const auto samples = col_.Take(100, milliseconds(5000));
    ASSERT_EQ(samples.size(), 100u);
    ExpectSamplesMatch(samples, Pan(), Tilt(), 8.0);
    ExpectTrackMatches(samples, Pan(), Tilt(), 8.0);
    // Absolute-time pacing: the median interval is the period; polls never come before their
    // slot and catch up one slot at most, so 100 samples span at least 98 periods.
    std::vector<std::int64_t> dt;
    for (std::size_t i = 1; i < samples.size(); ++i)
        dt.push_back(samples[i].t_ns - samples[i - 1].t_ns);
    std::sort(dt.begin(), dt.end());
    EXPECT_NEAR(static_cast<double>(dt[dt.size() / 2]), 20e6, 0.5e6);
    EXPECT_GT(static_cast<double>(samples.back().t_ns - samples.front().t_ns), 98 * 20e6 - 1e6);
    EXPECT_NE(samples.back().flags & kFlagMoving, 0u);
    const PollerStats st = poller.Stats();
    EXPECT_EQ(st.state, LinkState::kConnected);
    EXPECT_GT(st.rtt_p50_ns, 0);
    poller.Stop();
    EXPECT_EQ(poller.Stats().state, LinkState::kDisconnected);
}

TEST_F(SimTcp, LateReplyNeverYieldsStaleDataWithFreshStamp) {
    PollerConfig pc;
    pc.response_timeout_ns = 50 * kMs;
    Poller& poller = StartPoller(pc);
    ASSERT_EQ(col_.Take(5, milliseconds(3000)).size(), 5u);
    sim_->InjectLateReplies(2, 80 * kMs);  // arrive 30 ms after the client gave up
    const auto samples = col_.Take(60, milliseconds(5000));
    ASSERT_EQ(samples.size(), 60u);
    ExpectSamplesMatch(samples, Pan(), Tilt(), 8.0);
    const PollerStats st = poller.Stats();
    EXPECT_GE(st.timeouts, 2u);
    EXPECT_GE(st.late_replies_dropped, 1u);  // they came within the quiet window: flushed
    EXPECT_EQ(sim_->Stats().late_replies, 2u);
}

TEST_F(SimTcp, ExceptionsAreCountedByCode) {
    Poller& poller = StartPoller(PollerConfig{});
    ASSERT_EQ(col_.Take(3, milliseconds(3000)).size(), 3u);
    sim_->InjectExceptions(3, 2);  // illegal data address
    ASSERT_TRUE(col_.Until([&] { return poller.Stats().exceptions[2] == 3; }, milliseconds(3000)));
    ASSERT_EQ(col_.Take(3, milliseconds(3000)).size(), 3u);  // and polling goes on
    const PollerStats st = poller.Stats();
    EXPECT_EQ(st.exceptions[2], 3u);
    EXPECT_EQ(st.reconnects(), 0u);
    EXPECT_EQ(st.state, LinkState::kConnected);
}

TEST_F(SimTcp, AnsweringWithoutDataIsStale) {
    PollerConfig pc;
    pc.stale_after_ns = 100 * kMs;
    Poller& poller = StartPoller(pc);
    ASSERT_EQ(col_.Take(3, milliseconds(3000)).size(), 3u);
    EXPECT_EQ(poller.Stats().state, LinkState::kConnected);
    sim_->InjectExceptions(1000, 4);  // server device failure, on every request
    ASSERT_TRUE(
        col_.Until([&] { return poller.Stats().state == LinkState::kStale; }, milliseconds(3000)));
    EXPECT_EQ(poller.Stats().reconnects(), 0u);  // the link itself is fine
    EXPECT_GT(poller.Stats().exceptions[4], 0u);
    sim_->InjectExceptions(0, 0);
    ASSERT_TRUE(col_.Until([&] { return poller.Stats().state == LinkState::kConnected; },
                           milliseconds(3000)));
}

TEST_F(SimTcp, DroppedConnectionIsReconnected) {
    Poller& poller = StartPoller(PollerConfig{});
    ASSERT_EQ(col_.Take(3, milliseconds(3000)).size(), 3u);
    sim_->DropConnection();
    ASSERT_TRUE(col_.Until([&] { return poller.Stats().reconnects() >= 1; }, milliseconds(3000)));
    const auto after = col_.Take(10, milliseconds(3000));
    ASSERT_EQ(after.size(), 10u);
    ExpectSamplesMatch(after, Pan(), Tilt(), 8.0);
    EXPECT_GE(poller.Stats().link_errors, 1u);
}

TEST_F(SimTcp, FrozenValuesAreFlaggedAndKeptOutOfTheTrack) {
    PollerConfig pc;
    pc.frozen_polls = 5;
    Poller& poller = StartPoller(pc);
    ASSERT_EQ(col_.Take(3, milliseconds(3000)).size(), 3u);
    sim_->SetFrozen(true);
    ASSERT_TRUE(
        col_.Until([&] { return poller.Stats().state == LinkState::kFrozen; }, milliseconds(3000)));
    const auto s = col_.WaitOne(milliseconds(1000));
    ASSERT_TRUE(s.has_value());
    EXPECT_NE(s->flags & kFlagFrozen, 0u);
    AngleTrack track;
    EXPECT_EQ(track.Insert(*s), InsertStatus::kFrozen);
    sim_->SetFrozen(false);
    ASSERT_TRUE(col_.Until([&] { return poller.Stats().state == LinkState::kConnected; },
                           milliseconds(3000)));
}

TEST_F(SimTcp, ImpossibleJumpIsRejectedByTheTrack) {
    StartPoller(PollerConfig{});
    AngleTrack track;
    for (const PtSample& s : col_.Take(5, milliseconds(3000))) {
        ASSERT_EQ(track.Insert(s), InsertStatus::kAccepted);
    }
    sim_->InjectWrongValues(1, 30.0);
    const auto samples = col_.Take(20, milliseconds(3000));
    ASSERT_EQ(samples.size(), 20u);
    int too_fast = 0;
    for (const PtSample& s : samples) {
        if (track.Insert(s) == InsertStatus::kTooFast)
            ++too_fast;
    }
    EXPECT_EQ(too_fast, 1);
    EXPECT_EQ(sim_->Stats().wrong_values, 1u);
}

TEST_F(SimTcp, RepeatedTimeoutsCloseAndReconnect) {
    PollerConfig pc;
    pc.response_timeout_ns = 30 * kMs;
    pc.max_consecutive_timeouts = 3;
    Poller& poller = StartPoller(pc);
    ASSERT_EQ(col_.Take(3, milliseconds(3000)).size(), 3u);
    sim_->SetReplyDelay(100 * kMs);
    ASSERT_TRUE(col_.Until([&] { return poller.Stats().timeouts >= 3; }, milliseconds(3000)));
    sim_->SetReplyDelay(0);
    ASSERT_TRUE(col_.Until([&] { return poller.Stats().reconnects() >= 1; }, milliseconds(3000)));
    const auto after = col_.Take(10, milliseconds(3000));
    ASSERT_EQ(after.size(), 10u);
    ExpectSamplesMatch(after, Pan(), Tilt(), 8.0);
}

TEST_F(SimTcp, StopIsPromptDuringABlockedRead) {
    Poller& poller = StartPoller(PollerConfig{});
    ASSERT_EQ(col_.Take(2, milliseconds(3000)).size(), 2u);
    sim_->SetReplyDelay(5'000 * kMs);
    ASSERT_TRUE(col_.Until([&] { return poller.Stats().timeouts >= 1; }, milliseconds(3000)));
    const auto t0 = std::chrono::steady_clock::now();
    poller.Stop();
    EXPECT_LT(std::chrono::steady_clock::now() - t0, milliseconds(300));
}

TEST_F(SimTcp, CommanderSweepIsDone) {
    sim_->Command(10.0, 0.0, 20.0, 20.0);
    const RegisterMap map(DefaultRegisterMapConfig());
    Poller poller(map, TcpConfig(sim_->port()), col_.Callback());
    Commander cmd(map);
    poller.Start();
    ASSERT_EQ(col_.Take(2, milliseconds(3000)).size(), 2u);
    CommandOutcome first = cmd.StartSweep({20.0, -5.0}, {20.0, 5.0}, 8.0, MonotonicNowNs());
    ASSERT_TRUE(first.accepted) << first.reason;
    ASSERT_EQ(first.command.writes.size(), 1u);  // targets and speeds: one FC16
    ASSERT_TRUE(poller.Submit(first.command));
    std::vector<PtSample> sweep;
    const auto end = std::chrono::steady_clock::now() + milliseconds(15000);
    while (cmd.busy() && std::chrono::steady_clock::now() < end) {
        const auto s = col_.WaitOne(milliseconds(100));
        cmd.Tick(MonotonicNowNs());
        if (!s)
            continue;
        if (cmd.phase() == CommandPhase::kSweeping)
            sweep.push_back(*s);
        if (auto next = cmd.OnSample(*s))
            poller.Submit(*next);
    }
    ASSERT_EQ(cmd.phase(), CommandPhase::kDone);
    ASSERT_GT(sweep.size(), 40u);
    EXPECT_NEAR(sweep.back().tilt_rad * kRadToDeg, 5.0, 0.1);
    EXPECT_NEAR(sweep.back().pan_rad * kRadToDeg, 20.0, 0.1);
    // The sweep leg ran at the commanded 8 deg/s (middle part, past the ramp).
    const PtSample& a = sweep[sweep.size() / 4];
    const PtSample& b = sweep[sweep.size() / 2];
    const double rate =
        (b.tilt_rad - a.tilt_rad) * kRadToDeg / (static_cast<double>(b.t_ns - a.t_ns) * 1e-9);
    EXPECT_NEAR(rate, 8.0, 0.1);
    EXPECT_GE(poller.Stats().writes_ok, 2u);
}

TEST_F(SimTcp, SlowRoundTripsAreFlagged) {
    Poller& poller = StartPoller(PollerConfig{});
    // The baseline: the running median is refreshed every 32 polls, so the 30 samples after
    // the first refresh are judged. A loaded machine's loopback is slow now and then, and such a
    // reply is rightly flagged; so what is checked is that every flagged reply was slow: over
    // the 2 ms floor and well over the typical round trip (twice the median of these samples,
    // against the poller's factor of 3 over its own window's median).
    const std::vector<PtSample> before = col_.Take(64, milliseconds(6000));
    ASSERT_EQ(before.size(), 64u);
    std::vector<std::int64_t> rtts;
    for (const PtSample& s : before) {
        rtts.push_back(2 * s.uncertainty_ns);  // the sample's uncertainty is half its round trip
    }
    std::nth_element(rtts.begin(), rtts.begin() + 32, rtts.end());
    const std::int64_t median = rtts[32];
    for (std::size_t i = before.size() - 30; i < before.size(); ++i) {
        if ((before[i].flags & kFlagSlowRtt) != 0) {
            EXPECT_GE(2 * before[i].uncertainty_ns, PollerConfig{}.slow_rtt_floor_ns);
            EXPECT_GT(2 * before[i].uncertainty_ns, 2 * median);
        }
    }
    sim_->SetReplyDelay(15 * kMs);  // loopback median is ~0.1 ms: 15 ms is > 3× and > 2 ms
    const auto slow = col_.Take(3, milliseconds(3000));
    ASSERT_EQ(slow.size(), 3u);
    for (const PtSample& s : slow) {
        EXPECT_NE(s.flags & kFlagSlowRtt, 0u);
        EXPECT_GE(s.uncertainty_ns, 7 * kMs);  // half the round trip
    }
    EXPECT_GE(poller.Stats().slow_rtt, 3u);
}

/// A map unlike the default: float32 CDAB positions in input registers, status bits on
/// discrete inputs (a second read), a heartbeat register.
RegisterMapConfig UnusualMap() {
    RegisterMapConfig c = DefaultRegisterMapConfig();
    for (Signal s : {Signal::kPanPos, Signal::kTiltPos}) {
        c[s].table = Table::kInput;
        c[s].type = ValueType::kFloat32;
        c[s].word_order = Order::kLittle;
        c[s].scale = 1.0;
    }
    c[Signal::kPanPos].address = 100;
    c[Signal::kTiltPos].address = 102;
    c[Signal::kMoving].table = Table::kDiscrete;
    c[Signal::kMoving].address = 3;
    c[Signal::kInPosition].enabled = false;
    c[Signal::kFault].enabled = false;
    c[Signal::kHeartbeat].enabled = true;
    c[Signal::kHeartbeat].table = Table::kInput;
    c[Signal::kHeartbeat].address = 104;
    c[Signal::kHeartbeat].type = ValueType::kUint16;
    return c;
}

TEST(PollerMaps, UnusualMapTwoReadsAndHeartbeatFreeze) {
    PtSimConfig sc;
    sc.map = UnusualMap();
    sc.pan0_deg = 10.0;
    sc.tilt0_deg = 5.0;
    PtSimServer sim(sc);
    sim.Start();
    sim.Command(30.0, 5.0, 8.0, 8.0);
    const RegisterMap map(UnusualMap());
    ASSERT_EQ(map.read_plan().size(), 2u);  // input 100..104, discrete 3
    Collector col;
    PollerConfig pc = TcpConfig(sim.port());
    pc.frozen_polls = 5;
    Poller poller(map, pc, col.Callback());
    poller.Start();
    const auto samples = col.Take(30, milliseconds(3000));
    ASSERT_EQ(samples.size(), 30u);
    auto pan = [&](std::int64_t t) { return sim.PanAt(t).pos; };
    auto tilt = [&](std::int64_t t) { return sim.TiltAt(t).pos; };
    ExpectSamplesMatch(samples, pan, tilt, 8.0);
    EXPECT_NE(samples.back().flags & kFlagMoving, 0u);
    // The heartbeat stops: frozen, whether or not the axes move.
    sim.SetFrozen(true);
    ASSERT_TRUE(
        col.Until([&] { return poller.Stats().state == LinkState::kFrozen; }, milliseconds(3000)));
}

// ------------------------------------------------------------------ link loss, process level

std::string PtSimPath() {
    return std::string(HATCH_BINARY_DIR) + "/tools/pt-sim/pt-sim";
}

int StartPtSim(ChildProcess& p, int port) {
    if (!p.Start({PtSimPath(), "--port", std::to_string(port), "--speed", "8"}))
        return -1;
    const auto line = p.ReadLine(milliseconds(5000));
    if (!line || line->rfind("PORT ", 0) != 0)
        return -1;
    return std::stoi(line->substr(5));
}

TEST(PollerLink, KilledAndRestartedServerIsReconnectedWithin1s) {
    ChildProcess server;
    const int port = StartPtSim(server, 0);
    ASSERT_GT(port, 0);
    Collector col;
    Poller poller(RegisterMap(DefaultRegisterMapConfig()), TcpConfig(port), col.Callback());
    poller.Start();
    ASSERT_EQ(col.Take(5, milliseconds(3000)).size(), 5u);
    server.Kill(SIGKILL);
    ASSERT_TRUE(col.Until([&] { return poller.Stats().state == LinkState::kDisconnected; },
                          milliseconds(3000)));
    ASSERT_EQ(StartPtSim(server, port), port);
    const std::int64_t restarted = MonotonicNowNs();
    std::optional<PtSample> s;
    while ((s = col.WaitOne(milliseconds(3000))) && s->t_ns < restarted) {
    }
    ASSERT_TRUE(s.has_value());
    EXPECT_LT(s->t_ns - restarted, 1'000 * kMs);
    EXPECT_EQ(poller.Stats().reconnects(), 1u);
}

TEST(PollerLink, StopIsPromptWhileReconnecting) {
    Collector col;
    PollerConfig pc = TcpConfig(UnusedTcpPort());
    Poller poller(RegisterMap(DefaultRegisterMapConfig()), pc, col.Callback());
    poller.Start();
    ASSERT_TRUE(
        col.Until([&] { return poller.Stats().connect_failures >= 3; }, milliseconds(5000)));
    EXPECT_EQ(poller.Stats().state, LinkState::kDisconnected);
    const auto t0 = std::chrono::steady_clock::now();
    poller.Stop();
    EXPECT_LT(std::chrono::steady_clock::now() - t0, milliseconds(200));
}

TEST(PollerConfigErrors, NameTheField) {
    const RegisterMap map(DefaultRegisterMapConfig());
    PollerConfig pc;
    pc.poll_rate_hz = 0.0;
    EXPECT_THROW(Poller(map, pc, {}), std::invalid_argument);
    pc = RtuConfig("/dev/null");
    pc.unit_id = 0;
    try {
        Poller p(map, pc, {});
        FAIL();
    } catch (const std::invalid_argument& e) {
        EXPECT_NE(std::string(e.what()).find("unit_id"), std::string::npos);
    }
    pc = RtuConfig("/dev/null");
    pc.rtu.parity = 'X';
    EXPECT_THROW(Poller(map, pc, {}), std::invalid_argument);
}

// ------------------------------------------------------------------ RTU over a socat pty pair

/// The simulator on one end of a fresh socat pty pair; the poller takes the other end.
std::unique_ptr<PtSimServer> StartRtuSim(const PtyPair& pty, PtSimConfig sc = {}) {
    sc.link = LinkKind::kRtu;
    sc.rtu.device = pty.b();
    auto sim = std::make_unique<PtSimServer>(sc);
    sim->Start();
    return sim;
}

/// The simulator at an emulated 19200 baud (replies delayed by the 12 ms wire time of FC03 × 5
/// registers) on a pty pair, sweeping at 8 deg/s, polled with a 50 ms response timeout.
class RtuLate : public ::testing::Test {
  protected:
    void SetUp() override {
        ASSERT_TRUE(pty_.Start()) << pty_.error();
        PtSimConfig sc;
        sc.pan0_deg = 100.0;
        sc.reply_delay_ns = 12 * kMs;
        sim_ = StartRtuSim(pty_, sc);
        sim_->Command(200.0, 40.0, 8.0, 8.0);
        PollerConfig pc = RtuConfig(pty_.a(), true);
        pc.response_timeout_ns = 50 * kMs;
        poller_ =
            std::make_unique<Poller>(RegisterMap(DefaultRegisterMapConfig()), pc, col_.Callback());
        poller_->Start();
        ASSERT_EQ(col_.Take(5, milliseconds(3000)).size(), 5u);
    }
    std::function<double(std::int64_t)> Pan() {
        return [this](std::int64_t t) { return sim_->PanAt(t).pos; };
    }
    std::function<double(std::int64_t)> Tilt() {
        return [this](std::int64_t t) { return sim_->TiltAt(t).pos; };
    }
    PtyPair pty_;
    std::unique_ptr<PtSimServer> sim_;
    Collector col_;
    std::unique_ptr<Poller> poller_;
};

TEST_F(RtuLate, LateReplyIsFlushedNotReadAsTheNextAnswer) {
    // RTU frames have no transaction id: without the wait-and-flush a late reply would be read
    // as the next poll's answer, one poll stale with a fresh stamp (drivers/pt/README.md "Rules the
    // code keeps"). 60 + 12 ms: after the 50 ms timeout, well before the end of the 50 ms wait (the
    // margin keeps the test honest on a loaded machine; later replies are the next test's case).
    sim_->InjectLateReplies(2, 60 * kMs);
    const auto samples = col_.Take(60, milliseconds(6000));
    ASSERT_EQ(samples.size(), 60u);
    ExpectSamplesMatch(samples, Pan(), Tilt(), 8.0);
    ExpectTrackMatches(samples, Pan(), Tilt(), 8.0);
    EXPECT_GE(poller_->Stats().timeouts, 2u);
    EXPECT_GE(poller_->Stats().late_replies_dropped, 1u);
    // The RTT includes the emulated wire time.
    EXPECT_GE(poller_->Stats().rtt_p50_ns, 12 * kMs);
}

TEST_F(RtuLate, VeryLateReplyCascadeIsBrokenByTheTooFastReplyGuard) {
    // A reply later than timeout + wait lands in the next transaction; from then on every read
    // would get the previous request's reply, already waiting, at once (drivers/pt/README.md "Rules
    // the code keeps"). The guard spots that reply by its impossible round trip, drops it and
    // flushes. Reply 1 comes at ~122 ms: after the 50 ms timeout and 50 ms wait, inside request 2's
    // window; the peer then answers every later request while the poller waits for the next.
    sim_->InjectLateReplies(1, 110 * kMs);
    const auto samples = col_.Take(50, milliseconds(6000));
    ASSERT_EQ(samples.size(), 50u);
    EXPECT_GE(poller_->Stats().stale_replies, 1u);
    // Until the guard trips, a few stale samples get through (their round trips look
    // plausible); after it, every sample matches the truth at its stamp.
    int off = 0;
    for (const PtSample& s : samples) {
        const double err = std::fabs(s.tilt_rad * kRadToDeg - sim_->TiltAt(s.t_ns).pos);
        if (err > 8.0 * (static_cast<double>(s.uncertainty_ns) * 1e-9 + 5e-4) + 0.006)
            ++off;
    }
    EXPECT_LT(off, 10);  // without the guard: all 50
    ExpectSamplesMatch(std::vector<PtSample>(samples.end() - 30, samples.end()), Pan(), Tilt(),
                       8.0);
}

TEST(PollerRtu, HonoursTheSilentIntervalAtFullSpeed) {
    PtyPair pty;
    ASSERT_TRUE(pty.Start()) << pty.error();
    const auto sim = StartRtuSim(pty);
    Collector col;
    PollerConfig pc = RtuConfig(pty.a());  // 19200 8N1: t3.5 = 3.5 × 10 bits / 19200 = 1.82 ms
    pc.poll_rate_hz = 10000.0;
    Poller poller(RegisterMap(DefaultRegisterMapConfig()), pc, col.Callback());
    poller.Start();
    const auto samples = col.Take(100, milliseconds(5000));
    ASSERT_EQ(samples.size(), 100u);
    for (std::size_t i = 1; i < samples.size(); ++i) {
        // Between two midpoints lie at least the silence plus half of each round trip.
        EXPECT_GE(samples[i].t_ns - samples[i - 1].t_ns, 1'822'000) << i;
    }
}

TEST(PollerRtu, Rs485ModeOnAPtyFailsToConnectAndIsCounted) {
    PtyPair pty;
    ASSERT_TRUE(pty.Start()) << pty.error();
    Collector col;
    PollerConfig pc = RtuConfig(pty.a());
    pc.rtu.rs485 =
        true;  // TIOCSRS485 is ENOTTY on a pty (drivers/pt/README.md "Testing without hardware")
    Poller poller(RegisterMap(DefaultRegisterMapConfig()), pc, col.Callback());
    poller.Start();
    ASSERT_TRUE(
        col.Until([&] { return poller.Stats().connect_failures >= 1; }, milliseconds(3000)));
    const PollerStats st = poller.Stats();
    EXPECT_EQ(st.state, LinkState::kDisconnected);
    EXPECT_EQ(st.last_errno, ENOTTY);
    EXPECT_EQ(st.samples, 0u);
}

// ------------------------------------------------------------------ pymodbus 3.0.0 peer

std::string ScriptPath() {
    return std::string(HATCH_TEST_DATA_DIR) + "/../pt/pymodbus_pt_server.py";
}

double Triangle(double s, double start, double amp, double rate) {
    const double period = 4.0 * amp / rate;
    const double u = std::fmod(s + (start + amp) / rate, period);
    return u < period / 2.0 ? -amp + rate * u : amp - rate * (u - period / 2.0);
}

struct PyTruth {
    std::int64_t t0_ns = 0;
    double Pan(std::int64_t t) const {
        return std::fmod(355.0 + 8.0 * static_cast<double>(t - t0_ns) * 1e-9, 360.0);
    }
    double Tilt(std::int64_t t) const {
        return Triangle(static_cast<double>(t - t0_ns) * 1e-9, -10.0, 30.0, 8.0);
    }
    bool NearVertex(std::int64_t t) const { return std::fabs(Tilt(t)) > 29.5; }
};

std::int64_t ParseT0(const std::string& line) {
    const auto k = line.find(" T0 ");
    return k == std::string::npos ? 0 : std::stoll(line.substr(k + 4));
}

/// Polls the pymodbus peer for `n` samples and checks them (and, when `track`, the
/// interpolated track) against the analytic trajectory, away from the tilt vertex.
void RunAgainstPymodbus(const std::vector<std::string>& server_args,
                        const std::string& banner,
                        PollerConfig pc,
                        std::size_t n,
                        bool track) {
    ChildProcess py;
    std::vector<std::string> argv = {"/usr/bin/python3", ScriptPath()};
    argv.insert(argv.end(), server_args.begin(), server_args.end());
    ASSERT_TRUE(py.Start(argv));
    const auto line = py.ReadLine(milliseconds(10000));
    ASSERT_TRUE(line.has_value()) << "pymodbus server did not start";
    ASSERT_EQ(line->rfind(banner, 0), 0u) << *line;
    if (pc.link == LinkKind::kTcp)
        pc.tcp.port = std::stoi(line->substr(banner.size()));
    const PyTruth truth{ParseT0(*line)};
    Collector col;
    Poller poller(RegisterMap(DefaultRegisterMapConfig()), pc, col.Callback());
    poller.Start();
    const auto samples = col.Take(n, milliseconds(8000));
    ASSERT_EQ(samples.size(), n);
    std::vector<PtSample> usable;
    for (const PtSample& s : samples) {
        if (!truth.NearVertex(s.t_ns))
            usable.push_back(s);
    }
    auto pan = [&](std::int64_t t) { return truth.Pan(t); };
    auto tilt = [&](std::int64_t t) { return truth.Tilt(t); };
    ExpectSamplesMatch(usable, pan, tilt, 8.0);
    if (track) {
        ExpectTrackMatches(usable, pan, tilt, 8.0,
                           [&](std::int64_t t) { return truth.NearVertex(t); });
    }
    poller.Stop();
    py.Kill(SIGTERM);
}

TEST(PollerPymodbus, TcpSweepAt8DegPerSecondMatchesAnalyticTrajectory) {
    RunAgainstPymodbus({"--port", "0"}, "PORT ", TcpConfig(0), 100, true);
}

TEST(PollerPymodbus, RtuOverPtyMatchesAnalyticTrajectory) {
    PtyPair pty;
    ASSERT_TRUE(pty.Start()) << pty.error();
    RunAgainstPymodbus({"--serial", pty.b()}, "RTU ", RtuConfig(pty.a()), 50, true);
}

TEST(PollerNames, TablesAreComplete) {
    // By hand: the enumerators of each.
    test::ExpectCompleteTable(kLinkKindNames, 2);
    test::ExpectCompleteTable(kLinkStateNames, 4);
    EXPECT_EQ(LinkStateName(LinkState::kFrozen), "frozen");
}

}  // namespace
}  // namespace hatch::pt
