// The hatchd binary's exit codes and signals, as systemd sees them: every start-up failure
// caused by the config or the command line exits 1 (which the unit's RestartPreventExitStatus
// names, so a broken config fails once instead of restart-looping), run-time failures exit 2,
// SIGHUP never kills it; `replay` of files that are no capture exits 2 naming them unless told
// to keep going, and a `--loop` with nothing to play stops. Each run is a child stopped by its
// PID.
#include <fcntl.h>
#include <netinet/in.h>
#include <signal.h>
#include <spawn.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <cctype>
#include <chrono>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <future>
#include <optional>
#include <random>
#include <sstream>
#include <string>
#include <vector>

extern char** environ;

namespace {

namespace fs = std::filesystem;
using namespace std::chrono_literals;

const std::string kHatchd = HATCHD_BINARY;

std::string Slurp(const fs::path& p) {
    std::ifstream in(p);
    std::stringstream ss;
    ss << in.rdbuf();
    return ss.str();
}

// "duplicate key 'KEY' at line N (first at line M)" somewhere in `log`, N and M numbers. (Parsed
// by hand: GCC 12 under ASan warns inside <regex>, and the ASan build has warnings as errors.)
bool HasDuplicateKeyMessage(const std::string& log, const std::string& key) {
    const std::string head = "duplicate key '" + key + "' at line ";
    for (std::size_t at = log.find(head); at != std::string::npos; at = log.find(head, at + 1)) {
        std::size_t i = at + head.size();
        const auto digits = [&] {
            const std::size_t from = i;
            while (i < log.size() && std::isdigit(static_cast<unsigned char>(log[i])) != 0) {
                ++i;
            }
            return i > from;
        };
        const std::string mid = " (first at line ";
        if (digits() && log.compare(i, mid.size(), mid) == 0) {
            i += mid.size();
            if (digits() && i < log.size() && log[i] == ')') {
                return true;
            }
        }
    }
    return false;
}

class HatchdCli : public ::testing::Test {
  protected:
    void SetUp() override {
        dir_ = fs::temp_directory_path() /
               ("hatchd_cli_" + std::to_string(::getpid()) + "_" +
                ::testing::UnitTest::GetInstance()->current_test_info()->name());
        fs::create_directories(dir_);
    }
    void TearDown() override {
        if (pid_ > 0) {
            ::kill(pid_, SIGKILL);  // our own child, by its PID
            (void)exited_.wait_for(10s);
        }
        fs::remove_all(dir_);
    }

    /// A config from the documented file with an ephemeral JSON port, plus `extra` lines.
    fs::path WriteConfig(const std::string& extra, const std::string& name = "hatchd.yaml") {
        std::string text = Slurp(fs::path(HATCH_SOURCE_DIR) / "config/hatchd.yaml");
        const std::string port_line = "  port: 4242";
        const auto at = text.find(port_line);
        EXPECT_NE(at, std::string::npos);
        text.replace(at, port_line.size(), "  port: 0");
        const fs::path p = dir_ / name;
        std::ofstream(p) << text << extra;
        return p;
    }

    /// Starts hatchd with `args`; its stdout and stderr go to a log file.
    void Spawn(const std::vector<std::string>& args) {
        log_ = dir_ / "out.log";
        std::vector<std::string> all = {kHatchd};
        all.insert(all.end(), args.begin(), args.end());
        std::vector<char*> argv;
        for (auto& a : all) {
            argv.push_back(a.data());
        }
        argv.push_back(nullptr);
        posix_spawn_file_actions_t actions;
        posix_spawn_file_actions_init(&actions);
        posix_spawn_file_actions_addopen(&actions, 1, log_.c_str(), O_WRONLY | O_CREAT | O_TRUNC,
                                         0600);
        posix_spawn_file_actions_adddup2(&actions, 1, 2);
        const int rc = posix_spawn(&pid_, kHatchd.c_str(), &actions, nullptr, argv.data(), environ);
        posix_spawn_file_actions_destroy(&actions);
        ASSERT_EQ(rc, 0) << std::strerror(rc);
        const pid_t pid = pid_;
        exited_ = std::async(std::launch::async, [pid] {
            int status = 0;
            return ::waitpid(pid, &status, 0) == pid ? status : -1;
        });
    }

