// End to end, live, on loopback: hatch-sim's LiveServer serves a simulated M8
// (TCP, or UDP) and a simulated PT (Modbus/TCP, or RTU on a pty) in real time; hatchd's live
// graph (LiveDaemon, the code `hatchd run` runs) commands the sweeps, and a JSON client
// subscribed on the socket receives every cycle, which must lie within 0.15 m of the truth the
// simulator serves. The TCP run is also recorded, and the recording replayed: the same corners,
// bit for bit. The `hatchd run` binary itself is driven once, stopped by SIGTERM via its PID.
#include "hatch/sim/live.hpp"
#include "config.hpp"
#include "hatch/sim/scene.hpp"
#include "live.hpp"
#include "live_harness.hpp"
#include "replay.hpp"
#include "truth_match.hpp"

#include "../pt/child_process.hpp"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <gtest/gtest.h>
#include <spdlog/sinks/ostream_sink.h>
#include <spdlog/spdlog.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <initializer_list>
#include <iostream>
#include <memory>
#include <optional>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

namespace hatch::daemon {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using Clock = std::chrono::steady_clock;

using test::ErrorVsTruth;
using test::FreeUdpPort;
using test::JsonClient;
using test::LiveRun;
using test::TestScene;

// Every complete cycle is found within 0.15 m, in seq order. A cycle the daemon itself marks
// incomplete (a PT or M8 data gap: the machine running the test was starved) must say so and
// not be found; at most one of those is tolerated, so a real loss of data still fails.
void ExpectEveryCycleFoundNearTruth(const std::vector<json>& cycles, const json& truth) {
    int incomplete = 0;
    for (std::size_t i = 0; i < cycles.size(); ++i) {
        const json& c = cycles[i];
        if (i > 0) {
            EXPECT_EQ(c["seq"].get<uint64_t>(), cycles[i - 1]["seq"].get<uint64_t>() + 1);
        }
        const std::string reason = c.value("reason", "");
        if (reason.rfind("scan incomplete", 0) == 0) {
            EXPECT_FALSE(c.value("found", true)) << "an incomplete scan reported as found";
            ++incomplete;
            std::cerr << "note: cycle " << c["seq"] << " incomplete: " << reason << "\n";
            continue;
        }
        EXPECT_TRUE(c.value("found", false)) << "cycle " << c["seq"] << ": " << reason;
        if (c.value("found", false)) {
            EXPECT_LT(ErrorVsTruth(c, truth), 0.15) << "cycle " << c["seq"];
        }
    }
    EXPECT_LE(incomplete, 1);
}

// Every live cycle has a replayed one with the same scan start, equal in each of `fields`.
void ExpectReplayedAsLive(const std::vector<json>& live,
                          const std::vector<json>& replayed,
                          std::initializer_list<const char*> fields) {
    std::size_t matched = 0;
    for (const json& l : live) {
        for (const json& r : replayed) {
            if (r["scan"]["start"] == l["scan"]["start"]) {
                for (const char* f : fields) {
                    EXPECT_EQ(r[f], l[f]) << f << ", cycle " << l["seq"];
                }
                ++matched;
            }
        }
    }
    EXPECT_EQ(matched, live.size());
}

fs::path TempDir(const std::string& name) {
    const fs::path d =
        fs::temp_directory_path() / ("hatchd_live_" + std::to_string(::getpid()) + "_" + name);
    fs::create_directories(d);
    return d;
}

// Removes a test's folder however the test ends: a failed ASSERT returns before the test's
// own remove_all, and the recordings in it are hundreds of MB.
struct RemoveOnExit {
    fs::path dir;
    ~RemoveOnExit() {
        std::error_code ec;
        fs::remove_all(dir, ec);
    }
};

// ---------------------------------------------------------------- tests

TEST(Live, TcpM8ModbusTcpPtEveryCycleNearTruthAndTheRecordingReplaysBitForBit) {
    const fs::path dir = TempDir("tcp");
    const RemoveOnExit cleanup{dir};
    const std::string record = (dir / "live.pcapng").string();
    sim::LiveConfig lc = test::LoopbackLiveConfig();
    std::vector<json> live;
    DaemonConfig config;
    {
        LiveRun run(lc, record);
        live = run.Collect(4, std::chrono::seconds(90));
        const json st = run.Status();
        EXPECT_EQ(st["m8"]["connected"], true) << st.dump();
        EXPECT_EQ(st["pt"]["state"], "connected") << st.dump();
        EXPECT_GE(st["scan"]["sweeps_started"].get<uint64_t>(), 4u);
        // Every cycle's line search is counted by kind (full, track, track_fallback).
        uint64_t searched = 0;
        for (const auto& [kind, n] : st["pipeline"]["hough_window"].items()) {
            searched += n.get<uint64_t>();
        }
        EXPECT_EQ(searched, st["pipeline"]["cycles"].get<uint64_t>()) << st["pipeline"].dump();
        ASSERT_GE(live.size(), 4u);
        // The first cycle may have begun before the sweep reached its speed: skip it.
        live.erase(live.begin());
        ExpectEveryCycleFoundNearTruth(live, run.truth());
        config = run.config();
        run.StopDaemon();
    }
    // Replay of the recording: the same cycles, the same corners and edges, bit for bit.
    std::vector<json> replayed;
    (void)Replay(config, {record}, {}, [&](const json& j) { replayed.push_back(j); });
    ASSERT_GE(replayed.size(), live.size());
    ExpectReplayedAsLive(live, replayed, {"corners_p", "edges", "size_m", "points"});
    fs::remove_all(dir);
}

// world.platform.source modbus: the PT server also reports the crane's platform position; every
// found cycle's corners_w are corners_p moved by it; a move while a scan runs makes that cycle
// not found; the recording replays to the same W corners.
TEST(Live, ModbusPlatformPositionMovesCornersWAndTheRecordingReplaysIt) {
    const fs::path dir = TempDir("platform");
    const RemoveOnExit cleanup{dir};
    const std::string record = (dir / "live.pcapng").string();
    sim::LiveConfig lc = test::LoopbackLiveConfig();
    lc.pt_platform_registers = true;
    const Eigen::Vector2d p0(120.5, -30.25), p1(121.0, -30.25);
    std::vector<json> cycles;
    double moved_at_unix_s = 0.0;
    DaemonConfig config;
    {
        LiveRun run(lc, record, [&](DaemonConfig& c, sim::LiveServer& sim) {
            c.pt.registers = sim.pt_map();
            c.world.platform_source = PlatformSource::kModbus;
            sim.SetPlatform(p0.x(), p0.y(), 0.0);
        });
        cycles = run.Collect(3, std::chrono::seconds(90));
        ASSERT_GE(cycles.size(), 3u);
        // Move while a scan is being accumulated (polled, 10 Hz, under the request limit).
        const auto give_up = Clock::now() + std::chrono::seconds(30);
        while (!run.Status()["pipeline"].value("accumulating", false) && Clock::now() < give_up) {
            std::this_thread::sleep_for(std::chrono::milliseconds(100));
        }
        moved_at_unix_s =
            std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch())
                .count();
        run.sim().SetPlatform(p1.x(), p1.y(), 0.0);  // 0.5 m at once: refused until plausible
        std::vector<json> more = run.More(4, std::chrono::seconds(90));
        ASSERT_EQ(more.size(), 4u);
        cycles.insert(cycles.end(), more.begin(), more.end());
        const json st = run.Status();
        EXPECT_EQ(st["platform"]["source"], "modbus") << st["platform"].dump();
        EXPECT_EQ(st["platform"]["xyz_m"][0].get<double>(), p1.x()) << st["platform"].dump();
        config = run.config();
        run.StopDaemon();
    }
    cycles.erase(cycles.begin());  // the first sweep may have started before full speed
    int straddling = 0, after = 0;
    for (const json& c : cycles) {
        const double start = c["scan"]["start"].get<double>(), end = c["scan"]["end"].get<double>();
        const std::string reason = c.value("reason", "");
        if (start < moved_at_unix_s && moved_at_unix_s < end - 0.2) {
            ++straddling;  // the platform moved inside this scan
            EXPECT_FALSE(c["found"].get<bool>()) << c.dump();
            // The travel is measured whatever else went wrong; the reason is the scan's first
            // problem, which on a starved machine can be a data gap that came before the move.
            EXPECT_GT(c["platform"]["motion_m"].get<double>(), 0.05) << c["platform"].dump();
            if (reason.find("platform moved") == std::string::npos) {
                EXPECT_EQ(reason.rfind("scan incomplete", 0), 0u) << reason;
                std::cerr << "note: the moved cycle " << c["seq"]
                          << " had another problem first: " << reason << "\n";
            }
            continue;
        }
        if (reason.rfind("scan incomplete", 0) == 0) {
            std::cerr << "note: cycle " << c["seq"] << " incomplete: " << reason << "\n";
            continue;
        }
        ASSERT_TRUE(c["found"].get<bool>()) << c.dump();
        const Eigen::Vector2d p = end < moved_at_unix_s ? p0 : p1;
        after += end > moved_at_unix_s ? 1 : 0;
        EXPECT_EQ(c["platform"]["known"], true);
        for (std::size_t k = 0; k < 4; ++k) {
            EXPECT_NEAR(c["corners_w"][k][0].get<double>(),
                        c["corners_p"][k][0].get<double>() + p.x(), 1e-9);
            EXPECT_NEAR(c["corners_w"][k][1].get<double>(),
                        c["corners_p"][k][1].get<double>() + p.y(), 1e-9);
        }
    }
    EXPECT_EQ(straddling, 1);
    EXPECT_GE(after, 2);
    // Replay of the recording decides the same: found or not, and the same W corners.
    std::vector<json> replayed;
    (void)Replay(config, {record}, {}, [&](const json& j) { replayed.push_back(j); });
    ExpectReplayedAsLive(cycles, replayed, {"found", "corners_w", "platform"});
    fs::remove_all(dir);
}

