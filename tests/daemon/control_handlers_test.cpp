// The control commands against the real parts they drive: a ScanController fed PT samples by
// hand, a ScanEngine fed the box hatch of box_traffic.hpp (known corners), the page's wiring with
// the page and the ring off. The loop's clock is the test's own; what the handlers hand to the
// poller and the PLC's registers is kept and counted.
#include "control_handlers.hpp"

#include "box_traffic.hpp"
#include "cycle_json.hpp"
#include "test_dir.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <memory>
#include <numbers>
#include <optional>
#include <string>
#include <vector>

namespace hatch::daemon {
namespace {

using nlohmann::json;
using plc::CommandResult;

constexpr int64_t kMs = 1'000'000;

class FakePeer final : public CommandPeer {
  public:
    void Send(JsonLine line) override {
        replies.push_back(json::parse(line->substr(0, line->size() - 1)));
    }
    void SetSubscribed(bool) override {}
    std::size_t QueuedLines() const override { return 0; }
    bool Authenticated() const override { return false; }
    const std::string& Address() const override { return address; }

    std::vector<json> replies;
    std::string address = "192.0.2.7:5000";  // only a string in the log: nothing connects
};

// The daemon's parts as live.cpp builds them, minus the sockets and the poller.
class Rig {
  public:
    explicit Rig(DaemonConfig config) : cfg(std::move(config)) {
        ScanEngineConfig e = test::Config();  // the box scene's mount and fence
        e.T_W_P = cfg.PlatformTransform();
        engine =
            std::make_unique<ScanEngine>(e, [this](const CycleResult& r, const CycleContext& c) {
                results.push_back(r);
                contexts.push_back(c);
                control->OnCycle(r, results.size());
            });
        controller = std::make_unique<ScanController>(cfg.pt.registers, cfg.scan, cfg.pt.commander,
                                                      cfg.pt.poller.stale_after_ns);
        web = std::make_unique<WebWiring>(io, cfg, WebMode::kRun);
        control = std::make_unique<ControlHandlers>(
            cfg, *engine, *controller, *web, warn,
            ControlHooks{[this] { return now_ns; },
                         [this](std::optional<pt::PtCommand> c) {
                             ++submits;
                             if (c) {
                                 commands.push_back(std::move(*c));
                             }
                         },
                         [this] { ++plc_publishes; }});
    }

    // A fresh PT sample at the start pose: the controller may command sweeps.
    void PtAlive() {
        now_ns += 20 * kMs;
        (void)controller->OnSample(pt::PtSample{now_ns, 0.0, cfg.scan.from_deg * test::kDeg, 0, 0});
    }