    /// The exit status within `timeout`, or nullopt (the child is then still running).
    std::optional<int> Wait(std::chrono::seconds timeout) {
        if (exited_.wait_for(timeout) != std::future_status::ready) {
            return std::nullopt;
        }
        pid_ = -1;
        const int status = exited_.get();
        return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
    }

    /// Runs to the end: the exit code.
    int Run(const std::vector<std::string>& args) {
        Spawn(args);
        const auto code = Wait(30s);
        EXPECT_TRUE(code.has_value()) << "hatchd did not exit\n" << Log();
        return code.value_or(-1);
    }

    /// Waits until the log holds `what` (the child writes it; each check reads the file anew,
    /// woken every few ms by nothing but the file growing).
    bool WaitForLog(const std::string& what, std::chrono::seconds timeout) {
        const auto end = std::chrono::steady_clock::now() + timeout;
        while (std::chrono::steady_clock::now() < end) {
            if (Log().find(what) != std::string::npos) {
                return true;
            }
            if (exited_.wait_for(20ms) == std::future_status::ready) {
                return Log().find(what) != std::string::npos;
            }
        }
        return false;
    }

    std::string Log() const { return Slurp(log_); }

    fs::path dir_;
    fs::path log_;
    pid_t pid_ = -1;
    std::future<int> exited_;
};

TEST_F(HatchdCli, ConfigErrorsExitOneNamingKeyAndLine) {
    // plc.modbus.bind is the only key indented by four spaces with that name.
    const fs::path bad = WriteConfig("");
    std::string text = Slurp(bad);
    const auto at = text.find("\n    bind: 127.0.0.1");
    ASSERT_NE(at, std::string::npos);
    text.replace(at, 20, "\n    bind: not-an-ip");
    std::ofstream(bad) << text;
    EXPECT_EQ(Run({"check-config", "--config", bad.string()}), 1);
    EXPECT_NE(Log().find("plc.modbus.bind (line"), std::string::npos) << Log();
    EXPECT_EQ(Run({"run", "--config", bad.string()}), 1);
    EXPECT_NE(Log().find("plc.modbus.bind (line"), std::string::npos) << Log();

    // A second server block with the token: an error naming both lines, not "valid".
    const fs::path twice = WriteConfig("server:\n  control_token: s3cret\n");
    EXPECT_EQ(Run({"check-config", "--config", twice.string()}), 1);
    EXPECT_TRUE(HasDuplicateKeyMessage(Log(), "server")) << Log();
}

TEST_F(HatchdCli, ADirectoryAsConfigSaysSoAndExitsOne) {
    EXPECT_EQ(Run({"run", "--config", dir_.string()}), 1);
    EXPECT_NE(Log().find("is a directory"), std::string::npos) << Log();
    EXPECT_EQ(Run({"check-config", "--config", dir_.string()}), 1);
}

TEST_F(HatchdCli, UsageErrorsExitOneAndHelpExitsZero) {
    EXPECT_EQ(Run({"run"}), 1);  // --config is required
    EXPECT_EQ(Run({"run", "--config", "x.yaml", "--no-such-flag"}), 1);
    EXPECT_EQ(Run({"frobnicate"}), 1);
    EXPECT_EQ(Run({}), 1);
    EXPECT_EQ(Run({"--help"}), 0);
}

// What a site reports with a problem: the project's version and the commit it was built from.
TEST_F(HatchdCli, VersionNamesTheProjectVersionAndTheBuildAndExitsZero) {
    EXPECT_EQ(Run({"--version"}), 0);
    // One line: "hatchd <version> (build <commit> <build type>)", parsed by hand as above.
    const std::string out = Log();
    const std::string head = "hatchd " + std::string(HATCH_VERSION) + " (build ";
    ASSERT_EQ(out.rfind(head, 0), 0U) << out;
    ASSERT_GE(out.size(), head.size() + 3) << out;
    EXPECT_EQ(out.substr(out.size() - 2), ")\n") << out;
    const std::string build = out.substr(head.size(), out.size() - head.size() - 2);
    const std::size_t space = build.find(' ');
    ASSERT_NE(space, std::string::npos) << out;
    EXPECT_GT(space, 0U) << out;                                                 // the commit
    EXPECT_EQ(build.find_first_of(" ()", space + 1), std::string::npos) << out;  // the build type
    EXPECT_LT(space + 1, build.size()) << out;
}

// A JSON port already in use is a run-time failure (another process may free it): exit 2.
TEST_F(HatchdCli, APortInUseExitsTwo) {
    const int fd = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
    ASSERT_GE(fd, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    ASSERT_EQ(::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a), 0);
    ASSERT_EQ(::listen(fd, 1), 0);
    socklen_t len = sizeof a;
    ::getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len);
    const fs::path busy = WriteConfig("");
    std::string text = Slurp(busy);
    const auto at = text.find("  port: 0");
    text.replace(at, 9, "  port: " + std::to_string(ntohs(a.sin_port)));
    std::ofstream(busy) << text;
    EXPECT_EQ(Run({"run", "--config", busy.string()}), 2);
    EXPECT_NE(Log().find("cannot listen"), std::string::npos) << Log();
    ::close(fd);
}

