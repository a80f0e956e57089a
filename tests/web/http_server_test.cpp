// The HTTP server against a real client on loopback (tests/web/http_probe.py: Python's
// http.client, and a raw socket for what it will not send): every endpoint, every refusal, and
// clients that send garbage, trickle their headers, overflow the limits or stop reading.
#include "http_server.hpp"

#include "child_process.hpp"

#include <gtest/gtest.h>

#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <boost/asio.hpp>

#include <atomic>
#include <filesystem>
#include <fstream>
#include <future>
#include <thread>

namespace hatch::daemon::web {
namespace {

namespace asio = boost::asio;
namespace fs = std::filesystem;
using nlohmann::json;

constexpr const char* kToken = "s3cret-token-for-tests";

struct Server : ::testing::Test {
    void SetUp() override {
        dir_ = fs::temp_directory_path() /
               ("hatch_http_" + std::to_string(::getpid()) + "_" +
                ::testing::UnitTest::GetInstance()->current_test_info()->name());
        fs::create_directories(dir_ / "static" / "sub");
        std::ofstream(dir_ / "static" / "index.html") << "<!doctype html><title>hatchd</title>";
        std::ofstream(dir_ / "static" / "app.js") << "console.log(1);";
        std::ofstream(dir_ / "static" / "sub" / "style.css") << "body{}";
        std::ofstream(dir_ / "secret.txt") << "not for the web";
        fs::create_symlink(dir_ / "secret.txt", dir_ / "static" / "link.txt");
        config_.static_dir = (dir_ / "static").string();
        config_.port = 0;
        config_.control_token = kToken;
        config_.request_timeout_s = 1.0;
        config_.write_timeout_s = 2.0;
    }
    void TearDown() override {
        StopServer();
        fs::remove_all(dir_);
    }

    void StartServer() {
        server_ = std::make_unique<HttpServer>(io_, config_);
        server_->SetJsonProvider("status", [] { return json{{"state", "sweeping"}, {"n", 3}}; });
        server_->SetMetricsProvider([] { return std::string("# TYPE up gauge\nup 1\n"); });
        server_->SetAction("scan", [this](const json& body) {
            ++scans_;
            last_body_ = body;
            return ActionReply{true, "", "", {{"accepted", true}}};
        });
        server_->SetAction("stop", [](const json&) {
            return ActionReply{false, "stopped", "already stopped", json::object()};
        });
        server_->Start();
        port_ = server_->port();
        thread_ = std::thread([this] {
            auto guard = asio::make_work_guard(io_);
            io_.run();
        });
    }
    // Runs fn on the server's loop and waits for it: the server is single-threaded.
    template <typename Fn>
    auto OnLoop(Fn fn) {
        std::packaged_task<decltype(fn())()> task(std::move(fn));
        auto f = task.get_future();
        asio::post(io_, [&task] { task(); });
        return f.get();
    }
    void StopServer() {
        if (!thread_.joinable()) {
            return;
        }
        OnLoop([this] {
            server_->Stop();
            io_.stop();
            return 0;
        });
        thread_.join();
        server_.reset();
    }
    HttpServerStats Stats() {
        return OnLoop([this] { return server_->stats(); });
    }

    std::vector<std::string> ProbeArgs(const std::vector<std::string>& args,
                                       const std::string& host = "127.0.0.1") {
        std::vector<std::string> argv = {
            PYTHON3,  std::string(HATCH_WEB_TEST_DIR) + "/http_probe.py",
            "--host", host,
            "--port", std::to_string(port_)};
        argv.insert(argv.end(), args.begin(), args.end());
        return argv;
    }
    // Runs the probe to its end; its last line as JSON.
    json Probe(const std::vector<std::string>& args, const std::string& host = "127.0.0.1") {
        test::ChildProcess p(ProbeArgs(args, host));
        const std::vector<std::string> lines = p.ReadAll();
        EXPECT_EQ(p.Wait(), 0);
        if (lines.empty()) {
            ADD_FAILURE() << "the probe printed nothing";
            return json();
        }
        return json::parse(lines.back());
    }
    json Get(const std::string& path, const std::vector<std::string>& headers = {}) {
        std::vector<std::string> args = {"request", "GET", path};
        for (const std::string& h : headers) {
            args.insert(args.end(), {"--header", h});
        }
        return Probe(args);
    }
    json Post(const std::string& path,
              const std::string& body,
              const std::vector<std::string>& headers = {}) {
        std::vector<std::string> args = {"request", "POST", path, "--body", body};
        for (const std::string& h : headers) {
            args.insert(args.end(), {"--header", h});
        }
        return Probe(args);
    }