TEST(Live, UdpM8EveryCycleNearTruth) {
    sim::LiveConfig lc;
    lc.m8_udp = true;
    lc.m8_udp_port = FreeUdpPort();
    lc.pt_port = 0;
    lc.device_info_port = -1;
    LiveRun run(lc);
    std::vector<json> cycles = run.Collect(3, std::chrono::seconds(90));
    ASSERT_GE(cycles.size(), 3u);
    cycles.erase(cycles.begin());
    ExpectEveryCycleFoundNearTruth(cycles, run.truth());
    EXPECT_EQ(run.Status()["m8"]["transport"], "udp");
}

TEST(Live, RtuPtOnAPtyEveryCycleNearTruth) {
    sim::LiveConfig lc;
    lc.m8_port = 0;
    lc.pt_rtu_pty = true;
    lc.device_info_port = -1;
    LiveRun run(lc);
    std::vector<json> cycles = run.Collect(3, std::chrono::seconds(90));
    ASSERT_GE(cycles.size(), 3u);
    cycles.erase(cycles.begin());
    ExpectEveryCycleFoundNearTruth(cycles, run.truth());
    EXPECT_EQ(run.Status()["pt"]["link"], "rtu");
}

// ---------------------------------------------------------------- faults

// Fault injection through the live path: after each fault the daemon counts it, every cycle it
// reports as found is right (within 0.15 m), the affected cycle is not found with a reason, and a
// later cycle is good again. Returns the found cycles after the last fault.
struct FaultStep {
    const char* command;
    std::function<bool(const json& status)> counted;  // the status shows the fault
};

