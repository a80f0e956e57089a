// docs/json-schema/ against what hatchd really sends: the cycle objects `hatchd replay` prints
// for a simulated capture (found, and not found), and every reply a real JsonServer gives, error
// replies of every code it can give included. The requests sent are checked against the request
// schema too. The live daemon's replies (status, stop, inhibit, resume) are checked in
// plc_live_test.cpp.
#include "json_schema.hpp"
#include "json_server.hpp"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <future>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

namespace hatch::daemon {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using test::SchemaSet;

const fs::path kSchemas = fs::path(HATCH_SOURCE_DIR) / "docs/json-schema";

std::string Errors(const std::vector<std::string>& e) {
    std::string s;
    for (const std::string& x : e) {
        s += "\n  " + x;
    }
    return s;
}

TEST(JsonSchema, EverySchemaUsesOnlyCheckedKeywordsAndItsRefsResolve) {
    const SchemaSet set(kSchemas);
    const std::vector<std::string> names = set.names();
    EXPECT_EQ(names, (std::vector<std::string>{"cycle.schema.json", "reply.schema.json",
                                               "request.schema.json"}));
    EXPECT_TRUE(set.Lint().empty()) << Errors(set.Lint());
}

// The validator itself: it must refuse what the schemas forbid.
TEST(JsonSchema, TheValidatorRefusesWhatTheSchemasForbid) {
    const SchemaSet set(kSchemas);
    EXPECT_TRUE(
        set.Validate(json::parse(R"({"cmd":"latest","id":3})"), "request.schema.json").empty());
    EXPECT_FALSE(set.Validate(json::parse(R"({"cmd":"lates"})"), "request.schema.json").empty());
    EXPECT_FALSE(
        set.Validate(json::parse(R"({"cmd":"history","n":-1})"), "request.schema.json").empty());
    EXPECT_FALSE(
        set.Validate(json::parse(R"({"cmd":"set_platform","x_m":1})"), "request.schema.json")
            .empty());
    EXPECT_FALSE(
        set.Validate(json::parse(R"({"cmd":"status","id":[1]})"), "request.schema.json").empty());
    const json err = json::parse(R"({"ok":false,"error":{"code":"busy","message":"m"}})");
    EXPECT_TRUE(set.Validate(err, "reply.schema.json#/$defs/error").empty());
    json bad = err;
    bad["error"]["code"] = "no_such_code";
    EXPECT_FALSE(set.Validate(bad, "reply.schema.json#/$defs/error").empty());
    EXPECT_FALSE(
        set.Validate(json::parse(R"({"ok":true})"), "reply.schema.json#/$defs/latest").empty());
    EXPECT_FALSE(
        set.Validate(json::parse(R"({"type":"cycle","seq":0})"), "cycle.schema.json").empty());
}

// hatchctl's README lists every error code the schema allows, and no other.
TEST(JsonSchema, TheReadmeErrorTableListsEveryCode) {
    std::ifstream in(std::string(HATCH_SOURCE_DIR) + "/tools/hatchctl/README.md");
    std::stringstream ss;
    ss << in.rdbuf();
    const std::string text = ss.str();
    const auto table = text.find("### Error codes");
    ASSERT_NE(table, std::string::npos);
    std::set<std::string> documented;
    std::istringstream lines(text.substr(table, text.find("###", table + 4) - table));
    std::string line;
    while (std::getline(lines, line)) {
        if (line.rfind("| `", 0) == 0) {
            documented.insert(line.substr(3, line.find('`', 3) - 3));
        }
    }
    std::ifstream schema_in(kSchemas / "reply.schema.json");
    const json schema = json::parse(schema_in);
    std::set<std::string> allowed;
    for (const json& c :
         schema["$defs"]["error"]["properties"]["error"]["properties"]["code"]["enum"]) {
        allowed.insert(c.get<std::string>());
    }
    EXPECT_EQ(documented, allowed);
    for (const char* code : {"busy", "failed", "stopped", "timeout", "too_many_clients"}) {
        EXPECT_EQ(documented.count(code), 1U) << code;
    }
}

// ---------------------------------------------------------------- real cycles

std::string Capture(const std::string& cmd) {
    FILE* f = ::popen(cmd.c_str(), "r");
    std::string out;
    if (f == nullptr) {
        return out;
    }
    char buf[65536];
    std::size_t n = 0;
    while ((n = std::fread(buf, 1, sizeof buf, f)) > 0) {
        out.append(buf, n);
    }
    (void)::pclose(f);
    return out;
}

std::vector<json> Lines(const std::string& text) {
    std::vector<json> out;
    std::istringstream in(text);
    std::string line;
    while (std::getline(in, line)) {
        if (!line.empty()) {
            out.push_back(json::parse(line, nullptr, false));
        }
    }
    return out;
}

// The demo scene simulated once, replayed twice: as configured, and with the geofence moved
// where nothing is (every cycle then not found, its result without corners).
class ReplayedCycles : public ::testing::Test {
  protected:
    static void SetUpTestSuite() {
        dir_ = fs::temp_directory_path() / ("hatchd_schema_" + std::to_string(::getpid()));
        fs::create_directories(dir_);
        const std::string d = dir_.string();
        (void)Capture(std::string(HATCH_SIM_BINARY) + " " + HATCH_SOURCE_DIR +
                      "/config/scenes/demo.yaml --out " + d + " 2>/dev/null");
        found_ = Lines(Capture(std::string(HATCHD_BINARY) + " replay --config " + d +
                               "/hatchd.yaml " + d + "/capture.pcapng 2>/dev/null"));
        std::ifstream in(dir_ / "hatchd.yaml");
        std::stringstream ss;
        ss << in.rdbuf();
        std::ofstream(dir_ / "empty.yaml")
            << ss.str() << "\ngeofence: {x_m: [500, 510], y_m: [500, 510], z_m: [1, 2]}\n";
        // The second geofence is a duplicate key: check that it is refused, then write it right.
        const std::string refused = Capture(std::string(HATCHD_BINARY) + " check-config --config " +
                                            d + "/empty.yaml 2>&1");
        duplicate_refused_ = refused.find("duplicate key 'geofence'") != std::string::npos;
        std::string text = ss.str();
        const auto at = text.find("geofence:");
        const auto end = text.find("\n\n", at);
        text.replace(at, end - at, "geofence: {x_m: [500, 510], y_m: [500, 510], z_m: [1, 2]}");
        std::ofstream(dir_ / "empty.yaml") << text;
        not_found_ = Lines(Capture(std::string(HATCHD_BINARY) + " replay --config " + d +
                                   "/empty.yaml " + d + "/capture.pcapng 2>/dev/null"));
    }
    static void TearDownTestSuite() { fs::remove_all(dir_); }

