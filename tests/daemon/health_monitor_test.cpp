// The health monitor's warnings, from status structs filled by hand and times passed in: what
// each increase logs, what the rate limit holds back, and what is said only once.
#include "health_monitor.hpp"

#include "hatch/m8/codec.hpp"
#include "record.hpp"
#include "scan_engine.hpp"

#include <gtest/gtest.h>
#include <spdlog/sinks/ostream_sink.h>
#include <spdlog/spdlog.h>

#include <memory>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

namespace hatch::daemon {
namespace {

constexpr int64_t kS = 1'000'000'000;
constexpr double kIntervalS = 10.0;
// Any start: the limiter must not treat the first line of a key as following one at time 0.
constexpr int64_t kT0 = 1'700'000'000 * kS;

// Every line the code under test logs, as "<level> <text>", on a default logger of the test's
// own; the one before is put back after, so other tests' logging is untouched.
class LogCapture {
  public:
    LogCapture()
        : previous_(spdlog::default_logger()),
          sink_(std::make_shared<spdlog::sinks::ostream_sink_mt>(out_)) {
        sink_->set_pattern("%l %v");
        auto logger = std::make_shared<spdlog::logger>("health_monitor_test", sink_);
        logger->set_level(spdlog::level::trace);
        spdlog::set_default_logger(logger);
    }
    ~LogCapture() { spdlog::set_default_logger(previous_); }
    LogCapture(const LogCapture&) = delete;
    LogCapture& operator=(const LogCapture&) = delete;

    /// The lines logged since the previous call.
    std::vector<std::string> Take() {
        std::vector<std::string> lines;
        std::istringstream in(out_.str());
        for (std::string line; std::getline(in, line);) {
            lines.push_back(line);
        }
        out_.str("");
        return lines;
    }

  private:
    std::shared_ptr<spdlog::logger> previous_;
    std::ostringstream out_;
    std::shared_ptr<spdlog::sinks::ostream_sink_mt> sink_;
};

using Lines = std::vector<std::string>;

// The four sources, all quiet: the PT link in the state a monitor starts from (disconnected).
struct Sources {
    ScanEngineStatus engine;
    std::optional<M8TcpHealth> m8_tcp;
    pt::PollerStats pt;
    std::optional<RecorderStats> recorder;