void RunFaults(LiveRun& run, const std::vector<FaultStep>& steps) {
    std::vector<json> cycles = run.Collect(2, std::chrono::seconds(60));
    ASSERT_GE(cycles.size(), 2u) << "no cycles before the faults";
    for (const FaultStep& step : steps) {
        const sim::LiveCommandResult r = run.sim().Command(step.command);
        ASSERT_TRUE(r.ok) << step.command << ": " << r.reply;
        // Up to eight cycles for the fault to show and a good cycle to follow it (a starved
        // test machine may cost a few incomplete cycles besides the fault's own).
        bool counted = false, good_after = false;
        for (int i = 0; i < 8 && !(counted && good_after); ++i) {
            std::vector<json> more = run.More(1, std::chrono::seconds(30));
            ASSERT_FALSE(more.empty()) << "no cycle after " << step.command;
            const json& c = more[0];
            counted = counted || step.counted(run.Status());
            if (c.value("found", false)) {
                EXPECT_LT(ErrorVsTruth(c, run.truth()), 0.15)
                    << "a wrong cycle after " << step.command << ": " << c.dump();
                good_after = good_after || counted;
            } else {
                EXPECT_FALSE(c.value("reason", "").empty()) << "not found without a reason";
            }
        }
        EXPECT_TRUE(counted) << step.command << ": status " << run.Status().dump();
        EXPECT_TRUE(good_after) << "no good cycle after " << step.command;
    }
}