    static inline fs::path dir_;
    static inline std::vector<json> found_;
    static inline std::vector<json> not_found_;
    static inline bool duplicate_refused_ = false;
};

TEST_F(ReplayedCycles, EveryCycleObjectMatchesTheCycleSchema) {
    const SchemaSet set(kSchemas);
    ASSERT_GE(found_.size(), 2U) << "the replay produced no cycles";
    ASSERT_GE(not_found_.size(), 2U);
    EXPECT_TRUE(duplicate_refused_);
    int found = 0, without_answer = 0;
    for (const json& c : found_) {
        EXPECT_TRUE(set.Validate(c, "cycle.schema.json").empty())
            << "seq " << c.value("seq", 0) << Errors(set.Validate(c, "cycle.schema.json"));
        EXPECT_TRUE(set.Validate(c, "reply.schema.json").empty());  // a subscriber's line
        found += c.value("found", false) ? 1 : 0;
    }
    for (const json& c : not_found_) {
        EXPECT_TRUE(set.Validate(c, "cycle.schema.json").empty())
            << Errors(set.Validate(c, "cycle.schema.json"));
        EXPECT_FALSE(c.value("found", true));
        without_answer += c["result"]["source"] == "none" ? 1 : 0;
    }
    EXPECT_GE(found, 2);
    EXPECT_GE(without_answer, 1);
    // One run id for a replay's cycles, another for the next run: a restart shows.
    EXPECT_EQ(found_.front()["run_id"], found_.back()["run_id"]);
    EXPECT_NE(found_.front()["run_id"], not_found_.front()["run_id"]);
    EXPECT_EQ(found_.front()["seq"], 1);
    EXPECT_EQ(not_found_.front()["seq"], 1);
}

// ---------------------------------------------------------------- real replies

class Loop {
  public:
    explicit Loop(const ServerSection& c) : work_(boost::asio::make_work_guard(io_)) {
        server_ = std::make_unique<JsonServer>(io_, c);
    }
    ~Loop() {
        boost::asio::post(io_, [this] { server_->Stop(); });
        work_.reset();
        thread_.join();
    }
    JsonServer& server() { return *server_; }
    void Start() {
        server_->Start();
        thread_ = std::thread([this] { io_.run(); });
    }
    void Publish(const json& cycle) {
        std::promise<void> done;
        boost::asio::post(io_, [&] {
            server_->Publish(cycle);
            done.set_value();
        });
        done.get_future().wait();
    }