    bool CheckWith(HealthMonitor& monitor, int64_t now_ns) const {
        return monitor.Check(now_ns, engine, m8_tcp, pt, recorder ? &*recorder : nullptr);
    }
};

TEST(HealthMonitor, QuietSourcesLogNothing) {
    LogCapture log;
    HealthMonitor monitor(kIntervalS);
    Sources s;
    s.m8_tcp = M8TcpHealth{{}, "127.0.0.1", 4141};
    s.recorder = RecorderStats{};
    EXPECT_FALSE(s.CheckWith(monitor, kT0));
    EXPECT_FALSE(s.CheckWith(monitor, kT0 + 60 * kS));
    EXPECT_EQ(log.Take(), Lines{});
}

TEST(HealthMonitor, WarnsOnAnIncreaseAndNotWhenCountersStayEqual) {
    LogCapture log;
    HealthMonitor monitor(kIntervalS);
    Sources s;
    s.pt.timeouts = 3;
    EXPECT_FALSE(s.CheckWith(monitor, kT0));
    EXPECT_EQ(log.Take(), Lines{"warning pt: 3 timeouts (total 3)"});
    // Long past the rate limit: counters that stay where they were say nothing.
    (void)s.CheckWith(monitor, kT0 + 60 * kS);
    (void)s.CheckWith(monitor, kT0 + 120 * kS);
    EXPECT_EQ(log.Take(), Lines{});
}

TEST(HealthMonitor, EachWarningSaysTheIncreaseSinceTheLastCheckAndTheTotal) {
    LogCapture log;
    HealthMonitor monitor(kIntervalS);
    Sources s;
    s.engine.firings_dropped_pt = {{"no_sample", 2}, {"stale", 3}};
    s.engine.firings_dropped_overflow = 4;
    s.engine.decode_rejects.Add(m8::Reject::kBadSignature, 2);
    s.engine.decode_rejects.Add(m8::Reject::kGarbage, 100);  // bytes, not packets: not counted
    s.engine.loss.gaps = 1;
    s.engine.loss.missing_packets = 7;
    s.m8_tcp = M8TcpHealth{{}, "127.0.0.1", 4141};
    s.m8_tcp->status.connect_failures = 3;
    s.m8_tcp->status.last_error = 111;
    s.pt.timeouts = 2;
    s.pt.exceptions[4] = 1;
    s.pt.exceptions[0] = 2;
    (void)s.CheckWith(monitor, kT0);
    EXPECT_EQ(log.Take(),
              (Lines{
                  "warning scan: 5 firings dropped without a PT angle (total 5)",
                  "warning scan: 4 packets dropped waiting for PT samples (the PT link is late or "
                  "dead)",
                  "warning m8: 2 packets rejected by the decoder (total 2): "
                  "{\"bad_signature\":2,\"garbage_bytes\":100}",
                  "warning m8: packet loss: 1 gap(s), 7 packets missing in all",
                  "warning m8: cannot connect to 127.0.0.1:4141 (3 attempts failed, errno 111)",
                  "warning pt: 2 timeouts (total 2)",
                  "warning pt: 3 Modbus exception replies (total 3)",
              }));

    // One interval on, each has risen again: the difference is against the previous check.
    s.engine.firings_dropped_pt["stale"] += 6;
    s.engine.firings_dropped_overflow += 1;
    s.engine.decode_rejects.Add(m8::Reject::kTooShort, 1);
    s.engine.loss.gaps += 2;
    s.engine.loss.missing_packets += 5;
    s.m8_tcp->status.connect_failures += 1;
    s.pt.timeouts += 8;
    s.pt.exceptions[11] += 4;
    (void)s.CheckWith(monitor, kT0 + 10 * kS);
    EXPECT_EQ(log.Take(),
              (Lines{
                  "warning scan: 6 firings dropped without a PT angle (total 11)",
                  "warning scan: 1 packets dropped waiting for PT samples (the PT link is late or "
                  "dead)",
                  "warning m8: 1 packets rejected by the decoder (total 3): "
                  "{\"bad_signature\":2,\"garbage_bytes\":100,\"too_short\":1}",
                  "warning m8: packet loss: 2 gap(s), 12 packets missing in all",
                  "warning m8: cannot connect to 127.0.0.1:4141 (4 attempts failed, errno 111)",
                  "warning pt: 8 timeouts (total 10)",
                  "warning pt: 4 Modbus exception replies (total 7)",
              }));
}

TEST(HealthMonitor, TheSameWarningWithinTheIntervalIsHeldBackAndCountedOnTheNextLine) {
    LogCapture log;
    HealthMonitor monitor(kIntervalS);
    Sources s;
    s.pt.timeouts = 1;
    (void)s.CheckWith(monitor, kT0);
    EXPECT_EQ(log.Take(), Lines{"warning pt: 1 timeouts (total 1)"});

    // Two more increases inside the interval: held back, though each is remembered as seen.
    s.pt.timeouts = 2;
    (void)s.CheckWith(monitor, kT0 + 1 * kS);
    s.pt.timeouts = 4;
    (void)s.CheckWith(monitor, kT0 + 10 * kS - 1);
    EXPECT_EQ(log.Take(), Lines{});

    // Another kind is not held back by this one's limit.
    s.pt.exceptions[0] = 1;
    (void)s.CheckWith(monitor, kT0 + 10 * kS - 1);
    EXPECT_EQ(log.Take(), Lines{"warning pt: 1 Modbus exception replies (total 1)"});

    // A full interval after the last line: the increase since the previous check, and the two.
    s.pt.timeouts = 5;
    (void)s.CheckWith(monitor, kT0 + 10 * kS);
    EXPECT_EQ(log.Take(), Lines{"warning pt: 1 timeouts (total 5) (and 2 more like it)"});

    // The count starts again after it is said.
    s.pt.timeouts = 6;
    (void)s.CheckWith(monitor, kT0 + 20 * kS);
    EXPECT_EQ(log.Take(), Lines{"warning pt: 1 timeouts (total 6)"});
}

TEST(HealthMonitor, APtStateChangeIsReportedOnce) {
    LogCapture log;
    HealthMonitor monitor(kIntervalS);
    Sources s;
    s.pt.state = pt::LinkState::kConnected;
    EXPECT_TRUE(s.CheckWith(monitor, kT0));
    EXPECT_EQ(log.Take(), Lines{"info pt: connected"});
    EXPECT_FALSE(s.CheckWith(monitor, kT0 + 60 * kS));
    EXPECT_EQ(log.Take(), Lines{});

    s.pt.state = pt::LinkState::kDisconnected;
    s.pt.last_errno = 104;
    EXPECT_TRUE(s.CheckWith(monitor, kT0 + 61 * kS));
    EXPECT_EQ(log.Take(), Lines{"warning pt: link disconnected (errno 104)"});
    EXPECT_FALSE(s.CheckWith(monitor, kT0 + 62 * kS));
    EXPECT_EQ(log.Take(), Lines{});
}

TEST(HealthMonitor, APtStateChangeIsReportedEvenWhenItsWarningIsHeldBack) {
    LogCapture log;
    HealthMonitor monitor(kIntervalS);
    Sources s;
    s.pt.state = pt::LinkState::kFrozen;
    EXPECT_TRUE(s.CheckWith(monitor, kT0));
    s.pt.state = pt::LinkState::kConnected;
    EXPECT_TRUE(s.CheckWith(monitor, kT0 + 1 * kS));
    // The status line must follow the link even while the log is rate-limited.
    s.pt.state = pt::LinkState::kStale;
    EXPECT_TRUE(s.CheckWith(monitor, kT0 + 2 * kS));
    EXPECT_EQ(log.Take(), (Lines{"warning pt: link frozen (errno 0)", "info pt: connected"}));
    s.pt.state = pt::LinkState::kFrozen;
    EXPECT_TRUE(s.CheckWith(monitor, kT0 + 10 * kS));
    EXPECT_EQ(log.Take(), Lines{"warning pt: link frozen (errno 0) (and 1 more like it)"});
}

TEST(HealthMonitor, ARecorderFailureIsLoggedOnce) {
    LogCapture log;
    HealthMonitor monitor(kIntervalS);
    Sources s;
    s.recorder = RecorderStats{};
    (void)s.CheckWith(monitor, kT0);
    EXPECT_EQ(log.Take(), Lines{});

    s.recorder->failed = true;
    s.recorder->error = "/var/lib/hatchd/run.hcap: No space left on device";
    (void)s.CheckWith(monitor, kT0 + 1 * kS);
    EXPECT_EQ(log.Take(), Lines{"error record: /var/lib/hatchd/run.hcap: No space left on device; "
                                "recording stopped, the daemon runs on"});
    // Still failed, long after: never again.
    (void)s.CheckWith(monitor, kT0 + 2 * kS);
    (void)s.CheckWith(monitor, kT0 + 3'600 * kS);
    EXPECT_EQ(log.Take(), Lines{});
}

TEST(WarnLimiter, InfoLinesAreLimitedLikeWarnings) {
    LogCapture log;
    WarnLimiter limiter(kIntervalS);
    limiter.Info("m8.connected", kT0, "m8: connected to {}:{}", "127.0.0.1", 4141);
    limiter.Info("m8.connected", kT0 + 1 * kS, "m8: connected to {}:{}", "127.0.0.1", 4141);
    limiter.Warn("m8.link", kT0 + 1 * kS, "m8: connection to {}:{} lost; reconnecting", "127.0.0.1",
                 4141);
    limiter.Info("m8.connected", kT0 + 11 * kS, "m8: connected to {}:{}", "127.0.0.1", 4141);
    EXPECT_EQ(log.Take(), (Lines{
                              "info m8: connected to 127.0.0.1:4141",
                              "warning m8: connection to 127.0.0.1:4141 lost; reconnecting",
                              "info m8: connected to 127.0.0.1:4141 (and 1 more like it)",
                          }));
}

TEST(WarnLimiter, AZeroIntervalLetsEveryLineThrough) {
    LogCapture log;
    WarnLimiter limiter(0.0);
    limiter.Warn("k", kT0, "once");
    limiter.Warn("k", kT0, "twice");
    EXPECT_EQ(log.Take(), (Lines{"warning once", "warning twice"}));
}

}  // namespace
}  // namespace hatch::daemon