TEST_F(HatchdCli, SighupIsLoggedAndNeverKills) {
    const fs::path config = WriteConfig("");
    Spawn({"run", "--config", config.string()});
    ASSERT_TRUE(WaitForLog("hatchd run:", 20s)) << Log();
    ::kill(pid_, SIGHUP);
    ASSERT_TRUE(WaitForLog("SIGHUP:", 20s)) << Log();
    EXPECT_NE(Log().find("re-read and valid"), std::string::npos) << Log();
    // A broken file on the next SIGHUP: logged, and the daemon runs on.
    std::ofstream(config, std::ios::app) << "server:\n  port: 1\n";
    ::kill(pid_, SIGHUP);
    ASSERT_TRUE(WaitForLog("not applied", 20s)) << Log();
    EXPECT_FALSE(Wait(0s).has_value()) << "hatchd died on SIGHUP\n" << Log();
    ::kill(pid_, SIGTERM);
    const auto code = Wait(15s);
    ASSERT_TRUE(code.has_value()) << Log();
    EXPECT_EQ(*code, 0) << Log();
}

// Little-endian bytes of `v`, `n` of them.
std::string Le(uint32_t v, int n) {
    std::string out;
    for (int i = 0; i < n; ++i) {
        out += static_cast<char>((v >> (8 * i)) & 0xFFU);
    }
    return out;
}

// A classic pcap file header (microseconds, Ethernet) with `magic`.
std::string PcapHeader(uint32_t magic = 0xA1B2C3D4U) {
    return Le(magic, 4) + Le(2, 2) + Le(4, 2) + Le(0, 4) + Le(0, 4) + Le(65535, 4) + Le(1, 4);
}

