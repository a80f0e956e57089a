// systemd notify, for real: each test binds an AF_UNIX datagram socket in
// a fresh temp dir, points NOTIFY_SOCKET at it (as systemd does for a Type=notify service) and
// reads what libsystemd's sd_notify actually sent. sd_notify's sendmsg has completed when the
// call returns, so a datagram that was sent is already queued: "nothing was sent" is checked
// with a zero-timeout poll, and by a marker datagram that must be the first one received.
#include "notify.hpp"

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <spawn.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <sys/wait.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <future>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

extern char** environ;

namespace hatch::daemon {
namespace {

using namespace std::chrono_literals;
using Clock = Notifier::Clock;

class NotifyTest : public ::testing::Test {
  protected:
    void SetUp() override {
        std::string pattern = (std::filesystem::temp_directory_path() / "notify_test.XXXXXX");
        ASSERT_NE(mkdtemp(pattern.data()), nullptr) << std::strerror(errno);
        dir_ = pattern;
        socket_path_ = (dir_ / "notify").string();
        sockaddr_un addr{};
        ASSERT_LT(socket_path_.size(), sizeof(addr.sun_path)) << socket_path_;
        fd_ = socket(AF_UNIX, SOCK_DGRAM | SOCK_CLOEXEC, 0);
        ASSERT_GE(fd_, 0) << std::strerror(errno);
        addr.sun_family = AF_UNIX;
        std::memcpy(addr.sun_path, socket_path_.c_str(), socket_path_.size() + 1);
        ASSERT_EQ(bind(fd_, reinterpret_cast<const sockaddr*>(&addr), sizeof(addr)), 0)
            << std::strerror(errno);
        ASSERT_EQ(setenv("NOTIFY_SOCKET", socket_path_.c_str(), 1), 0);
        unsetenv("WATCHDOG_USEC");
        unsetenv("WATCHDOG_PID");
    }

    void TearDown() override {
        unsetenv("NOTIFY_SOCKET");
        unsetenv("WATCHDOG_USEC");
        unsetenv("WATCHDOG_PID");
        if (fd_ >= 0) {
            close(fd_);
        }
        std::error_code ec;
        std::filesystem::remove_all(dir_, ec);
    }

    /// The next datagram, waiting up to `timeout` for it (generous by default: never a sleep).
    std::optional<std::string> Receive(std::chrono::milliseconds timeout = 5000ms) {
        pollfd p{fd_, POLLIN, 0};
        if (poll(&p, 1, static_cast<int>(timeout.count())) != 1) {
            return std::nullopt;
        }
        char buf[4096];
        const ssize_t n = recv(fd_, buf, sizeof(buf), 0);
        if (n < 0) {
            return std::nullopt;
        }
        return std::string(buf, static_cast<std::size_t>(n));
    }

    /// True when nothing is queued on the socket right now.
    bool NothingQueued() { return !Receive(0ms).has_value(); }