TEST(LiveFaults, M8DropGarbageStallRebootAreCountedAndTheNextCycleIsGood) {
    sim::LiveConfig lc = test::LoopbackLiveConfig();
    LiveRun run(lc);
    RunFaults(
        run,
        {{"drop", [](const json& s) { return s["m8"]["disconnects"].get<int>() >= 1; }},
         {"garbage 5000", [](const json& s) { return s["m8"]["framer_resyncs"].get<int>() >= 1; }},
         {"stall 1500", [](const json& s) { return s["m8"]["silence_timeouts"].get<int>() >= 1; }},
         {"reboot", [](const json& s) { return s["m8"]["connects"].get<int>() >= 4; }}});
}

TEST(LiveFaults, PtDropExceptionsLateFrozenWrongAreCountedAndTheNextCycleIsGood) {
    sim::LiveConfig lc = test::LoopbackLiveConfig();
    LiveRun run(lc);
    RunFaults(run,
              {{"pt-drop", [](const json& s) { return s["pt"]["reconnects"].get<int>() >= 1; }},
               {"pt-exceptions 10 4",
                [](const json& s) { return s["pt"]["exceptions"].value("4", 0) >= 10; }},
               {"pt-late 4 300", [](const json& s) { return s["pt"]["timeouts"].get<int>() >= 1; }},
               {"pt-wrong 5 10", [](const json& s) {
                    return s["pt"]["track_inserts"]["too_fast"].get<int>() >= 1;
                }}});
    // Frozen values while the PT moves: flagged, kept out of the track; then thawed. Frozen
    // angles end no scan, so usually no cycle comes: three cycle periods (5.2 s) show that.
    ASSERT_TRUE(run.sim().Command("pt-freeze on").ok);
    std::vector<json> frozen = run.More(1, std::chrono::seconds(16));
    ASSERT_TRUE(run.sim().Command("pt-freeze off").ok);
    for (const json& c : frozen) {
        if (c.value("found", false)) {
            EXPECT_LT(ErrorVsTruth(c, run.truth()), 0.15) << "wrong while frozen";
        }
    }
    const json st = run.Status();
    EXPECT_GE(st["pt"]["track_inserts"]["frozen"].get<int>() +
                  st["pt"]["track_inserts"]["not_increasing"].get<int>(),
              1)
        << st.dump();
    std::vector<json> after = run.More(2, std::chrono::seconds(40));
    ASSERT_FALSE(after.empty());
    EXPECT_TRUE(after.back().value("found", false)) << after.back().dump();
}

// The daemon's log lines while it lives, beside its usual output.
class LogCapture {
  public:
    LogCapture() : sink_(std::make_shared<spdlog::sinks::ostream_sink_mt>(out_)) {
        spdlog::default_logger()->sinks().push_back(sink_);
    }
    ~LogCapture() {
        auto& sinks = spdlog::default_logger()->sinks();
        sinks.erase(std::remove(sinks.begin(), sinks.end(), sink_), sinks.end());
    }
    LogCapture(const LogCapture&) = delete;
    LogCapture& operator=(const LogCapture&) = delete;
    std::string Text() const { return out_.str(); }