  private:
    boost::asio::io_context io_;
    boost::asio::executor_work_guard<boost::asio::io_context::executor_type> work_;
    std::unique_ptr<JsonServer> server_;
    std::thread thread_;
};

class Conn {
  public:
    explicit Conn(uint16_t port) {
        fd_ = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
        sockaddr_in a{};
        a.sin_family = AF_INET;
        a.sin_port = htons(port);
        a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
        EXPECT_EQ(::connect(fd_, reinterpret_cast<sockaddr*>(&a), sizeof a), 0);
    }
    ~Conn() { ::close(fd_); }
    void SendRaw(const std::string& s) {
        EXPECT_EQ(::send(fd_, s.data(), s.size(), MSG_NOSIGNAL), static_cast<ssize_t>(s.size()));
    }
    json Line() {
        while (buf_.find('\n') == std::string::npos) {
            pollfd p{fd_, POLLIN, 0};
            if (::poll(&p, 1, 10000) != 1) {
                ADD_FAILURE() << "no reply";
                return json();
            }
            char chunk[65536];
            const ssize_t n = ::recv(fd_, chunk, sizeof chunk, 0);
            if (n <= 0) {
                ADD_FAILURE() << "closed";
                return json();
            }
            buf_.append(chunk, static_cast<std::size_t>(n));
        }
        const auto nl = buf_.find('\n');
        const json j = json::parse(buf_.substr(0, nl), nullptr, false);
        buf_.erase(0, nl + 1);
        return j;
    }

  private:
    int fd_ = -1;
    std::string buf_;
};

TEST_F(ReplayedCycles, EveryReplyOfARealServerMatchesItsSchema) {
    const SchemaSet set(kSchemas);
    ASSERT_GE(found_.size(), 2U);
    ServerSection cfg;
    cfg.port = 0;
    cfg.control_token = "s3cret";
    cfg.max_line_bytes = 1024;
    cfg.max_requests_per_s = 1000.0;
    Loop loop(cfg);
    loop.server().SetScanHandler([](const json&) {
        ControlReply r;
        r.data = {{"accepted", true}, {"expected_duration_s", 5.0}};
        return r;
    });
    loop.Start();
    for (const json& c : found_) {
        loop.Publish(c);
    }
    Conn conn(loop.server().port());
    // Each request, its reply's $def.
    const std::vector<std::pair<json, std::string>> asks = {
        {{{"cmd", "latest"}, {"id", 1}}, "latest"},
        {{{"cmd", "history"}, {"n", 2}}, "history"},
        {{{"cmd", "status"}, {"id", "s"}}, "status"},
        {{{"cmd", "auth"}, {"token", "s3cret"}}, "auth"},
        {{{"cmd", "scan"}, {"token", "s3cret"}}, "scan"},
        {{{"cmd", "subscribe"}, {"from_seq", 1}}, "subscribe"},
        {{{"cmd", "unsubscribe"}}, "unsubscribe"},
        {{{"cmd", "set_platform"}, {"x_m", 1}, {"y_m", 2}, {"token", "s3cret"}}, "error"},
        {{{"cmd", "stop"}, {"token", "s3cret"}}, "error"},  // no handler: unavailable
        {{{"cmd", "scan"}, {"token", "wrong"}}, "error"},
        {{{"cmd", "no_such"}}, "error"},
        {{{"cmd", "history"}, {"n", "two"}}, "error"},
    };
    for (const auto& [request, def] : asks) {
        EXPECT_TRUE(set.Validate(request, "request.schema.json").empty() || def == "error")
            << request.dump() << Errors(set.Validate(request, "request.schema.json"));
        conn.SendRaw(request.dump() + "\n");
        json reply = conn.Line();
        // subscribe's replayed cycles follow its reply.
        while (reply.value("type", "") == "cycle") {
            EXPECT_TRUE(set.Validate(reply, "cycle.schema.json").empty());
            reply = conn.Line();
        }
        const std::string ref = "reply.schema.json#/$defs/" + def;
        EXPECT_TRUE(set.Validate(reply, ref).empty())
            << request.dump() << " -> " << reply.dump().substr(0, 300)
            << Errors(set.Validate(reply, ref));
        EXPECT_TRUE(set.Validate(reply, "reply.schema.json").empty()) << reply.dump();
    }
    // Error codes the parser and the limits give.
    for (const std::string& raw :
         {std::string("not json\n"), std::string("[1]\n"),
          std::string("{\"cmd\":\"st\xC3\x28\"}\n"), std::string(2000, 'x') + "\n"}) {
        conn.SendRaw(raw);
        const json reply = conn.Line();
        EXPECT_TRUE(set.Validate(reply, "reply.schema.json#/$defs/error").empty())
            << reply.dump() << Errors(set.Validate(reply, "reply.schema.json#/$defs/error"));
    }
}

}  // namespace
}  // namespace hatch::daemon