    std::filesystem::path dir_;
    std::string socket_path_;
    int fd_ = -1;
};

TEST_F(NotifyTest, ReadySendsReadyAndOptionalStatusInOneDatagram) {
    Notifier notify;
    ASSERT_TRUE(notify.Enabled());
    EXPECT_EQ(notify.Ready(), NotifyResult::kSent);
    EXPECT_EQ(Receive(), "READY=1");
    EXPECT_EQ(notify.Ready("waiting for the M8"), NotifyResult::kSent);
    EXPECT_EQ(Receive(), "READY=1\nSTATUS=waiting for the M8");
    EXPECT_TRUE(NothingQueued());
    EXPECT_EQ(notify.Stats().sent, 2U);
    EXPECT_EQ(notify.Stats().failed, 0U);
}

TEST_F(NotifyTest, StatusCannotInjectAssignmentsAndIsCutAtACharacterBoundary) {
    NotifyConfig config;
    config.status_min_interval_s = 0.0;
    config.status_max_bytes = 16;
    Notifier notify(config);
    // A newline would make "READY=1" an assignment of its own; a tab and DEL are control too.
    EXPECT_EQ(notify.Status("a\nREADY=1\tb\x7f"), NotifyResult::kSent);
    EXPECT_EQ(Receive(), "STATUS=a READY=1 b ");
    // 15 ASCII bytes, then "é" (0xC3 0xA9) at bytes 15..16: a cut at 16 would split it.
    EXPECT_EQ(notify.Status("0123456789abcde\xC3\xA9xyz"), NotifyResult::kSent);
    EXPECT_EQ(Receive(), "STATUS=0123456789abcde");
    // Exactly 16 bytes stay whole.
    EXPECT_EQ(notify.Status("0123456789abcdef"), NotifyResult::kSent);
    EXPECT_EQ(Receive(), "STATUS=0123456789abcdef");
}

TEST_F(NotifyTest, StatusRateLimitKeepsTheLatestAndWatchdogSendsItWhenDue) {
    NotifyConfig config;
    config.status_min_interval_s = 1.0;
    Notifier notify(config);
    const Clock::time_point t0 = Clock::now();
    EXPECT_EQ(notify.Status("one", t0), NotifyResult::kSent);
    EXPECT_EQ(Receive(), "STATUS=one");
    EXPECT_EQ(notify.Status("two", t0 + 100ms), NotifyResult::kDeferred);
    EXPECT_EQ(notify.Status("three", t0 + 200ms), NotifyResult::kDeferred);
    EXPECT_TRUE(NothingQueued());
    ASSERT_TRUE(notify.PendingStatus().has_value());
    EXPECT_EQ(*notify.PendingStatus(), "three");

    // A ping before the interval is over sends only the ping.
    EXPECT_EQ(notify.Watchdog(t0 + 500ms), NotifyResult::kSent);
    EXPECT_EQ(Receive(), "WATCHDOG=1");
    EXPECT_TRUE(NothingQueued());
    // At the interval, the ping carries the latest held-back text out after it.
    EXPECT_EQ(notify.Watchdog(t0 + 1000ms), NotifyResult::kSent);
    EXPECT_EQ(Receive(), "WATCHDOG=1");
    EXPECT_EQ(Receive(), "STATUS=three");
    EXPECT_FALSE(notify.PendingStatus().has_value());

    // The interval now counts from t0 + 1 s.
    EXPECT_EQ(notify.Status("four", t0 + 1500ms), NotifyResult::kDeferred);
    EXPECT_EQ(notify.Status("five", t0 + 2000ms), NotifyResult::kSent);
    EXPECT_EQ(Receive(), "STATUS=five");
    EXPECT_FALSE(notify.PendingStatus().has_value());
    EXPECT_TRUE(NothingQueued());
    EXPECT_EQ(notify.Stats().deferred, 3U);
    EXPECT_EQ(notify.Stats().sent, 5U);  // one, two pings, three, five
}

TEST_F(NotifyTest, WatchdogIntervalIsHalfOfWatchdogUsec) {
    ASSERT_EQ(setenv("WATCHDOG_USEC", "10000000", 1), 0);  // WatchdogSec=10
    ASSERT_EQ(setenv("WATCHDOG_PID", std::to_string(getpid()).c_str(), 1), 0);
    Notifier notify;
    ASSERT_TRUE(notify.WatchdogInterval().has_value());
    EXPECT_EQ(*notify.WatchdogInterval(), std::chrono::nanoseconds(5'000'000'000));
    EXPECT_EQ(notify.Watchdog(), NotifyResult::kSent);
    EXPECT_EQ(Receive(), "WATCHDOG=1");
}

TEST_F(NotifyTest, WatchdogWithoutPidIsOurs) {
    ASSERT_EQ(setenv("WATCHDOG_USEC", "3000", 1), 0);
    Notifier notify;
    ASSERT_TRUE(notify.WatchdogInterval().has_value());
    EXPECT_EQ(*notify.WatchdogInterval(), std::chrono::nanoseconds(1'500'000));
}

TEST_F(NotifyTest, WatchdogForAnotherProcessOrMalformedIsOff) {
    ASSERT_EQ(setenv("WATCHDOG_USEC", "10000000", 1), 0);
    // The parent's watchdog (systemd sets WATCHDOG_PID to the main PID): not ours to ping.
    ASSERT_EQ(setenv("WATCHDOG_PID", std::to_string(getpid() + 1).c_str(), 1), 0);
    {
        Notifier notify;
        EXPECT_FALSE(notify.WatchdogInterval().has_value());
        EXPECT_EQ(notify.Stats().failed, 0U);
    }
    ASSERT_EQ(setenv("WATCHDOG_PID", std::to_string(getpid()).c_str(), 1), 0);
    ASSERT_EQ(setenv("WATCHDOG_USEC", "ten seconds", 1), 0);
    Notifier notify;
    EXPECT_FALSE(notify.WatchdogInterval().has_value());
    EXPECT_EQ(notify.Stats().failed, 1U);  // counted, not thrown
    EXPECT_NE(notify.Stats().last_errno, 0);
}

TEST_F(NotifyTest, StoppingSendsStoppingAndDropsAPendingStatus) {
    Notifier notify;
    const Clock::time_point t0 = Clock::now();
    EXPECT_EQ(notify.Status("running", t0), NotifyResult::kSent);
    EXPECT_EQ(Receive(), "STATUS=running");
    EXPECT_EQ(notify.Status("late", t0 + 10ms), NotifyResult::kDeferred);
    EXPECT_EQ(notify.Stopping("stopping on SIGTERM"), NotifyResult::kSent);
    EXPECT_EQ(Receive(), "STOPPING=1\nSTATUS=stopping on SIGTERM");
    EXPECT_FALSE(notify.PendingStatus().has_value());
    EXPECT_EQ(notify.Stopping(), NotifyResult::kSent);
    EXPECT_EQ(Receive(), "STOPPING=1");
}

TEST_F(NotifyTest, WithoutNotifySocketNothingIsSent) {
    unsetenv("NOTIFY_SOCKET");
    ASSERT_EQ(setenv("WATCHDOG_USEC", "10000000", 1), 0);
    {
        Notifier notify;
        EXPECT_FALSE(notify.Enabled());
        EXPECT_FALSE(notify.WatchdogInterval().has_value());
        EXPECT_EQ(notify.Ready("x"), NotifyResult::kDisabled);
        EXPECT_EQ(notify.Status("x"), NotifyResult::kDisabled);
        EXPECT_EQ(notify.Watchdog(), NotifyResult::kDisabled);
        EXPECT_EQ(notify.Stopping("x"), NotifyResult::kDisabled);
        EXPECT_FALSE(notify.PendingStatus().has_value());
        EXPECT_EQ(notify.Stats().sent, 0U);
        EXPECT_EQ(notify.Stats().failed, 0U);
        EXPECT_EQ(notify.Stats().deferred, 0U);
    }
    // Even with the socket named again afterwards, the disabled notifier stays silent...
    ASSERT_EQ(setenv("NOTIFY_SOCKET", socket_path_.c_str(), 1), 0);
    EXPECT_TRUE(NothingQueued());
    // ...and a marker from an enabled one is the first datagram the socket ever got.
    Notifier marker;
    EXPECT_EQ(marker.Ready("marker"), NotifyResult::kSent);
    EXPECT_EQ(Receive(), "READY=1\nSTATUS=marker");
    EXPECT_TRUE(NothingQueued());
}

TEST_F(NotifyTest, ASocketThatIsGoneIsCountedNotThrown) {
    const std::string gone = (dir_ / "gone").string();
    ASSERT_EQ(setenv("NOTIFY_SOCKET", gone.c_str(), 1), 0);
    NotifyConfig config;
    config.status_min_interval_s = 0.0;
    Notifier notify(config);
    ASSERT_TRUE(notify.Enabled());
    EXPECT_EQ(notify.Ready(), NotifyResult::kFailed);
    EXPECT_EQ(notify.Stats().last_errno, ENOENT);
    // A status that failed is kept and retried with the next ping.
    EXPECT_EQ(notify.Status("kept"), NotifyResult::kFailed);
    ASSERT_TRUE(notify.PendingStatus().has_value());
    EXPECT_EQ(*notify.PendingStatus(), "kept");
    EXPECT_EQ(notify.Watchdog(), NotifyResult::kFailed);
    EXPECT_EQ(notify.Stats().failed, 4U);  // READY, STATUS, WATCHDOG, the STATUS retry
    EXPECT_EQ(notify.Stats().sent, 0U);
}

TEST_F(NotifyTest, PingerPingsFromTheLoopAndStopsCleanly) {
    ASSERT_EQ(setenv("WATCHDOG_USEC", "20000", 1), 0);  // 20 ms: pings every 10 ms
    Notifier notify;
    boost::asio::io_context io;
    WatchdogPinger pinger(io, notify);
    ASSERT_TRUE(pinger.Start());
    EXPECT_TRUE(pinger.Running());
    EXPECT_EQ(Receive(), "WATCHDOG=1");  // the one Start sends at once
    for (int i = 0; i < 3; ++i) {
        // Each handler run is one expiry of the timer: one ping.
        ASSERT_EQ(io.run_one_for(5s), 1U);
        EXPECT_EQ(Receive(), "WATCHDOG=1");
    }
    EXPECT_EQ(pinger.TimerPings(), 3U);
    pinger.Stop();
    EXPECT_FALSE(pinger.Running());
    // run() returns only when no work is left: the cancelled wait ran, no timer is pending, so
    // no ping can follow.
    io.restart();
    io.run();
    EXPECT_TRUE(NothingQueued());
    EXPECT_EQ(pinger.TimerPings(), 3U);
    EXPECT_EQ(notify.Stats().sent, 4U);

    // Started again, it pings again.
    ASSERT_TRUE(pinger.Start());
    EXPECT_EQ(Receive(), "WATCHDOG=1");
    io.restart();
    ASSERT_EQ(io.run_one_for(5s), 1U);
    EXPECT_EQ(Receive(), "WATCHDOG=1");
}

TEST_F(NotifyTest, PingerDestroyedWithAWaitPendingIsSafe) {
    ASSERT_EQ(setenv("WATCHDOG_USEC", "20000", 1), 0);
    Notifier notify;
    boost::asio::io_context io;
    {
        WatchdogPinger pinger(io, notify);
        ASSERT_TRUE(pinger.Start());
    }
    io.run();  // the cancelled completion runs after the pinger is gone and must not touch it
    EXPECT_EQ(Receive(), "WATCHDOG=1");
    EXPECT_TRUE(NothingQueued());
    EXPECT_EQ(notify.Stats().sent, 1U);
}

TEST_F(NotifyTest, PingerWithoutWatchdogDoesNothing) {
    Notifier notify;  // NOTIFY_SOCKET set, WATCHDOG_USEC not
    boost::asio::io_context io;
    WatchdogPinger pinger(io, notify);
    EXPECT_FALSE(pinger.Start());
    EXPECT_FALSE(pinger.Running());
    io.run();  // nothing was armed: returns at once
    EXPECT_TRUE(NothingQueued());
}

// The unit's contract end to end (hatchd.service: Type=notify, WatchdogSec=, TimeoutStopSec=15s):
// `hatchd run` under a notify socket says READY, pings WATCHDOG, and on SIGTERM says STOPPING
// and exits 0 well within the stop timeout. The M8 and the PT are absent (nothing listens on
// their ports): READY must not wait for them.
TEST_F(NotifyTest, HatchdRunSaysReadyPingsAndStopsOnSigterm) {
    const std::string hatchd = std::string(HATCH_BINARY_DIR) + "/src/daemon/hatchd";
    ASSERT_EQ(access(hatchd.c_str(), X_OK), 0) << hatchd;
    std::ifstream in(std::string(HATCH_TEST_DATA_DIR) + "/../../config/hatchd.yaml");
    ASSERT_TRUE(in.good());
    std::stringstream yaml;
    yaml << in.rdbuf();
    std::string text = yaml.str();
    // An ephemeral port for the JSON socket, so parallel tests never collide.
    const std::string port_line = "  port: 4242";
    const auto at = text.find(port_line);
    ASSERT_NE(at, std::string::npos);
    text.replace(at, port_line.size(), "  port: 0");
    const std::string config = (dir_ / "hatchd.yaml").string();
    std::ofstream(config) << text;
    const std::string log = (dir_ / "hatchd.log").string();

    std::vector<std::string> env_strings;
    for (char** e = environ; *e != nullptr; ++e) {
        const std::string kv = *e;
        if (kv.rfind("NOTIFY_SOCKET=", 0) != 0 && kv.rfind("WATCHDOG_", 0) != 0) {
            env_strings.push_back(kv);
        }
    }
    env_strings.push_back("NOTIFY_SOCKET=" + socket_path_);
    env_strings.push_back("WATCHDOG_USEC=1000000");  // pings every 0.5 s
    std::vector<char*> envp;
    for (auto& kv : env_strings) {
        envp.push_back(kv.data());
    }
    envp.push_back(nullptr);
    std::vector<std::string> args = {hatchd, "run", "--config", config};
    std::vector<char*> argv;
    for (auto& a : args) {
        argv.push_back(a.data());
    }
    argv.push_back(nullptr);
    posix_spawn_file_actions_t actions;
    posix_spawn_file_actions_init(&actions);
    posix_spawn_file_actions_addopen(&actions, 1, log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0600);
    posix_spawn_file_actions_adddup2(&actions, 1, 2);
    pid_t pid = -1;
    const int spawned =
        posix_spawn(&pid, hatchd.c_str(), &actions, nullptr, argv.data(), envp.data());
    posix_spawn_file_actions_destroy(&actions);
    ASSERT_EQ(spawned, 0) << std::strerror(spawned);
    auto exited = std::async(std::launch::async, [pid] {
        int status = 0;
        return waitpid(pid, &status, 0) == pid ? status : -1;
    });
    auto log_text = [&log] {
        std::ifstream f(log);
        std::stringstream ss;
        ss << f.rdbuf();
        return ss.str();
    };
    // Datagrams until one contains `what` (each wait generous; STATUS lines come in between).
    auto wait_for = [this](const std::string& what) {
        for (int i = 0; i < 200; ++i) {
            const auto d = Receive(10000ms);
            if (!d) {
                return false;
            }
            if (d->find(what) != std::string::npos) {
                return true;
            }
        }
        return false;
    };
    const bool ready = wait_for("READY=1");
    const bool pinged = ready && wait_for("WATCHDOG=1");
    kill(pid, SIGTERM);
    const bool stopping = wait_for("STOPPING=1");
    const bool in_time = exited.wait_for(10s) == std::future_status::ready;
    if (!in_time) {
        kill(pid, SIGKILL);  // our own child, by its PID
    }
    const int status = exited.get();
    EXPECT_TRUE(ready) << log_text();
    EXPECT_TRUE(pinged) << log_text();
    EXPECT_TRUE(stopping) << log_text();
    ASSERT_TRUE(in_time) << "hatchd did not exit within 10 s of SIGTERM\n" << log_text();
    EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << status << "\n" << log_text();
}

TEST(NotifyConfigTest, OutOfRangeFieldsThrowNamingTheField) {
    auto message_of = [](const NotifyConfig& c) {
        try {
            Notifier n(c);
        } catch (const std::invalid_argument& e) {
            return std::string(e.what());
        }
        return std::string();
    };
    NotifyConfig c;
    c.status_min_interval_s = -1.0;
    EXPECT_NE(message_of(c).find("status_min_interval_s"), std::string::npos);
    c.status_min_interval_s = std::nan("");
    EXPECT_NE(message_of(c).find("status_min_interval_s"), std::string::npos);
    c = NotifyConfig{};
    c.status_max_bytes = 0;
    EXPECT_NE(message_of(c).find("status_max_bytes"), std::string::npos);
    EXPECT_EQ(message_of(NotifyConfig{}), "");
}

}  // namespace
}  // namespace hatch::daemon