  private:
    std::ostringstream out_;
    std::shared_ptr<spdlog::sinks::ostream_sink_mt> sink_;
};

// /dev/full fails every write with ENOSPC: the recording stops with its reason, in the log once
// and in the status, and the cycles go on as before.
TEST(LiveFaults, AFullDiskStopsTheRecordingAndTheDaemonServesOn) {
    const std::string full_disk = "/dev/full";
    const LogCapture log;
    std::vector<json> cycles;
    json status;
    json truth;
    {
        LiveRun run(test::LoopbackLiveConfig(), full_disk);
        // Two: the first may start mid-sweep; the second shows the daemon serving on.
        cycles = run.Collect(2, std::chrono::seconds(90));
        status = run.Status();
        truth = run.truth();
    }
    const json& rec = status["record"];
    EXPECT_EQ(rec["failed"], true) << rec.dump();
    const std::string error = rec.value("error", "");
    EXPECT_NE(error.find(full_disk), std::string::npos) << error;
    EXPECT_NE(error.find(std::strerror(ENOSPC)), std::string::npos) << error;
    ASSERT_GE(cycles.size(), 2u);
    cycles.erase(cycles.begin());
    ExpectEveryCycleFoundNearTruth(cycles, truth);
    const std::string text = log.Text();
    const std::string stopped = error + "; recording stopped, the daemon runs on";
    EXPECT_NE(text.find(stopped), std::string::npos) << text;
    EXPECT_EQ(text.find("recording stopped"), text.rfind("recording stopped")) << text;
}

TEST(Live, HatchdRunBinaryServesCyclesAndStopsOnSigterm) {
    const fs::path dir = TempDir("binary");
    const RemoveOnExit cleanup{dir};
    sim::LiveConfig lc = test::LoopbackLiveConfig();
    sim::LiveServer sim(TestScene(), lc);
    sim.Start();
    // The generated config with a free JSON port.
    YAML::Node yaml = YAML::Load(sim.HatchdYaml());
    yaml["server"]["port"] = 0;
    std::ofstream(dir / "hatchd.yaml") << YAML::Dump(yaml) << "\n";
    pt::testing::ChildProcess hatchd;
    ASSERT_TRUE(hatchd.Start({HATCHD_BINARY, "run", "--config", (dir / "hatchd.yaml").string()}));
    // The start-up line names the JSON port.
    uint16_t port = 0;
    for (int i = 0; i < 20 && port == 0; ++i) {
        const auto line = hatchd.ReadLine(std::chrono::seconds(10), true);
        ASSERT_TRUE(line.has_value()) << "hatchd said nothing";
        const auto at = line->find("JSON ");
        if (at != std::string::npos) {
            const auto colon = line->find(':', at);
            port = static_cast<uint16_t>(std::stoi(line->substr(colon + 1)));
        }
    }
    ASSERT_NE(port, 0);
    JsonClient client;
    ASSERT_TRUE(client.Connect(port));
    const std::optional<json> st = client.Ask({{"cmd", "status"}});
    ASSERT_TRUE(st.has_value());
    EXPECT_EQ((*st)["ok"], true) << st->dump();
    EXPECT_TRUE((*st)["status"].contains("m8"));
    // SIGTERM: a clean stop, promptly.
    const auto t0 = Clock::now();
    ::kill(hatchd.pid(), SIGTERM);
    bool stopped = false;
    while (auto line = hatchd.ReadLine(std::chrono::seconds(10), true)) {
        if (line->find("hatchd: stopped") != std::string::npos) {
            stopped = true;
            break;
        }
    }
    EXPECT_TRUE(stopped);
    EXPECT_LT(Clock::now() - t0, std::chrono::seconds(3));
    hatchd.Kill(SIGTERM);
    sim.Stop();
    fs::remove_all(dir);
}

}  // namespace
}  // namespace hatch::daemon