// One record: an ARP frame (no M8, no Modbus) at 1.7e9 s; `caplen` as written in its header.
std::string PcapArpRecord(uint32_t caplen = 42) {
    const std::string frame = std::string(12, '\x02') + "\x08\x06" + std::string(28, '\0');
    return Le(1'700'000'000U, 4) + Le(0, 4) + Le(caplen, 4) + Le(42, 4) + frame;
}

class HatchdReplay : public HatchdCli {
  protected:
    void SetUp() override {
        HatchdCli::SetUp();
        config_ = WriteConfig("").string();
        good_ = (dir_ / "good.pcap").string();
        std::ofstream(good_, std::ios::binary) << PcapHeader() << PcapArpRecord();
    }
    // What replay says of the good file when it plays it.
    std::string GoodNote() const { return good_ + ": capture read to its end, 1 record(s)"; }

    std::string config_;
    std::string good_;
};

// Each input that is no capture: exit 2 with the file (and the byte where reading stopped) in
// the message, the good capture after it never played; with --keep-going a warning with the same
// words, then the good capture is played and the exit is 0.
TEST_F(HatchdReplay, AFileThatIsNoCaptureExitsTwoNamingItUnlessKeepGoing) {
    std::mt19937 random(19);
    std::string noise(4096, '\0');
    for (char& c : noise) {
        c = static_cast<char>(random() & 0xFFU);
    }
    const fs::path dir = dir_ / "a-directory";
    fs::create_directories(dir);
    const struct {
        std::string name, bytes, words;
    } cases[] = {
        {"random.pcap", noise, "not a pcap or pcapng capture, or corrupt (at byte 0)"},
        // A whole file header and a record, but the magic of neither pcap nor pcapng.
        {"magic.pcap", PcapHeader(0xA1B2C3D5U) + PcapArpRecord(),
         "not a pcap or pcapng capture, or corrupt (at byte 0)"},
        {"empty.pcap", "",
         "not a pcap or pcapng capture (it ends inside the file header) (at byte 0)"},
        // A good header, then a record longer than any frame: the next one cannot be found.
        {"record.pcap", PcapHeader() + PcapArpRecord(0xFFFFFFF0U),
         "not a pcap or pcapng capture, or corrupt (at byte 24)"},
        {"", "", "is a directory, not a capture file"},
    };
    for (const auto& c : cases) {
        const std::string bad = c.name.empty() ? dir.string() : (dir_ / c.name).string();
        if (!c.name.empty()) {
            std::ofstream(bad, std::ios::binary) << c.bytes;
        }
        EXPECT_EQ(Run({"replay", "--config", config_, bad, good_}), 2) << bad << "\n" << Log();
        EXPECT_NE(Log().find(bad + ": " + c.words), std::string::npos) << Log();
        EXPECT_EQ(Log().find(GoodNote()), std::string::npos) << Log();

        EXPECT_EQ(Run({"replay", "--config", config_, "--keep-going", bad, good_}), 0)
            << bad << "\n"
            << Log();
        EXPECT_NE(Log().find(" warning replay: skipped (--keep-going): " + bad + ": " + c.words),
                  std::string::npos)
            << Log();
        EXPECT_NE(Log().find(GoodNote()), std::string::npos) << Log();
    }
}

// --loop over a capture without M8 traffic would play nothing forever: it stops at once with
// exit 2 and says why, as the library does (replay_test's ACaptureWithoutM8TrafficSaysSo).
TEST_F(HatchdReplay, LoopOverACaptureWithoutM8TrafficExitsTwoInsteadOfSpinning) {
    Spawn({"replay", "--config", config_, "--loop", good_});
    const std::optional<int> code = Wait(10s);
    ASSERT_TRUE(code.has_value()) << "still running\n" << Log();
    EXPECT_EQ(*code, 2) << Log();
    EXPECT_NE(Log().find("replay --loop: no M8 traffic: no TCP stream from port"),
              std::string::npos)
        << Log();
    EXPECT_NE(Log().find("in any of the 1 capture(s): looping would replay nothing forever"),
              std::string::npos)
        << Log();
    // Without --loop the same capture is played once and is no error.
    EXPECT_EQ(Run({"replay", "--config", config_, good_}), 0) << Log();
    EXPECT_NE(Log().find(GoodNote()), std::string::npos) << Log();
}

// The unit must not restart what exit 1 means (a config or command line that cannot work) and
// must restart the rest.
TEST(HatchdUnit, RestartPreventExitStatusIsTheConfigExitCode) {
    const std::string unit = Slurp(fs::path(HATCH_SOURCE_DIR) / "systemd/hatchd.service");
    const std::string key = "\nRestartPreventExitStatus=";
    const std::size_t at = unit.find(key);
    ASSERT_NE(at, std::string::npos);
    EXPECT_EQ(unit.substr(at + key.size(), unit.find('\n', at + 1) - at - key.size()), "1");
    EXPECT_NE(unit.find("\nRestart=on-failure"), std::string::npos);
}

}  // namespace
