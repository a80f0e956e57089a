// The JSON socket's commands without a socket: a peer that keeps what it is sent.
#include "json_commands.hpp"

#include <gtest/gtest.h>

#include <stdexcept>
#include <string>
#include <vector>

namespace hatch::daemon {
namespace {

using nlohmann::json;

class FakePeer final : public CommandPeer {
  public:
    void Send(JsonLine line) override {
        ASSERT_FALSE(line->empty());
        EXPECT_EQ(line->back(), '\n');  // one line, one object
        sent.push_back(json::parse(line->substr(0, line->size() - 1)));
    }
    void SetSubscribed(bool on) override { subscribed = on; }
    std::size_t QueuedLines() const override { return queued; }
    bool Authenticated() const override { return authenticated; }
    const std::string& Address() const override { return address; }

    std::vector<json> sent;
    bool subscribed = false;
    std::size_t queued = 0;
    bool authenticated = false;
    std::string address = "192.0.2.7:5000";  // only a string in the log: nothing connects
};

struct Commands {
    explicit Commands(ServerSection c = {}) : config(std::move(c)), dispatcher(config, stats) {}
    json Ask(const json& request, FakePeer& peer) {
        const std::size_t before = peer.sent.size();
        dispatcher.Dispatch(peer, request.value("cmd", std::string()), request,
                            request.value("id", json()));
        // One reply to every request, first (a subscribe's replayed cycles follow it).
        EXPECT_GT(peer.sent.size(), before) << "no reply";
        return peer.sent.size() > before ? peer.sent[before] : json();
    }
    ServerSection config;
    JsonServerStats stats;
    CommandDispatcher dispatcher;
};

TEST(CommandDispatcher, LatestIsNullUntilACycleAndThenTheNewestWithTheRequestsId) {
    Commands c;
    FakePeer peer;
    json r = c.Ask({{"cmd", "latest"}, {"id", 7}}, peer);
    EXPECT_EQ(r, json({{"ok", true}, {"id", 7}, {"cycle", nullptr}}));
    (void)c.dispatcher.Remember({{"seq", 1}, {"found", false}});
    (void)c.dispatcher.Remember({{"seq", 2}, {"found", true}});
    r = c.Ask({{"cmd", "latest"}, {"id", "a"}}, peer);
    EXPECT_EQ(r["id"], "a");
    EXPECT_EQ(r["cycle"], json({{"seq", 2}, {"found", true}}));
}

TEST(CommandDispatcher, CyclesAreNumberedAfterTheLastSeqAndTheHistoryIsBounded) {
    ServerSection config;
    config.history_cycles = 3;
    Commands c(config);
    (void)c.dispatcher.Remember({{"found", true}});  // no seq: the first is 0
    (void)c.dispatcher.Remember({{"seq", uint64_t{40}}});
    (void)c.dispatcher.Remember({{"seq", 41}});      // a signed int counts too
    (void)c.dispatcher.Remember({{"seq", -3}});      // negative: not a seq, follows 41
    (void)c.dispatcher.Remember({{"found", true}});  // follows 41
    (void)c.dispatcher.Remember({{"seq", "x"}});     // not a count: follows too
    (void)c.dispatcher.Remember(json::array());      // not an object: still numbered
    std::vector<uint64_t> seqs;
    for (const auto& held : c.dispatcher.history()) {
        seqs.push_back(held.seq);
    }
    EXPECT_EQ(seqs, (std::vector<uint64_t>{43, 44, 45}));
    EXPECT_EQ(c.stats.published, 7U);
}

TEST(CommandDispatcher, HistoryGivesTheLastNInOrderAndRefusesABadN) {
    Commands c;
    for (int i = 0; i < 5; ++i) {
        (void)c.dispatcher.Remember({{"seq", i}});
    }
    FakePeer peer;
    json r = c.Ask({{"cmd", "history"}, {"n", 2}}, peer);
    EXPECT_EQ(r["count"], 2);
    EXPECT_EQ(r["cycles"], json::parse(R"([{"seq":3},{"seq":4}])"));
    r = c.Ask({{"cmd", "history"}}, peer);
    EXPECT_EQ(r["count"], 5);
    r = c.Ask({{"cmd", "history"}, {"n", 99}}, peer);
    EXPECT_EQ(r["count"], 5);  // as many as there are
    r = c.Ask({{"cmd", "history"}, {"n", -1}}, peer);
    EXPECT_EQ(r["ok"], false);
    EXPECT_EQ(r["error"]["code"], "bad_request");
    EXPECT_EQ(c.stats.errors["bad_request"], 1U);
}

TEST(CommandDispatcher, SubscribeReplaysFromSeqAsFarAsTheQueueHasRoomNewestKept) {
    ServerSection config;
    config.client_queue_lines = 5;
    Commands c(config);
    for (int i = 10; i < 16; ++i) {
        (void)c.dispatcher.Remember({{"seq", i}});
    }
    FakePeer peer;
    peer.queued = 1;  // room: 5 lines, one queued, one for the reply: 3 cycles
    const json r = c.Ask({{"cmd", "subscribe"}, {"from_seq", 11}}, peer);
    EXPECT_TRUE(peer.subscribed);
    EXPECT_EQ(r["replayed"], 3);
    EXPECT_EQ(r["first_seq"], 13);
    ASSERT_EQ(peer.sent.size(), 4U);
    EXPECT_EQ(peer.sent[1]["seq"], 13);
    EXPECT_EQ(peer.sent[3]["seq"], 15);

    FakePeer fresh;  // no from_seq: nothing replayed, first_seq null
    const json plain = c.Ask({{"cmd", "subscribe"}}, fresh);
    EXPECT_EQ(plain["replayed"], 0);
    EXPECT_TRUE(plain["first_seq"].is_null());
    (void)c.Ask({{"cmd", "unsubscribe"}}, fresh);
    EXPECT_FALSE(fresh.subscribed);
}

TEST(CommandDispatcher, StatusMergesTheProviderWithTheClientsAndAThrowingOneIsInternal) {
    Commands c;
    c.dispatcher.SetClientsProvider([] { return json{{"connected", 3}}; });
    FakePeer peer;
    c.dispatcher.SetStatusProvider([] { return json{{"cycles", 12}}; });
    json r = c.Ask({{"cmd", "status"}}, peer);
    EXPECT_EQ(r["status"]["cycles"], 12);
    EXPECT_EQ(r["status"]["clients"]["connected"], 3);
    c.dispatcher.SetStatusProvider([] { return json("running"); });
    r = c.Ask({{"cmd", "status"}}, peer);
    EXPECT_EQ(r["status"]["daemon"], "running");
    c.dispatcher.SetStatusProvider([]() -> json { throw std::runtime_error("no engine"); });
    r = c.Ask({{"cmd", "status"}}, peer);
    EXPECT_EQ(r["error"]["code"], "internal");
    EXPECT_NE(r["error"]["message"].get<std::string>().find("no engine"), std::string::npos);
}

TEST(CommandDispatcher, ControlsAnswerUnavailableFailedInternalOrTheirDataButNeverOkOrId) {
    Commands c;
    FakePeer peer;
    EXPECT_EQ(c.Ask({{"cmd", "scan"}}, peer)["error"]["code"], "unavailable");
    c.dispatcher.SetScanHandler([](const json& req) {
        if (req.value("action", "") == "stop") {
            return ControlReply{false, "busy", "a scan is running", json::object()};
        }
        if (req.value("action", "") == "boom") {
            throw std::runtime_error("lost the PT");
        }
        return ControlReply{true, "", "", {{"started", true}, {"ok", false}, {"id", 99}}};
    });
    json r = c.Ask({{"cmd", "scan"}, {"id", 1}}, peer);
    EXPECT_EQ(r, json({{"ok", true}, {"id", 1}, {"started", true}}));
    r = c.Ask({{"cmd", "scan"}, {"action", "stop"}}, peer);
    EXPECT_EQ(r["error"], json({{"code", "busy"}, {"message", "a scan is running"}}));
    r = c.Ask({{"cmd", "scan"}, {"action", "boom"}}, peer);
    EXPECT_EQ(r["error"], json({{"code", "internal"}, {"message", "lost the PT"}}));
    EXPECT_EQ(c.stats.errors["unavailable"], 1U);
    EXPECT_EQ(c.stats.errors["busy"], 1U);
    EXPECT_EQ(c.stats.errors["internal"], 1U);
}

TEST(CommandDispatcher, SetPlatformHandsOnTheValidatedUpdate) {
    Commands c;
    FakePeer peer;
    PlatformUpdate got;
    c.dispatcher.SetPlatformHandler([&](const PlatformUpdate& u) {
        got = u;
        return ControlReply{};
    });
    EXPECT_EQ(c.Ask({{"cmd", "set_platform"}, {"x_m", 1.5}}, peer)["error"]["code"],
              "bad_request");  // y_m missing
    EXPECT_EQ(
        c.Ask({{"cmd", "set_platform"}, {"x_m", 1.5}, {"y_m", -2.0}, {"yaw_deg", 90}}, peer)["ok"],
        true);
    EXPECT_DOUBLE_EQ(got.x_m, 1.5);
    EXPECT_DOUBLE_EQ(got.y_m, -2.0);
    EXPECT_FALSE(got.z_m.has_value());
    ASSERT_TRUE(got.yaw_deg.has_value());
    EXPECT_DOUBLE_EQ(*got.yaw_deg, 90.0);
}

TEST(CommandDispatcher, WithATokenConfiguredControlsNeedItAndARefusalIsReported) {
    ServerSection config;
    config.control_token = "s3cret";
    Commands c(config);
    std::vector<std::string> refused;
    c.dispatcher.SetAuthFailedHandler([&](const std::string& peer, const std::string& cmd) {
        refused.push_back(peer + " " + cmd);
    });
    int scans = 0;
    c.dispatcher.SetScanHandler([&](const json&) {
        ++scans;
        return ControlReply{};
    });
    FakePeer peer;
    EXPECT_EQ(c.Ask({{"cmd", "scan"}}, peer)["error"]["code"], "unauthorized");
    EXPECT_EQ(refused, std::vector<std::string>{"192.0.2.7:5000 scan"});
    EXPECT_EQ(c.Ask({{"cmd", "scan"}, {"token", "s3cret"}}, peer)["ok"], true);
    EXPECT_EQ(scans, 1);
    EXPECT_TRUE(c.dispatcher.TokenMatches({{"token", "s3cret"}}));
    EXPECT_FALSE(c.dispatcher.TokenMatches({{"token", "s3cre"}}));
    EXPECT_FALSE(c.dispatcher.TokenMatches({{"token", 5}}));
    // `auth` says whether this connection showed the token.
    EXPECT_EQ(c.Ask({{"cmd", "auth"}}, peer)["error"]["code"], "unauthorized");
    peer.authenticated = true;
    EXPECT_EQ(c.Ask({{"cmd", "auth"}}, peer)["authenticated"], true);
}

TEST(CommandDispatcher, WithoutATokenControlsAreOpenAndAuthIsUnavailable) {
    Commands c;
    FakePeer peer;
    EXPECT_FALSE(c.dispatcher.TokenMatches({{"token", ""}}));  // none configured: nothing matches
    c.dispatcher.SetScanHandler([](const json&) { return ControlReply{}; });
    EXPECT_EQ(c.Ask({{"cmd", "scan"}}, peer)["ok"], true);
    EXPECT_EQ(c.Ask({{"cmd", "auth"}}, peer)["error"]["code"], "unavailable");
}

TEST(CommandDispatcher, ExtraCommandsRunTheirHandlerAndBuiltInNamesCannotBeTaken) {
    ServerSection config;
    config.control_token = "t";
    Commands c(config);
    c.dispatcher.SetCommandHandler(
        "echo",
        [](const json& req) {
            return ControlReply{true, "", "", {{"n", req["n"]}}};
        },
        false);
    c.dispatcher.SetCommandHandler(
        "debug_images", [](const json&) { return ControlReply{}; }, true);
    FakePeer peer;
    EXPECT_EQ(c.Ask({{"cmd", "echo"}, {"n", 4}}, peer)["n"], 4);
    EXPECT_EQ(c.Ask({{"cmd", "debug_images"}}, peer)["error"]["code"], "unauthorized");
    EXPECT_EQ(c.Ask({{"cmd", "debug_images"}, {"token", "t"}}, peer)["ok"], true);
    EXPECT_EQ(c.Ask({{"cmd", "nope"}}, peer)["error"]["code"], "unknown_cmd");
    const auto ok = [](const json&) { return ControlReply{}; };
    EXPECT_THROW(c.dispatcher.SetCommandHandler("status", ok, false), std::invalid_argument);
    EXPECT_THROW(c.dispatcher.SetCommandHandler("", ok, false), std::invalid_argument);
    EXPECT_THROW(c.dispatcher.SetCommandHandler("x", CommandHandler(), false),
                 std::invalid_argument);
}

TEST(ConstantTimeEquals, SameBytesAndLengthOnly) {
    EXPECT_TRUE(ConstantTimeEquals("", ""));
    EXPECT_TRUE(ConstantTimeEquals("s3cret", "s3cret"));
    EXPECT_FALSE(ConstantTimeEquals("s3cret", "s3creT"));
    EXPECT_FALSE(ConstantTimeEquals("s3cret", "s3cret!"));
    EXPECT_FALSE(ConstantTimeEquals("s3cret", ""));
    EXPECT_FALSE(ConstantTimeEquals(std::string("a\0b", 3), "a"));
}

}  // namespace
}  // namespace hatch::daemon