    fs::path dir_;
    HttpConfig config_;
    asio::io_context io_;
    std::unique_ptr<HttpServer> server_;
    std::thread thread_;
    uint16_t port_ = 0;
    std::atomic<int> scans_{0};
    json last_body_;
};

TEST_F(Server, ServesTheStaticFolderAndNothingOutsideIt) {
    StartServer();
    json r = Get("/");
    EXPECT_EQ(r["status"], 200);
    EXPECT_EQ(r["headers"]["content-type"], "text/html; charset=utf-8");
    EXPECT_EQ(r["body"], "<!doctype html><title>hatchd</title>");
    EXPECT_NE(r["headers"]["content-security-policy"].get<std::string>().find("default-src 'self'"),
              std::string::npos);
    r = Get("/app.js");
    EXPECT_EQ(r["status"], 200);
    EXPECT_EQ(r["headers"]["content-type"], "text/javascript; charset=utf-8");
    EXPECT_EQ(Get("/sub/style.css")["headers"]["content-type"], "text/css; charset=utf-8");
    EXPECT_EQ(Get("/index.html?v=2")["status"], 200);
    // Whatever the spelling, nothing outside the folder, and no link out of it, is served.
    for (const char* path : {"/../secret.txt", "/sub/../../secret.txt", "/%2e%2e/secret.txt",
                             "/link.txt", "/sub", "/sub/", "//etc/passwd", "/index.html/"}) {
        r = Get(path);
        EXPECT_EQ(r["status"], 404) << path;
        EXPECT_EQ(r["body"].get<std::string>().find("not for the web"), std::string::npos) << path;
    }
    EXPECT_EQ(
        Probe({"raw", "GET ../secret.txt HTTP/1.1\\r\\nHost: 127.0.0.1\\r\\n\\r\\n"})["status"],
        400);
}

TEST_F(Server, AnswersJsonMetricsHeadAndKeepAlive) {
    StartServer();
    json r = Get("/api/status");
    EXPECT_EQ(r["status"], 200);
    EXPECT_EQ(r["headers"]["content-type"], "application/json");
    EXPECT_EQ(json::parse(r["body"].get<std::string>()), (json{{"state", "sweeping"}, {"n", 3}}));
    EXPECT_EQ(Get("/api/nothing")["status"], 404);
    r = Get("/metrics");
    EXPECT_EQ(r["status"], 200);
    EXPECT_EQ(r["headers"]["content-type"], "text/plain; version=0.0.4; charset=utf-8");
    EXPECT_EQ(r["body"], "# TYPE up gauge\nup 1\n");
    r = Probe({"request", "HEAD", "/api/status"});
    EXPECT_EQ(r["status"], 200);
    EXPECT_EQ(r["length"], 0);
    EXPECT_EQ(r["headers"]["content-length"], "26");
    r = Probe({"request", "GET", "/api/status", "--repeat", "3"});
    ASSERT_EQ(r["responses"].size(), 3U);
    for (const json& one : r["responses"]) {
        EXPECT_EQ(one["status"], 200);
    }
    EXPECT_EQ(Stats().connections_accepted, 5U);  // 3 keep-alive requests took one connection
}

TEST_F(Server, RefusesWrongMethodsWith405AndAllow) {
    StartServer();
    json r = Post("/api/status", "{}");
    EXPECT_EQ(r["status"], 405);
    EXPECT_EQ(r["headers"]["allow"], "GET, HEAD");
    EXPECT_EQ(Probe({"request", "DELETE", "/index.html"})["status"], 405);
    EXPECT_EQ(Post("/metrics", "")["headers"]["allow"], "GET, HEAD");
    r = Get("/api/actions/scan");
    EXPECT_EQ(r["status"], 405);
    EXPECT_EQ(r["headers"]["allow"], "POST");
    EXPECT_EQ(Post("/events", "")["status"], 405);
    EXPECT_EQ(scans_, 0);
}

TEST_F(Server, ActionsNeedTheToken) {
    StartServer();
    EXPECT_EQ(Post("/api/actions/scan", "")["status"], 403);
    EXPECT_EQ(Post("/api/actions/scan", "", {"X-Hatch-Token: wrong"})["status"], 403);
    EXPECT_EQ(
        Post("/api/actions/scan", "", {std::string("X-Hatch-Token: ") + kToken + "x"})["status"],
        403);
    EXPECT_EQ(Post("/api/actions/scan", "", {"Authorization: Bearer nope"})["status"], 403);
    EXPECT_EQ(scans_, 0);
    EXPECT_EQ(Stats().auth_failures, 4U);

    json r =
        Post("/api/actions/scan", R"({"why":"test"})", {std::string("X-Hatch-Token: ") + kToken});
    EXPECT_EQ(r["status"], 200);
    EXPECT_EQ(json::parse(r["body"].get<std::string>()),
              (json{{"ok", true}, {"data", {{"accepted", true}}}}));
    EXPECT_EQ(scans_, 1);
    EXPECT_EQ(OnLoop([this] { return last_body_; }), (json{{"why", "test"}}));
    r = Post("/api/actions/scan", "", {std::string("Authorization: Bearer ") + kToken});
    EXPECT_EQ(r["status"], 200);
    EXPECT_EQ(scans_, 2);
    // Refused by the daemon: 409 with its code; a body that is no JSON object: 400.
    r = Post("/api/actions/stop", "", {std::string("X-Hatch-Token: ") + kToken});
    EXPECT_EQ(r["status"], 409);
    EXPECT_EQ(json::parse(r["body"].get<std::string>())["code"], "stopped");
    EXPECT_EQ(Post("/api/actions/scan", "[1]", {std::string("X-Hatch-Token: ") + kToken})["status"],
              400);
    EXPECT_EQ(Post("/api/actions/scan", "{", {std::string("X-Hatch-Token: ") + kToken})["status"],
              400);
    EXPECT_EQ(Post("/api/actions/fly", "", {std::string("X-Hatch-Token: ") + kToken})["status"],
              404);
    EXPECT_EQ(scans_, 2);
}

TEST_F(Server, WithoutATokenConfiguredEveryActionIsRefused) {
    config_.control_token.clear();
    StartServer();
    const json r = Post("/api/actions/scan", "", {"X-Hatch-Token: "});
    EXPECT_EQ(r["status"], 403);
    EXPECT_NE(r["body"].get<std::string>().find("http.control_token is not set"),
              std::string::npos);
    EXPECT_EQ(Post("/api/actions/scan", "")["status"], 403);
    EXPECT_EQ(scans_, 0);
}

TEST_F(Server, ARequestNamingAnotherHostIsRefused) {
    StartServer();
    EXPECT_EQ(Get("/api/status", {"Host: attacker.example"})["status"], 403);
    EXPECT_EQ(Get("/api/status", {"Host: localhost:8080"})["status"], 200);
    EXPECT_EQ(Get("/api/status", {"Host: [::1]:8080"})["status"], 200);
}

TEST_F(Server, GarbageGets400AndTheServerCarriesOn) {
    StartServer();
    for (const char* junk :
         {"\\x00\\x01\\x02garbage\\r\\n\\r\\n", "GET / HTTP/9.9\\r\\n\\r\\n",
          "GET / HTTP/1.1\\r\\nHost x\\r\\n\\r\\n", "\\r\\n\\r\\n\\r\\n",
          "POST /api/actions/scan HTTP/1.1\\r\\nContent-Length: -5\\r\\n\\r\\n",
          "GET / HTTP/1.1\\r\\nTransfer-Encoding: chunked\\r\\n\\r\\nzz\\r\\n"}) {
        const json r = Probe({"raw", junk});
        EXPECT_EQ(r["status"], 400) << junk << " → " << r.dump();
    }
    // A client that connects and goes away, or sends half a request and closes: no answer due.
    EXPECT_TRUE(Probe({"raw", ""})["status"].is_null());
    EXPECT_TRUE(Probe({"raw", "GET / HT"})["status"].is_null());
    EXPECT_EQ(Get("/api/status")["status"], 200);
    EXPECT_GE(Stats().bad_requests, 6U);
}

TEST_F(Server, OversizedHeadersAndBodiesAreRefused) {
    StartServer();
    const std::string big(config_.max_header_bytes + 100, 'a');
    json r = Get("/api/status", {"X-Big: " + big});
    EXPECT_EQ(r["status"], 431);
    const std::string body(config_.max_body_bytes + 1, '1');
    r = Post("/api/actions/scan", body, {std::string("X-Hatch-Token: ") + kToken});
    EXPECT_EQ(r["status"], 413);
    r = Probe(
        {"raw",
         "POST /api/actions/scan HTTP/1.1\\r\\nHost: a\\r\\nContent-Length: 99999999\\r\\n\\r\\n"});
    EXPECT_EQ(r["status"], 413);
    EXPECT_EQ(scans_, 0);
    EXPECT_EQ(Get("/api/status")["status"], 200);
}

TEST_F(Server, ASlowLorisClientIsClosedAtTheRequestTimeout) {
    StartServer();
    const json r = Probe({"--timeout", "8", "slowloris", "--interval", "0.05"});
    EXPECT_TRUE(r["closed"]) << r.dump();
    EXPECT_GE(r["closed_after_s"].get<double>(), 0.9);
    EXPECT_LT(r["closed_after_s"].get<double>(), 4.0);
    EXPECT_EQ(Stats().request_timeouts, 1U);
    // An idle connection is closed too, after the same time.
    const json idle = Probe({"--timeout", "8", "raw", ""});
    EXPECT_LT(idle["closed_after_s"].get<double>(), 4.0);
}

TEST_F(Server, ConnectionsOverTheLimitAreClosedAndCounted) {
    config_.max_connections = 3;
    config_.max_event_clients = 1;
    config_.request_timeout_s = 30.0;
    StartServer();
    std::vector<int> held;
    for (int i = 0; i < 3; ++i) {
        const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
        sockaddr_in a{};
        a.sin_family = AF_INET;
        a.sin_port = htons(port_);
        a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
        ASSERT_EQ(::connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a), 0);
        held.push_back(fd);
    }
    // The server has taken them once it has accepted three; the fourth is then refused.
    while (Stats().connections_accepted < 3) {
        std::this_thread::yield();
    }
    const json r = Probe({"raw", "GET /api/status HTTP/1.1\\r\\nHost: a\\r\\n\\r\\n"});
    EXPECT_TRUE(r["status"].is_null()) << r.dump();
    EXPECT_EQ(Stats().connections_refused, 1U);
    for (const int fd : held) {
        ::close(fd);
    }
    while (Stats().connections_open > 0) {
        std::this_thread::yield();
    }
    EXPECT_EQ(Get("/api/status")["status"], 200);
}

TEST_F(Server, EventsReachEveryClientStickyOnesFirst) {
    StartServer();
    OnLoop([this] {
        server_->Publish("cycle", {{"seq", 1}});
        server_->Publish("note", {{"text", "transient"}}, false);
        return 0;
    });
    test::ChildProcess a(ProbeArgs({"events", "--count", "2"}));
    test::ChildProcess b(ProbeArgs({"events", "--count", "2"}));
    for (test::ChildProcess* c : {&a, &b}) {
        const json head = json::parse(c->ReadLine().value());
        EXPECT_EQ(head["status_line"], "HTTP/1.1 200 OK");
        EXPECT_EQ(head["headers"]["content-type"], "text/event-stream");
        const json first = json::parse(c->ReadLine().value());
        EXPECT_EQ(first["event"], "cycle");
        EXPECT_EQ(first["data"], (json{{"seq", 1}}));
    }
    // Both have read their sticky event, so both are registered: the next one reaches both.
    OnLoop([this] {
        server_->Publish("cycle", {{"seq", 2}, {"text", "line\nbreak"}});
        return 0;
    });
    for (test::ChildProcess* c : {&a, &b}) {
        const json second = json::parse(c->ReadLine().value());
        EXPECT_EQ(second["data"]["seq"], 2);
        EXPECT_EQ(second["data"]["text"], "line\nbreak");
        EXPECT_EQ(c->Wait(), 0);
    }
    EXPECT_EQ(Stats().event_clients_total, 2U);
}

TEST_F(Server, AnEventsClientThatStopsReadingIsDroppedAndTheOthersCarryOn) {
    config_.event_queue_bytes = 256 * 1024;
    StartServer();
    test::ChildProcess stalled(ProbeArgs({"stall", "--rcvbuf", "4096"}));
    ASSERT_TRUE(stalled.ReadLine());
    while (Stats().event_clients < 1) {
        std::this_thread::yield();
    }
    test::ChildProcess healthy(ProbeArgs({"events", "--count", "1"}));
    ASSERT_TRUE(healthy.ReadLine());
    while (Stats().event_clients < 2) {
        std::this_thread::yield();
    }
    // Large events until the stalled client's queue overflows (the kernel buffers fill first).
    const json big = {{"blob", std::string(64 * 1024, 'x')}};
    int published = 0;
    while (Stats().event_clients_dropped == 0 && published < 2000) {
        OnLoop([&] {
            server_->Publish("view", big, false);
            return 0;
        });
        ++published;
        // The healthy client reads its first event and leaves; keep it from being the one.
        if (published == 1) {
            ASSERT_TRUE(healthy.ReadLine());
            EXPECT_EQ(healthy.Wait(), 0);
        }
    }
    EXPECT_EQ(Stats().event_clients_dropped, 1U) << published << " events published";
    test::ChildProcess later(ProbeArgs({"events", "--count", "1"}));
    ASSERT_TRUE(later.ReadLine());
    OnLoop([this] {
        server_->Publish("cycle", {{"seq", 9}});
        return 0;
    });
    const json e = json::parse(later.ReadLine().value());
    EXPECT_EQ(e["data"]["seq"], 9);
    stalled.CloseStdin();
    EXPECT_EQ(stalled.Wait(), 0);
}

TEST_F(Server, EventClientsOverTheLimitGet503) {
    config_.max_event_clients = 1;
    StartServer();
    test::ChildProcess first(ProbeArgs({"events", "--count", "1"}));
    ASSERT_TRUE(first.ReadLine());
    while (Stats().event_clients < 1) {
        std::this_thread::yield();
    }
    test::ChildProcess second(ProbeArgs({"events", "--count", "1"}));
    const json head = json::parse(second.ReadLine().value());
    EXPECT_NE(head["status_line"].get<std::string>().find(" 503 "), std::string::npos);
    EXPECT_EQ(Stats().event_clients_refused, 1U);
}

TEST_F(Server, ServesOnIpv6Loopback) {
    config_.bind = "::1";
    StartServer();
    const json r = Probe({"request", "GET", "/api/status"}, "::1");
    EXPECT_EQ(r["status"], 200);
}

TEST(HttpConfigTest, BindMustBeAnIpLiteralAndThePortFree) {
    asio::io_context io;
    HttpConfig c;
    c.bind = "localhost";
    EXPECT_THROW(HttpServer(io, c), std::invalid_argument);
    c.bind = "127.0.0.1";
    c.port = 0;
    c.max_event_clients = 100;
    EXPECT_THROW(HttpServer(io, c), std::invalid_argument);
    c.max_event_clients = 4;
    c.control_token = "short";
    EXPECT_THROW(HttpServer(io, c), std::invalid_argument);
    c.control_token.clear();
    c.static_dir = "/nonexistent/hatch/web";
    EXPECT_THROW(HttpServer(io, c), std::runtime_error);
    c.static_dir.clear();
    HttpServer first(io, c);
    c.port = first.port();
    EXPECT_THROW(HttpServer(io, c), std::runtime_error);
}

TEST(TokenEqualsTest, ComparesWholeStrings) {
    EXPECT_TRUE(TokenEquals("abcdefgh", "abcdefgh"));
    EXPECT_FALSE(TokenEquals("abcdefg", "abcdefgh"));
    EXPECT_FALSE(TokenEquals("abcdefghi", "abcdefgh"));
    EXPECT_FALSE(TokenEquals("abcdefgX", "abcdefgh"));
    EXPECT_FALSE(TokenEquals("", ""));
    EXPECT_FALSE(TokenEquals(std::string("abcdefgh\0", 9), "abcdefgh"));
}

}  // namespace
}  // namespace hatch::daemon::web
