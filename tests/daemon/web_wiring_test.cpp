// The page, /metrics and the recording ring as the running service has them (web_wiring.cpp):
// a live run against hatch-sim with the page and the ring on. What the page serves is what the
// JSON socket served; the metrics count the same cycles; the buttons need the token and do what
// the JSON commands do; a ring saved on command replays to the live cycles bit for bit. The
// modules themselves are tested in tests/web.
#include "web_wiring.hpp"
#include "http_get.hpp"
#include "live_harness.hpp"
#include "replay.hpp"
#include "version.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

namespace hatch::daemon {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using test::HttpGet;
using test::HttpRequest;
using test::LiveRun;
using test::MetricSum;

constexpr const char* kToken = "page-token-0123";
// The least a config must say: the geofence.
constexpr const char* kMinimal = "geofence: {x_m: [-20, 20], y_m: [-15, 15], z_m: [20, 36]}\n";

fs::path TempDir(const std::string& name) {
    const fs::path d =
        fs::temp_directory_path() / ("hatchd_web_" + std::to_string(::getpid()) + "_" + name);
    fs::remove_all(d);
    fs::create_directories(d);
    return d;
}

TEST(RingSaveName, IsThePrefixAndTheUtcTime) {
    // 2026-12-23 20:36:11 UTC, by hand: 20810 days since 1970 (56 years, 14 leap days, 356
    // days into 2026) and 74171 s: 1798058171 s.
    EXPECT_EQ(RingSaveName("plc", int64_t{1'798'058'171} * 1'000'000'000 + 999),
              "plc-20261223T203611Z");
}

// With the page and the ring off nothing opens, every hook is a no-op, a save is refused as
// unavailable, and the status gains nothing.
TEST(WebWiring, OffIsNothingAndASaveIsUnavailable) {
    boost::asio::io_context io;
    const DaemonConfig c = ParseConfig(kMinimal, "off");
    WebWiring web(io, c, WebMode::kRun);
    EXPECT_FALSE(web.http_enabled());
    EXPECT_FALSE(web.ring_enabled());
    EXPECT_EQ(web.http_port(), 0);
    const uint8_t packet[4] = {1, 2, 3, 4};
    web.M8Packet(1, packet);
    web.Tick(2, true);
    const ControlReply r = web.SaveRing(json{{"name", "x"}}, 3);
    EXPECT_FALSE(r.ok);
    EXPECT_EQ(r.code, "unavailable");
    json status = {{"run_id", 1}};
    web.AddStatus(status);
    EXPECT_EQ(status, (json{{"run_id", 1}}));
}

// A ring directory that cannot be made is a start-up error naming it, before anything opened.
TEST(WebWiring, ARingInAFolderThatCannotBeMadeIsAStartupError) {
    const fs::path dir = TempDir("blocked");
    std::ofstream(dir / "file") << "x";
    DaemonConfig c = ParseConfig(kMinimal, "ring");
    c.record.ring.enabled = true;
    c.record.ring.dir = (dir / "file" / "ring").string();
    boost::asio::io_context io;
    try {
        WebWiring web(io, c, WebMode::kRun);
        ADD_FAILURE() << "no error for a ring under a regular file";
    } catch (const std::exception& e) {
        EXPECT_NE(std::string(e.what()).find((dir / "file").string()), std::string::npos)
            << e.what();
    }
    fs::remove_all(dir);
}

TEST(WebWiringLive, ThePageMetricsButtonsAndRingOfTheRunningService) {
    const fs::path dir = TempDir("live");
    const sim::LiveConfig lc = test::LoopbackLiveConfig();
    std::vector<json> live;
    DaemonConfig config;
    std::string saved_dir;
    {
        LiveRun run(lc, {}, [&](DaemonConfig& c, sim::LiveServer&) {
            c.server.control_token = kToken;
            c.http.enabled = true;
            c.http.port = 0;
            c.http.control_token = kToken;
            c.record.ring.enabled = true;
            c.record.ring.dir = dir.string();
            c.record.ring.save_on_fault = false;  // a save of our own only
        });
        live = run.Collect(3, std::chrono::seconds(90));
        ASSERT_GE(live.size(), 3u);
        const uint16_t port = run.daemon().http_port();
        ASSERT_NE(port, 0);

        // The JSON status names the build, the page and the ring.
        const json st = run.Status();
        EXPECT_EQ(st["version"], Version());
        EXPECT_EQ(st["build"], Build());
        EXPECT_EQ(st["http"]["port"], port) << st["http"].dump();
        EXPECT_TRUE(st["record"]["ring"].is_object()) << st.dump();
        EXPECT_GE(st["http"]["view"]["views"].get<uint64_t>(), live.size()) << st["http"].dump();

        // The page's status is the same object, with the clients (our subscriber among them).
        const test::HttpReply ps = HttpGet(port, "/api/status");
        ASSERT_EQ(ps.status, 200) << ps.head;
        const json page_status = json::parse(ps.body);
        EXPECT_EQ(page_status["run_id"], st["run_id"]);
        EXPECT_EQ(page_status["version"], Version());
        EXPECT_TRUE(page_status.contains("clients")) << ps.body.substr(0, 300);

        // The page's last cycle and history are the socket's cycles (the run may have gone on
        // by one since: compared by seq).
        const json page_cycle = json::parse(HttpGet(port, "/api/cycle").body);
        ASSERT_TRUE(page_cycle.contains("seq")) << page_cycle.dump().substr(0, 300);
        const uint64_t last_seq = page_cycle["seq"].get<uint64_t>();
        EXPECT_GE(last_seq, live.back()["seq"].get<uint64_t>());
        for (const json& c : live) {
            if (c["seq"] == page_cycle["seq"]) {
                EXPECT_EQ(c["corners_p"], page_cycle["corners_p"]);
                EXPECT_EQ(c["result"], page_cycle["result"]);
            }
        }
        const test::HttpReply view = HttpGet(port, "/api/view");
        ASSERT_EQ(view.status, 200);
        EXPECT_EQ(json::parse(view.body)["seq"].get<uint64_t>(), last_seq);

        // /metrics counts the cycles the status counts, and names the build.
        const std::string m = HttpGet(port, "/metrics").body;
        const json st2 = run.Status();
        const double cycles = MetricSum(m, "hatchd_cycles_total");
        EXPECT_GE(cycles, static_cast<double>(last_seq) - 0.5) << m.substr(0, 2000);
        EXPECT_LE(cycles, st2["pipeline"]["cycles"].get<double>() + 0.5);
        EXPECT_NE(m.find("hatchd_build_info{version=\"" + std::string(Version()) + "\""),
                  std::string::npos);

        // Buttons: refused without the token (403) and with a wrong one; with it, "stop" does
        // what the JSON stop does (the sweep stops and the controller says so).
        EXPECT_EQ(HttpRequest(port, "POST", "/api/actions/stop", "{}").status, 403);
        EXPECT_EQ(HttpRequest(port, "POST", "/api/actions/stop", "{}", "wrong-token-999").status,
                  403);

        // Save the ring under a name through the JSON socket (token-gated there too).
        const auto refused = run.Ask({{"cmd", "save_ring"}, {"name", "t1"}, {"id", 3}});
        ASSERT_TRUE(refused);
        EXPECT_FALSE(refused->value("ok", true)) << refused->dump();
        const auto saved =
            run.Ask({{"cmd", "save_ring"}, {"name", "t1"}, {"token", kToken}, {"id", 4}});
        ASSERT_TRUE(saved);
        ASSERT_TRUE(saved->value("ok", false)) << saved->dump();
        saved_dir = (dir / "saved" / "t1").string();
        EXPECT_TRUE(fs::is_directory(saved_dir)) << saved->dump();
        // A name taken is refused, with the reason.
        const auto again =
            run.Ask({{"cmd", "save_ring"}, {"name", "t1"}, {"token", kToken}, {"id", 5}});
        ASSERT_TRUE(again);
        EXPECT_FALSE(again->value("ok", true)) << again->dump();

        const test::HttpReply stop = HttpRequest(port, "POST", "/api/actions/stop", "{}", kToken);
        EXPECT_EQ(stop.status, 200) << stop.head << "\n" << stop.body;
        config = run.config();
        run.StopDaemon();
    }
    // The saved set, its segments one after the other, is one capture: it replays to the live
    // cycles it holds, bit for bit.
    std::vector<fs::path> segments;
    for (const auto& e : fs::directory_iterator(saved_dir)) {
        segments.push_back(e.path());
    }
    std::sort(segments.begin(), segments.end());
    ASSERT_FALSE(segments.empty());
    const fs::path joined = dir / "joined.pcapng";
    {
        std::ofstream out(joined, std::ios::binary);
        for (const fs::path& s : segments) {
            std::ifstream in(s, std::ios::binary);
            out << in.rdbuf();
        }
    }
    std::vector<json> replayed;
    (void)Replay(config, {joined.string()}, {}, [&](const json& j) { replayed.push_back(j); });
    std::size_t matched = 0;
    for (const json& l : live) {
        for (const json& r : replayed) {
            if (r["scan"]["start"] == l["scan"]["start"]) {
                EXPECT_EQ(r["corners_p"], l["corners_p"]) << "cycle " << l["seq"];
                EXPECT_EQ(r["edges"], l["edges"]) << "cycle " << l["seq"];
                ++matched;
            }
        }
    }
    EXPECT_EQ(matched, live.size()) << replayed.size() << " cycles replayed";
    fs::remove_all(dir);
}

}  // namespace
}  // namespace hatch::daemon