    DaemonConfig cfg;
    boost::asio::io_context io;
    WarnLimiter warn{10.0};
    int64_t now_ns = 1'700'000'000'000'000'000;
    std::unique_ptr<ScanEngine> engine;
    std::unique_ptr<ScanController> controller;
    std::unique_ptr<WebWiring> web;
    std::unique_ptr<ControlHandlers> control;
    std::vector<CycleResult> results;
    std::vector<CycleContext> contexts;
    std::vector<pt::PtCommand> commands;
    int submits = 0;
    int plc_publishes = 0;
};

DaemonConfig JsonPlatform() {
    DaemonConfig c;
    c.world.platform_source = PlatformSource::kJson;
    c.world.platform_xyz_m = {1.0, 2.0, 3.0};
    c.world.yaw_deg = 0.0;
    return c;
}

DaemonConfig CommandTrigger() {
    DaemonConfig c;
    c.scan.trigger = ScanTrigger::kCommand;
    return c;
}

const std::vector<test::Event>& Traffic() {
    static const std::vector<test::Event> ev = test::MakeTraffic(test::BoxScene{});
    return ev;
}

TEST(ControlHandlers, SetPlatformMovesTheNextScanAndLeavesTheLoadedConfigAsItWas) {
    Rig rig(JsonPlatform());
    // Between the two sweeps of the traffic (after the first cycle): the crane moved to
    // (20, −5) and turned by 90°; z is not given and stays the loaded one.
    PlatformUpdate moved;
    moved.x_m = 20.0;
    moved.y_m = -5.0;
    moved.yaw_deg = 90.0;
    std::optional<ControlReply> reply;
    test::FeedAll(*rig.engine, Traffic(), [&](const test::Event&, ScanEngine&) {
        if (rig.results.size() == 1 && !reply) {
            reply = rig.control->SetPlatform(moved);
        }
        return false;
    });
    ASSERT_TRUE(reply);
    EXPECT_TRUE(reply->ok);
    EXPECT_EQ(reply->data, json({{"platform_xyz_m", {20.0, -5.0, 3.0}}, {"yaw_deg", 90.0}}));

    ASSERT_EQ(rig.contexts.size(), 2U);
    EXPECT_EQ(rig.contexts[0].T_W_P.t_WP_m, Eigen::Vector3d(1.0, 2.0, 3.0));
    EXPECT_EQ(rig.contexts[0].T_W_P.yaw_rad, 0.0);
    EXPECT_EQ(rig.contexts[1].T_W_P.t_WP_m, Eigen::Vector3d(20.0, -5.0, 3.0));
    EXPECT_DOUBLE_EQ(rig.contexts[1].T_W_P.yaw_rad, std::numbers::pi / 2);
    // The second scan's corners in W: the box's corners in P turned by 90° and shifted.
    ASSERT_TRUE(rig.results[1].found) << rig.results[1].reason;
    const json cycle = CycleToJson(rig.results[1], rig.contexts[1]);
    const test::BoxScene box;
    for (std::size_t k = 0; k < 4; ++k) {
        const Corner& c = rig.results[1].corners[k];
        const double x_p = c.a == Side::kXMin ? box.x0 : box.x1;
        const double y_p = c.b == Side::kYMin ? box.y0 : box.y1;
        EXPECT_NEAR(cycle["corners_w"][k][0].get<double>(), 20.0 - y_p, 0.15);
        EXPECT_NEAR(cycle["corners_w"][k][1].get<double>(), -5.0 + x_p, 0.15);
    }

    // The config is as loaded; the pose is held beside it.
    EXPECT_EQ(rig.cfg.world.platform_xyz_m, Eigen::Vector3d(1.0, 2.0, 3.0));
    EXPECT_EQ(rig.cfg.world.yaw_deg, 0.0);
    EXPECT_EQ(rig.control->platform().xyz_m, Eigen::Vector3d(20.0, -5.0, 3.0));
    EXPECT_EQ(rig.control->platform().yaw_deg, 90.0);

    // A z given is taken; a yaw not given stays the last one set.
    PlatformUpdate up;
    up.x_m = 21.0;
    up.y_m = -6.0;
    up.z_m = 0.5;
    EXPECT_EQ(rig.control->SetPlatform(up).data,
              json({{"platform_xyz_m", {21.0, -6.0, 0.5}}, {"yaw_deg", 90.0}}));
}

TEST(ControlHandlers, SetPlatformIsRefusedUnlessTheSourceIsJson) {
    for (const PlatformSource source : {PlatformSource::kStatic, PlatformSource::kModbus}) {
        DaemonConfig c = JsonPlatform();
        c.world.platform_source = source;
        Rig rig(c);
        PlatformUpdate u;
        u.x_m = 20.0;
        u.y_m = -5.0;
        const ControlReply r = rig.control->SetPlatform(u);
        EXPECT_FALSE(r.ok);
        EXPECT_EQ(r.code, "unavailable");
        EXPECT_NE(r.message.find("world.platform.source"), std::string::npos) << r.message;
        EXPECT_EQ(rig.control->platform().xyz_m, Eigen::Vector3d(1.0, 2.0, 3.0));
        // The scan still ends in the loaded pose.
        test::FeedAll(*rig.engine, Traffic());
        ASSERT_FALSE(rig.contexts.empty());
        EXPECT_EQ(rig.contexts.back().T_W_P.t_WP_m, Eigen::Vector3d(1.0, 2.0, 3.0));
    }
}

TEST(ControlHandlers, BadSetPlatformArgumentsAreRefusedNamingTheArgumentAndChangeNothing) {
    // Registered with the dispatcher as live.cpp registers it.
    Rig rig(JsonPlatform());
    ServerSection server;
    JsonServerStats stats;
    CommandDispatcher dispatcher(server, stats);
    dispatcher.SetPlatformHandler(
        [&rig](const PlatformUpdate& u) { return rig.control->SetPlatform(u); });
    FakePeer peer;
    struct Case {
        json request;
        std::string names;
    };
    const std::vector<Case> cases = {
        {{{"cmd", "set_platform"}, {"y_m", 2.0}}, "x_m"},
        {{{"cmd", "set_platform"}, {"x_m", "1"}, {"y_m", 2.0}}, "x_m"},
        {{{"cmd", "set_platform"}, {"x_m", 1.0}}, "y_m"},
        {{{"cmd", "set_platform"}, {"x_m", 1.0}, {"y_m", 2.0}, {"yaw_deg", true}}, "yaw_deg"},
    };
    for (const Case& c : cases) {
        dispatcher.Dispatch(peer, "set_platform", c.request, json());
        ASSERT_FALSE(peer.replies.empty());
        const json& r = peer.replies.back();
        EXPECT_EQ(r["ok"], false) << c.request;
        EXPECT_NE(r["error"]["message"].get<std::string>().find(c.names), std::string::npos) << r;
    }
    EXPECT_EQ(rig.control->platform().xyz_m, Eigen::Vector3d(1.0, 2.0, 3.0));
    // A good one goes through to the handlers.
    dispatcher.Dispatch(peer, "set_platform", {{"cmd", "set_platform"}, {"x_m", 4}, {"y_m", 5}},
                        json());
    EXPECT_EQ(peer.replies.back()["ok"], true) << peer.replies.back();
    EXPECT_EQ(rig.control->platform().xyz_m, Eigen::Vector3d(4.0, 5.0, 3.0));
}

TEST(ControlHandlers, AScanWhileASweepRunsIsRefusedWithItsReason) {
    Rig rig(CommandTrigger());
    // No PT sample yet: nothing can be commanded.
    ControlReply r = rig.control->Scan();
    EXPECT_FALSE(r.ok);
    EXPECT_EQ(r.code, "unavailable");
    EXPECT_TRUE(rig.commands.empty());

    rig.PtAlive();
    r = rig.control->Scan();
    ASSERT_TRUE(r.ok) << r.code << ": " << r.message;
    // scan: −5° → 40° at 8 deg/s.
    EXPECT_EQ(r.data, json({{"accepted", true}, {"expected_duration_s", 45.0 / 8.0}}));
    ASSERT_EQ(rig.commands.size(), 1U);  // the sweep's writes went to the poller

    r = rig.control->Scan();
    EXPECT_FALSE(r.ok);
    EXPECT_EQ(r.code, "busy");
    EXPECT_EQ(r.message, "a sweep is running");
    EXPECT_EQ(rig.commands.size(), 1U);
}

TEST(ControlHandlers, StopParksAndHoldsUntilResume) {
    Rig rig(CommandTrigger());
    rig.PtAlive();
    ASSERT_TRUE(rig.control->Scan().ok);
    const int published = rig.plc_publishes;
    ControlReply r = rig.control->Stop();
    ASSERT_TRUE(r.ok) << r.message;
    EXPECT_EQ(
        r.data,
        json({{"state", "stopped"}, {"stopped", true}, {"inhibited", false}, {"parking", true}}));
    EXPECT_EQ(rig.commands.size(), 2U);  // the sweep, then the park
    EXPECT_EQ(rig.plc_publishes, published + 1);

    rig.PtAlive();
    r = rig.control->Scan();
    EXPECT_FALSE(r.ok);
    EXPECT_EQ(r.code, "stopped");

    r = rig.control->Inhibit();
    EXPECT_EQ(r.data["inhibited"], true);
    r = rig.control->Resume();
    EXPECT_EQ(r.data["stopped"], false);
    EXPECT_EQ(r.data["inhibited"], false);
    EXPECT_EQ(rig.plc_publishes, published + 3);
    rig.PtAlive();
    EXPECT_TRUE(rig.control->Scan().ok);
}

TEST(ControlHandlers, ThePlcCommandWordDoesWhatItsBitsSayAndAnswersTheFirstFailure) {
    Rig rig(CommandTrigger());
    const auto cmd = [](uint16_t seq, unsigned bits) {
        return PlcCommand{seq, static_cast<uint16_t>(bits)};
    };
    // Unknown bits: bad, and not even the inhibit is applied.
    EXPECT_EQ(rig.control->OnPlcCommand(cmd(1, 0x8000U | plc::kCmdInhibit)),
              CommandResult::kBadCommand);
    EXPECT_FALSE(rig.controller->inhibited());

    // A scan without PT samples: unavailable; then one accepted, then busy.
    EXPECT_EQ(rig.control->OnPlcCommand(cmd(2, plc::kCmdScan)), CommandResult::kUnavailable);
    rig.PtAlive();
    EXPECT_EQ(rig.control->OnPlcCommand(cmd(3, plc::kCmdScan)), CommandResult::kOk);
    EXPECT_EQ(rig.control->OnPlcCommand(cmd(4, plc::kCmdScan)), CommandResult::kBusy);

    // Stop (with inhibit held): parked, latched; a scan is refused as stopped until ack.
    EXPECT_EQ(rig.control->OnPlcCommand(cmd(5, plc::kCmdStop | plc::kCmdInhibit)),
              CommandResult::kOk);
    EXPECT_TRUE(rig.controller->stopped());
    EXPECT_TRUE(rig.controller->inhibited());
    rig.PtAlive();
    EXPECT_EQ(rig.control->OnPlcCommand(cmd(6, plc::kCmdScan)), CommandResult::kStopped);
    EXPECT_FALSE(rig.controller->inhibited());  // the inhibit is a level: this word has none
    EXPECT_EQ(rig.control->OnPlcCommand(cmd(7, plc::kCmdAck | plc::kCmdScan)), CommandResult::kOk);
    EXPECT_FALSE(rig.controller->stopped());

    // The ring is off: a save is unavailable, after the scan's own result.
    rig.PtAlive();
    EXPECT_EQ(rig.control->OnPlcCommand(cmd(8, plc::kCmdSaveRing)), CommandResult::kUnavailable);
}

TEST(ControlHandlers, DebugImagesNeedADirAndWaitForTheNextCycleWhenNoneIsHeld) {
    {
        Rig rig(DaemonConfig{});
        const ControlReply r = rig.control->DebugImages();
        EXPECT_FALSE(r.ok);
        EXPECT_EQ(r.code, "unavailable");
        EXPECT_EQ(r.message, "log.debug_dir is not set");
    }
    const hatch::test::TestDir dir("hatch_control_debug_");
    DaemonConfig c;
    c.log.debug_dir = dir.dir.string();
    Rig rig(c);
    ControlReply r = rig.control->DebugImages();  // no cycle yet: armed for the next
    ASSERT_TRUE(r.ok);
    EXPECT_EQ(r.data, json({{"written", false}, {"armed", true}, {"dir", dir.dir.string()}}));
    test::FeedAll(*rig.engine, Traffic());
    ASSERT_EQ(rig.results.size(), 2U);
    // The armed request wrote the first cycle's images only.
    EXPECT_EQ(rig.control->debug_images_written(), 1U);
    const auto count = [&](const std::string& prefix) {
        int n = 0;
        for (const auto& f : std::filesystem::directory_iterator(dir.dir)) {
            n += f.path().filename().string().rfind(prefix, 0) == 0 ? 1 : 0;
        }
        return n;
    };
    EXPECT_GT(count("cycle_1"), 0);
    EXPECT_EQ(count("cycle_2"), 0);
    // Now the last cycle is held: written at once, named by its seq.
    r = rig.control->DebugImages();
    ASSERT_TRUE(r.ok) << r.message;
    EXPECT_EQ(r.data["written"], true);
    EXPECT_EQ(r.data["seq"], 2);
    EXPECT_EQ(r.data["files"].size(), static_cast<std::size_t>(count("cycle_2")));
    EXPECT_GT(count("cycle_2"), 0);
    EXPECT_EQ(rig.control->debug_images_written(), 2U);
    EXPECT_EQ(rig.control->debug_images_failed(), 0U);
}

TEST(ControlHandlers, SaveRingWithTheRingOffIsUnavailable) {
    Rig rig(DaemonConfig{});
    const ControlReply r = rig.control->SaveRing(json::object());
    EXPECT_FALSE(r.ok);
    EXPECT_EQ(r.code, "unavailable");
}

}  // namespace
}  // namespace hatch::daemon
