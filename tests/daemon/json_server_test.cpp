// The JSON socket (tools/hatchctl/README.md): its limits, malformed input and the control
// token, over loopback with ephemeral ports. The server runs on its own
// io_context thread; the tests talk to it through blocking POSIX sockets and synchronise on
// its replies (every wait has a generous timeout, none is a sleep).
#include "json_server.hpp"

#include <arpa/inet.h>
#include <fcntl.h>
#include <malloc.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <signal.h>
#include <spawn.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cstring>
#include <fstream>
#include <future>
#include <iostream>
#include <optional>
#include <random>
#include <string>
#include <thread>
#include <vector>

extern char** environ;

namespace hatch::daemon {
namespace {

namespace asio = boost::asio;
using nlohmann::json;
using Clock = std::chrono::steady_clock;

constexpr auto kTimeout = std::chrono::seconds(20);

json MakeCycle(uint64_t seq, std::size_t pad_bytes = 0) {
    json c = {{"type", "cycle"}, {"seq", seq}, {"found", true}};
    if (pad_bytes > 0) {
        c["pad"] = std::string(pad_bytes, 'x');
    }
    return c;
}

/// A JsonServer on its own io_context thread. Run() executes a function on the loop and
/// waits for its result.
class LoopServer {
  public:
    explicit LoopServer(const ServerSection& config) : work_(asio::make_work_guard(io_)) {
        server_ = std::make_unique<JsonServer>(io_, config);
    }
    ~LoopServer() { Shutdown(); }

    JsonServer& server() { return *server_; }
    uint16_t port() const { return server_->port(); }

    /// Start accepting and run the loop on a thread.
    void Start() {
        server_->Start();
        thread_ = std::thread([this] {
            io_.run();
            ran_out_.set_value();
        });
    }

    template <typename F>
    auto Run(F f) -> decltype(f()) {
        std::packaged_task<decltype(f())()> task(std::move(f));
        auto result = task.get_future();
        asio::post(io_, [&task] { task(); });
        if (result.wait_for(kTimeout) != std::future_status::ready) {
            ADD_FAILURE() << "the server loop did not run the task in time";
            std::abort();  // the task refers to this frame: never return while it is pending
        }
        return result.get();
    }

    void Publish(const json& cycle) {
        Run([&] {
            server_->Publish(cycle);
            return 0;
        });
    }
    /// Publishes cycles first .. first + count - 1.
    void PublishRange(uint64_t first, uint64_t count, std::size_t pad_bytes = 0) {
        Run([&] {
            for (uint64_t seq = first; seq < first + count; ++seq) {
                server_->Publish(MakeCycle(seq, pad_bytes));
            }
            return 0;
        });
    }
    JsonServerStats Stats() {
        return Run([&] { return server_->stats(); });
    }

    /// Stop the server and let the loop run out; true when io_context::run() returned in time.
    bool Shutdown() {
        if (!thread_.joinable()) {
            return true;
        }
        Run([&] {
            server_->Stop();
            return 0;
        });
        work_.reset();
        const bool done = ran_out_future_.wait_for(kTimeout) == std::future_status::ready;
        if (!done) {
            io_.stop();
        }
        thread_.join();
        return done;
    }

  private:
    asio::io_context io_;
    asio::executor_work_guard<asio::io_context::executor_type> work_;
    std::unique_ptr<JsonServer> server_;
    std::promise<void> ran_out_;
    std::future<void> ran_out_future_ = ran_out_.get_future();
    std::thread thread_;
};

/// A blocking test client on loopback.
class Client {
  public:
    Client() = default;
    Client(const Client&) = delete;
    Client& operator=(const Client&) = delete;
    ~Client() { Close(); }

    bool Connect(uint16_t port, bool v6 = false, int rcvbuf_bytes = 0) {
        fd_ = ::socket(v6 ? AF_INET6 : AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
        if (fd_ < 0) {
            return false;
        }
        if (rcvbuf_bytes > 0) {
            ::setsockopt(fd_, SOL_SOCKET, SO_RCVBUF, &rcvbuf_bytes, sizeof rcvbuf_bytes);
        }
        int rc = -1;
        if (v6) {
            sockaddr_in6 a{};
            a.sin6_family = AF_INET6;
            a.sin6_port = htons(port);
            a.sin6_addr = in6addr_loopback;
            rc = ::connect(fd_, reinterpret_cast<const sockaddr*>(&a), sizeof a);  // NOLINT
        } else {
            sockaddr_in a{};
            a.sin_family = AF_INET;
            a.sin_port = htons(port);
            a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
            rc = ::connect(fd_, reinterpret_cast<const sockaddr*>(&a), sizeof a);  // NOLINT
        }
        return rc == 0;
    }

    void Close() {
        if (fd_ >= 0) {
            ::close(fd_);
            fd_ = -1;
        }
    }

    bool Send(const std::string& bytes) {
        std::size_t sent = 0;
        while (sent < bytes.size()) {
            const ssize_t n = ::send(fd_, bytes.data() + sent, bytes.size() - sent, MSG_NOSIGNAL);
            if (n <= 0) {
                return false;
            }
            sent += static_cast<std::size_t>(n);
        }
        return true;
    }
    bool SendJson(const json& j) { return Send(j.dump() + "\n"); }

    /// The next line, or nullopt on EOF / error / timeout (eof() tells EOF apart).
    std::optional<std::string> ReadLine(std::chrono::milliseconds timeout = kTimeout) {
        const auto deadline = Clock::now() + timeout;
        for (;;) {
            const std::size_t nl = buf_.find('\n');
            if (nl != std::string::npos) {
                std::string line = buf_.substr(0, nl);
                buf_.erase(0, nl + 1);
                return line;
            }
            const auto left =
                std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Clock::now());
            if (left.count() <= 0) {
                return std::nullopt;
            }
            pollfd p{fd_, POLLIN, 0};
            if (::poll(&p, 1, static_cast<int>(left.count())) <= 0) {
                return std::nullopt;
            }
            char chunk[65536];
            const ssize_t n = ::recv(fd_, chunk, sizeof chunk, 0);
            if (n <= 0) {
                eof_ = true;
                return std::nullopt;
            }
            buf_.append(chunk, static_cast<std::size_t>(n));
        }
    }

    json ReadJson() {
        const std::optional<std::string> line = ReadLine();
        if (!line) {
            ADD_FAILURE() << (eof_ ? "connection closed" : "no line in time");
            return json();
        }
        json j = json::parse(*line, nullptr, false);
        EXPECT_FALSE(j.is_discarded()) << *line;
        return j;
    }

    json Ask(const json& request) {
        EXPECT_TRUE(SendJson(request));
        return ReadJson();
    }

    /// Reads until EOF; false on timeout. `last` gets the last complete line, if any.
    bool WaitEof(std::string* last = nullptr) {
        for (;;) {
            std::optional<std::string> line = ReadLine();
            if (line) {
                if (last) {
                    *last = *line;
                }
                continue;
            }
            return eof_;
        }
    }

    bool eof() const { return eof_; }
    /// Unblocks a thread stuck sending on this socket (on a failure path, before joining it).
    void Abort() { ::shutdown(fd_, SHUT_RDWR); }

  private:
    int fd_ = -1;
    std::string buf_;
    bool eof_ = false;
};

std::string ErrorCode(const json& reply) {
    if (!reply.is_object() || !reply.contains("error")) {
        return "";
    }
    return reply["error"].value("code", "");
}

ServerSection TestConfig() {
    ServerSection c;
    c.port = 0;  // ephemeral
    c.max_clients = 8;
    c.history_cycles = 6;
    c.max_requests_per_s = 1000.0;
    return c;
}

// ---------------------------------------------------------------- pure helpers

TEST(JsonServerHelpers, Utf8Validation) {
    EXPECT_TRUE(IsValidUtf8(""));
    EXPECT_TRUE(IsValidUtf8("plain ascii"));
    EXPECT_TRUE(IsValidUtf8("\xC3\xA9"));          // é
    EXPECT_TRUE(IsValidUtf8("\xE2\x82\xAC"));      // €
    EXPECT_TRUE(IsValidUtf8("\xF0\x9F\x9A\xA2"));  // 🚢
    EXPECT_TRUE(IsValidUtf8("\xF4\x8F\xBF\xBF"));  // U+10FFFF
    EXPECT_FALSE(IsValidUtf8("\xFF"));
    EXPECT_FALSE(IsValidUtf8("\xC0\xAF"));          // overlong '/'
    EXPECT_FALSE(IsValidUtf8("\xE0\x80\xAF"));      // overlong, 3 bytes
    EXPECT_FALSE(IsValidUtf8("\xED\xA0\x80"));      // surrogate U+D800
    EXPECT_FALSE(IsValidUtf8("\xF4\x90\x80\x80"));  // above U+10FFFF
    EXPECT_FALSE(IsValidUtf8("\xE2\x82"));          // cut short
    EXPECT_FALSE(IsValidUtf8("\xC3("));             // bad continuation
}

TEST(JsonServerConfig, RejectsBadValuesNamingTheField) {
    asio::io_context io;
    ServerSection c = TestConfig();
    c.bind = "localhost";  // a name, not a literal
    try {
        JsonServer s(io, c);
        FAIL() << "expected std::invalid_argument";
    } catch (const std::invalid_argument& e) {
        EXPECT_NE(std::string(e.what()).find("server.bind"), std::string::npos);
    }
    c = TestConfig();
    c.max_requests_per_s = 0.0;
    EXPECT_THROW((JsonServer{io, c}), std::invalid_argument);
    c = TestConfig();
    c.client_queue_lines = 0;
    EXPECT_THROW((JsonServer{io, c}), std::invalid_argument);
    c.client_queue_lines = kMaxClientQueueLines + 1;
    EXPECT_THROW((JsonServer{io, c}), std::invalid_argument);
    c = TestConfig();
    c.history_cycles = kMaxHistoryCycles + 1;
    EXPECT_THROW((JsonServer{io, c}), std::invalid_argument);
    c = TestConfig();
    c.idle_timeout_s = 0.0;
    EXPECT_THROW((JsonServer{io, c}), std::invalid_argument);
    // A port already taken: runtime_error, not a crash.
    c = TestConfig();
    JsonServer first(io, c);
    c.port = first.port();
    EXPECT_THROW((JsonServer{io, c}), std::runtime_error);
}

// ---------------------------------------------------------------- commands

TEST(JsonServer, LatestIsNullBeforeAnyCycleThenTheNewest) {
    LoopServer s(TestConfig());
    s.Start();
    Client c;
    ASSERT_TRUE(c.Connect(s.port()));
    json r = c.Ask({{"cmd", "latest"}, {"id", 7}});
    EXPECT_EQ(r["ok"], true);
    EXPECT_EQ(r["id"], 7);
    ASSERT_TRUE(r.contains("cycle"));
    EXPECT_TRUE(r["cycle"].is_null());

    s.PublishRange(10, 3);
    r = c.Ask({{"cmd", "latest"}, {"id", "abc"}});
    EXPECT_EQ(r["ok"], true);
    EXPECT_EQ(r["id"], "abc");
    EXPECT_EQ(r["cycle"]["seq"], 12);
    EXPECT_EQ(r["cycle"]["type"], "cycle");
}

TEST(JsonServer, HistoryIsBoundedAndOldestFirst) {
    LoopServer s(TestConfig());  // history_cycles = 6
    s.Start();
    s.PublishRange(0, 10);
    Client c;
    ASSERT_TRUE(c.Connect(s.port()));
    json r = c.Ask({{"cmd", "history"}, {"n", 3}});
    ASSERT_EQ(r["ok"], true) << r;
    EXPECT_EQ(r["count"], 3);
    ASSERT_EQ(r["cycles"].size(), 3U);
    EXPECT_EQ(r["cycles"][0]["seq"], 7);
    EXPECT_EQ(r["cycles"][2]["seq"], 9);

    r = c.Ask({{"cmd", "history"}, {"n", 1000}});  // clamped to what is held
    ASSERT_EQ(r["cycles"].size(), 6U);
    EXPECT_EQ(r["cycles"][0]["seq"], 4);
    r = c.Ask({{"cmd", "history"}});  // no n: everything held
    EXPECT_EQ(r["count"], 6);
    r = c.Ask({{"cmd", "history"}, {"n", 0}});
    EXPECT_EQ(r["count"], 0);
    EXPECT_TRUE(r["cycles"].is_array());

    EXPECT_EQ(ErrorCode(c.Ask({{"cmd", "history"}, {"n", -1}})), "bad_request");
    EXPECT_EQ(ErrorCode(c.Ask({{"cmd", "history"}, {"n", "3"}})), "bad_request");
    EXPECT_EQ(ErrorCode(c.Ask({{"cmd", "history"}, {"n", 2.5}})), "bad_request");
}

TEST(JsonServer, SubscribeStreamsEveryCycleInOrderThenUnsubscribeStops) {
    LoopServer s(TestConfig());
    s.Start();
    Client c;
    ASSERT_TRUE(c.Connect(s.port()));
    json r = c.Ask({{"cmd", "subscribe"}, {"id", 1}});
    ASSERT_EQ(r["ok"], true) << r;
    EXPECT_EQ(r["subscribed"], true);
    EXPECT_EQ(r["replayed"], 0);

    constexpr uint64_t kCycles = 200;
    s.PublishRange(100, kCycles);
    for (uint64_t i = 0; i < kCycles; ++i) {
        const json cycle = c.ReadJson();
        ASSERT_EQ(cycle["seq"], 100 + i);
        ASSERT_EQ(cycle["type"], "cycle");
    }
    r = c.Ask({{"cmd", "unsubscribe"}, {"id", 2}});
    EXPECT_EQ(r["ok"], true);
    EXPECT_EQ(r["id"], 2);
    s.Publish(MakeCycle(100 + kCycles));
    // Not subscribed any more: the next line is the reply, not the cycle.
    r = c.Ask({{"cmd", "latest"}, {"id", 3}});
    EXPECT_EQ(r["id"], 3);
    EXPECT_EQ(r["cycle"]["seq"], 100 + kCycles);
}

TEST(JsonServer, SubscribeFromSeqReplaysWhatTheHistoryHolds) {
    LoopServer s(TestConfig());  // history_cycles = 6
    s.Start();
    s.PublishRange(0, 10);
    Client c;
    ASSERT_TRUE(c.Connect(s.port()));
    json r = c.Ask({{"cmd", "subscribe"}, {"from_seq", 2}});
    ASSERT_EQ(r["ok"], true) << r;
    EXPECT_EQ(r["replayed"], 6);
    EXPECT_EQ(r["first_seq"], 4);  // 2 and 3 are gone: the client sees where its stream starts
    for (uint64_t seq = 4; seq < 10; ++seq) {
        ASSERT_EQ(c.ReadJson()["seq"], seq);
    }
    s.Publish(MakeCycle(10));
    EXPECT_EQ(c.ReadJson()["seq"], 10);

    Client d;
    ASSERT_TRUE(d.Connect(s.port()));
    r = d.Ask({{"cmd", "subscribe"}, {"from_seq", 9}});
    EXPECT_EQ(r["replayed"], 2);
    EXPECT_EQ(d.ReadJson()["seq"], 9);
    EXPECT_EQ(d.ReadJson()["seq"], 10);
    EXPECT_EQ(ErrorCode(d.Ask({{"cmd", "subscribe"}, {"from_seq", "x"}})), "bad_request");
}

TEST(JsonServer, StatusMergesTheProviderAndAddsClients) {
    LoopServer s(TestConfig());
    s.server().SetStatusProvider([] {
        return json{{"m8", {{"connected", true}, {"packets_per_s", 1000.0}}}};
    });
    s.Start();
    Client c;
    ASSERT_TRUE(c.Connect(s.port()));
    ASSERT_TRUE(c.Send("garbage\n"));
    EXPECT_EQ(ErrorCode(c.ReadJson()), "bad_json");
    const json r = c.Ask({{"cmd", "status"}, {"id", 5}});
    ASSERT_EQ(r["ok"], true) << r;
    EXPECT_EQ(r["id"], 5);
    const json& st = r["status"];
    EXPECT_EQ(st["m8"]["connected"], true);
    EXPECT_EQ(st["clients"]["connected"], 1);
    EXPECT_EQ(st["clients"]["requests"], 2);
    EXPECT_EQ(st["clients"]["errors"]["bad_json"], 1);
    EXPECT_EQ(st["clients"]["max_clients"], 8);
}

TEST(JsonServer, StatusProviderThatThrowsIsAnErrorReply) {
    LoopServer s(TestConfig());
    s.server().SetStatusProvider([]() -> json { throw std::runtime_error("boom"); });
    s.Start();
    Client c;
    ASSERT_TRUE(c.Connect(s.port()));
    EXPECT_EQ(ErrorCode(c.Ask({{"cmd", "status"}})), "internal");
    EXPECT_EQ(c.Ask({{"cmd", "latest"}})["ok"], true);  // and the connection survives
}

TEST(JsonServer, ErrorRepliesAndTheConnectionSurvivesThemAll) {
    LoopServer s(TestConfig());
    s.Start();
    Client c;
    ASSERT_TRUE(c.Connect(s.port()));
    auto ask_raw = [&](const std::string& line) {
        EXPECT_TRUE(c.Send(line + "\n"));
        return c.ReadJson();
    };
    EXPECT_EQ(ErrorCode(ask_raw("{\"cmd\": ")), "bad_json");
    EXPECT_EQ(ErrorCode(ask_raw("not json at all")), "bad_json");
    EXPECT_EQ(ErrorCode(ask_raw("[1, 2]")), "bad_request");
    EXPECT_EQ(ErrorCode(ask_raw("42")), "bad_request");
    EXPECT_EQ(ErrorCode(ask_raw("{\"cmd\": 5}")), "bad_request");
    json r = ask_raw("{\"id\": \"no-cmd\"}");
    EXPECT_EQ(ErrorCode(r), "bad_request");
    EXPECT_EQ(r["id"], "no-cmd");
    r = ask_raw("{\"cmd\": \"fly\", \"id\": 3}");
    EXPECT_EQ(ErrorCode(r), "unknown_cmd");
    EXPECT_EQ(r["id"], 3);
    EXPECT_FALSE(r["error"].value("message", "").empty());
    EXPECT_EQ(ErrorCode(ask_raw("{\"cmd\": \"latest\", \"id\": {\"a\": 1}}")), "bad_request");
    EXPECT_EQ(ErrorCode(ask_raw(std::string(5000, '[') + std::string(5000, ']'))), "bad_json");
    // CRLF line ends and blank lines are fine.
    EXPECT_TRUE(c.Send("\n\r\n   \n"));
    r = ask_raw("{\"cmd\": \"latest\", \"id\": 9}\r");
    EXPECT_EQ(r["ok"], true);
    EXPECT_EQ(r["id"], 9);
    const JsonServerStats st = s.Stats();
    EXPECT_EQ(st.errors.at("bad_json"), 3U);
    EXPECT_EQ(st.errors.at("bad_request"), 5U);
    EXPECT_EQ(st.errors.at("unknown_cmd"), 1U);
    EXPECT_EQ(st.requests, 10U);  // the blank lines are not requests
    EXPECT_EQ(st.connected, 1U);
}

TEST(JsonServer, InvalidUtf8IsRefusedAndNeverBreaksAReply) {
    LoopServer s(TestConfig());
    s.Start();
    Client c;
    ASSERT_TRUE(c.Connect(s.port()));
    ASSERT_TRUE(c.Send("{\"cmd\": \"latest\", \"id\": \"\xFF\"}\n"));
    EXPECT_EQ(ErrorCode(c.ReadJson()), "bad_utf8");
    ASSERT_TRUE(c.Send("{\"cmd\": \"\xC0\xAF\"}\n"));  // overlong
    EXPECT_EQ(ErrorCode(c.ReadJson()), "bad_utf8");
    ASSERT_TRUE(c.Send("\xED\xA0\x80\n"));  // a lone surrogate outside any string
    EXPECT_EQ(ErrorCode(c.ReadJson()), "bad_utf8");
    // Valid multi-byte UTF-8 is echoed unchanged.
    json r = c.Ask({{"cmd", "latest"}, {"id", "Lukendo \xC3\xA9\xF0\x9F\x9A\xA2"}});
    EXPECT_EQ(r["id"], "Lukendo \xC3\xA9\xF0\x9F\x9A\xA2");

    // A cycle carrying invalid UTF-8 (e.g. a reason built from sensor bytes) is published with
    // U+FFFD in its place instead of throwing on the loop.
    ASSERT_EQ(c.Ask({{"cmd", "subscribe"}})["ok"], true);
    json bad = MakeCycle(1);
    bad["reason"] = std::string("bad \xFF byte");
    s.Publish(bad);
    const json got = c.ReadJson();
    EXPECT_EQ(got["seq"], 1);
    EXPECT_EQ(got["reason"], "bad \xEF\xBF\xBD byte");
}

TEST(JsonServer, TenMebibyteLineGetsLineTooLongAndTheConnectionSurvives) {
    ServerSection cfg = TestConfig();
    cfg.max_line_bytes = 64 * 1024;
    LoopServer s(cfg);
    s.Start();
    Client c;
    ASSERT_TRUE(c.Connect(s.port()));
    const std::string huge = "{\"cmd\": \"latest\", \"pad\": \"" + std::string(10 << 20, 'a');
    ASSERT_TRUE(c.Send(huge));  // the server discards as it reads, so this never blocks for good
    ASSERT_TRUE(c.Send("\"}\n"));
    json r = c.ReadJson();
    EXPECT_EQ(ErrorCode(r), "line_too_long");
    r = c.Ask({{"cmd", "latest"}, {"id", 2}});
    EXPECT_EQ(r["ok"], true);
    EXPECT_EQ(r["id"], 2);
    // A line just under the limit is served.
    const std::string fits =
        "{\"cmd\":\"latest\",\"id\":3,\"p\":\"" + std::string(cfg.max_line_bytes - 40, 'b') + "\"}";
    ASSERT_LE(fits.size(), cfg.max_line_bytes);
    r = c.Ask(json::parse(fits));
    EXPECT_EQ(r["id"], 3);
    EXPECT_EQ(s.Stats().errors.at("line_too_long"), 1U);
}

TEST(JsonServer, LineLimitIsExactAndLinesMayArriveByteByByte) {
    ServerSection cfg = TestConfig();
    cfg.max_line_bytes = 256;
    LoopServer s(cfg);
    s.Start();
    Client c;
    ASSERT_TRUE(c.Connect(s.port()));
    auto request_of_size = [](std::size_t bytes, int id) {
        const std::string head = "{\"cmd\":\"latest\",\"id\":" + std::to_string(id) + ",\"p\":\"";
        return head + std::string(bytes - head.size() - 2, 'p') + "\"}";
    };
    ASSERT_TRUE(c.Send(request_of_size(256, 1) + "\n"));
    EXPECT_EQ(c.ReadJson()["id"], 1) << "exactly max_line_bytes is served";
    ASSERT_TRUE(c.Send(request_of_size(257, 2) + "\n"));
    EXPECT_EQ(ErrorCode(c.ReadJson()), "line_too_long");
    // One byte per send: the server assembles the line across reads.
    const std::string slow = "{\"cmd\": \"latest\", \"id\": \"slow\"}\n";
    for (char ch : slow) {
        ASSERT_TRUE(c.Send(std::string(1, ch)));
    }
    EXPECT_EQ(c.ReadJson()["id"], "slow");
    // Two requests in one segment, the second cut in half.
    ASSERT_TRUE(c.Send("{\"cmd\":\"latest\",\"id\":3}\n{\"cmd\":\"lat"));
    EXPECT_EQ(c.ReadJson()["id"], 3);
    ASSERT_TRUE(c.Send("est\",\"id\":4}\n"));
    EXPECT_EQ(c.ReadJson()["id"], 4);
}

TEST(JsonServer, RandomGarbageNeverKillsTheConnection) {
    ServerSection cfg = TestConfig();
    cfg.max_line_bytes = 1024;
    cfg.max_requests_per_s = 1e6;  // garbage lines are requests too; no rate limit here
    LoopServer s(cfg);
    s.Start();
    s.PublishRange(0, 1);
    Client c;
    ASSERT_TRUE(c.Connect(s.port()));
    std::mt19937 rng(0x5eed);  // fixed: the same bytes every run
    std::string garbage(1 << 20, '\0');
    for (char& ch : garbage) {
        ch = static_cast<char>(rng() & 0xFFU);
    }
    std::thread writer([&] {
        c.Send(garbage);
        c.Send("\n{\"cmd\": \"latest\", \"id\": \"after\"}\n");
    });
    int errors = 0;
    bool answered = false, served = false;
    while (!answered) {
        const std::optional<std::string> line = c.ReadLine();
        if (!line) {
            break;
        }
        const json r = json::parse(*line, nullptr, false);
        if (r.is_discarded()) {
            ADD_FAILURE() << "every reply is valid JSON: " << *line;
            break;
        }
        if (r.value("id", json()) == "after") {
            answered = true;
            served = r["ok"] == true && r["cycle"]["seq"] == 0;
        } else {
            EXPECT_EQ(r["ok"], false);
            ++errors;
        }
    }
    if (!answered) {
        c.Abort();
    }
    writer.join();
    EXPECT_TRUE(served);
    EXPECT_GT(errors, 100);  // ~4000 random lines: each one refused, none fatal
}

TEST(JsonServer, CyclesWithoutSeqAreNumberedAfterThePrevious) {
    LoopServer s(TestConfig());
    s.Start();
    s.PublishRange(5, 1);
    s.Publish(json{{"type", "cycle"}});  // no seq
    Client c;
    ASSERT_TRUE(c.Connect(s.port()));
    const json r = c.Ask({{"cmd", "subscribe"}, {"from_seq", 6}});
    EXPECT_EQ(r["replayed"], 1);
    EXPECT_EQ(r["first_seq"], 6);
    EXPECT_EQ(c.ReadJson()["type"], "cycle");
}

TEST(JsonServer, RequestFloodHitsRateLimited) {
    ServerSection cfg = TestConfig();
    cfg.max_requests_per_s = 5.0;  // a burst of 5, then 5 per second
    LoopServer s(cfg);
    s.Start();
    Client c;
    ASSERT_TRUE(c.Connect(s.port()));
    constexpr int kRequests = 60;
    std::string flood;
    for (int i = 0; i < kRequests; ++i) {
        flood += json{{"cmd", "latest"}, {"id", i}}.dump() + "\n";
    }
    const auto t0 = Clock::now();
    ASSERT_TRUE(c.Send(flood));
    int ok = 0, limited = 0;
    for (int i = 0; i < kRequests; ++i) {
        const json r = c.ReadJson();
        ASSERT_EQ(r["id"], i) << "every request gets its reply, in order";
        if (r["ok"] == true) {
            ++ok;
        } else {
            EXPECT_EQ(ErrorCode(r), "rate_limited");
            ++limited;
        }
    }
    const double elapsed_s = std::chrono::duration<double>(Clock::now() - t0).count();
    EXPECT_GE(ok, 5);
    EXPECT_LE(ok, 5 + static_cast<int>(elapsed_s * 5.0) + 1);
    EXPECT_EQ(ok + limited, kRequests);
    EXPECT_GE(limited, 40);
}

TEST(JsonServer, ControlCommandsNeedTheToken) {
    ServerSection cfg = TestConfig();
    cfg.control_token = "s3cret";
    LoopServer s(cfg);
    std::atomic<int> scans{0};
    std::optional<PlatformUpdate> platform;
    s.server().SetScanHandler([&](const json& req) {
        ++scans;
        ControlReply r;
        r.data = {{"accepted", true}, {"echo", req.value("note", "")}};
        return r;
    });
    s.server().SetPlatformHandler([&](const PlatformUpdate& u) {
        platform = u;
        if (u.x_m > 1000.0) {
            return ControlReply{false, "out_of_range", "x_m beyond the quay", json::object()};
        }
        return ControlReply{};
    });
    s.Start();
    Client c;
    ASSERT_TRUE(c.Connect(s.port()));
    EXPECT_EQ(ErrorCode(c.Ask({{"cmd", "scan"}})), "unauthorized");
    EXPECT_EQ(ErrorCode(c.Ask({{"cmd", "scan"}, {"token", "s3creT"}})), "unauthorized");
    EXPECT_EQ(ErrorCode(c.Ask({{"cmd", "scan"}, {"token", "s3cret "}})), "unauthorized");
    EXPECT_EQ(ErrorCode(c.Ask({{"cmd", "scan"}, {"token", 12}})), "unauthorized");
    EXPECT_EQ(ErrorCode(c.Ask({{"cmd", "set_platform"}, {"x_m", 1}, {"y_m", 2}})), "unauthorized");
    EXPECT_EQ(scans.load(), 0);
    EXPECT_FALSE(s.Run([&] { return platform.has_value(); }));

    json r = c.Ask({{"cmd", "scan"}, {"token", "s3cret"}, {"id", 4}, {"note", "hold 3"}});
    EXPECT_EQ(r["ok"], true) << r;
    EXPECT_EQ(r["id"], 4);
    EXPECT_EQ(r["accepted"], true);
    EXPECT_EQ(r["echo"], "hold 3");
    EXPECT_EQ(scans.load(), 1);

    r = c.Ask(
        {{"cmd", "set_platform"}, {"token", "s3cret"}, {"x_m", 1.5}, {"y_m", -2}, {"yaw_deg", 3}});
    EXPECT_EQ(r["ok"], true) << r;
    const std::optional<PlatformUpdate> got = s.Run([&] { return platform; });
    ASSERT_TRUE(got.has_value());
    EXPECT_DOUBLE_EQ(got->x_m, 1.5);
    EXPECT_DOUBLE_EQ(got->y_m, -2.0);
    EXPECT_FALSE(got->z_m.has_value());
    ASSERT_TRUE(got->yaw_deg.has_value());
    EXPECT_DOUBLE_EQ(*got->yaw_deg, 3.0);

    EXPECT_EQ(ErrorCode(c.Ask({{"cmd", "set_platform"}, {"token", "s3cret"}, {"x_m", 1}})),
              "bad_request");
    EXPECT_EQ(
        ErrorCode(c.Ask({{"cmd", "set_platform"}, {"token", "s3cret"}, {"x_m", "1"}, {"y_m", 2}})),
        "bad_request");
    r = c.Ask({{"cmd", "set_platform"}, {"token", "s3cret"}, {"x_m", 5000}, {"y_m", 0}});
    EXPECT_EQ(ErrorCode(r), "out_of_range");
    EXPECT_EQ(r["error"]["message"], "x_m beyond the quay");
    // The token never appears in a reply.
    r = c.Ask({{"cmd", "status"}, {"token", "s3cret"}});
    EXPECT_EQ(r.dump().find("s3cret"), std::string::npos);
}

TEST(JsonServer, ControlCommandsWithoutAHandlerAreUnavailable) {
    LoopServer s(TestConfig());  // no token, no handlers
    s.Start();
    Client c;
    ASSERT_TRUE(c.Connect(s.port()));
    EXPECT_EQ(ErrorCode(c.Ask({{"cmd", "scan"}})), "unavailable");
    EXPECT_EQ(ErrorCode(c.Ask({{"cmd", "set_platform"}, {"x_m", 0}, {"y_m", 0}})), "unavailable");
}

TEST(JsonServer, RegisteredCommandsAnswerAndControlOnesNeedTheToken) {
    ServerSection cfg = TestConfig();
    cfg.control_token = "t0k";
    LoopServer s(cfg);
    int calls = 0;
    s.server().SetCommandHandler(
        "debug_images",
        [&](const json& req) {
            ++calls;
            ControlReply r;
            r.data = {{"dir", req.value("dir", "none")}};
            return r;
        },
        true);
    s.server().SetCommandHandler(
        "ping",
        [](const json&) {
            return ControlReply{false, "busy", "try later", {}};
        },
        false);
    EXPECT_THROW(s.server().SetCommandHandler(
                     "status", [](const json&) { return ControlReply{}; }, false),
                 std::invalid_argument);
    s.Start();
    Client c;
    ASSERT_TRUE(c.Connect(s.port()));
    EXPECT_EQ(ErrorCode(c.Ask({{"cmd", "debug_images"}})), "unauthorized");
    EXPECT_EQ(calls, 0);
    json r = c.Ask({{"cmd", "debug_images"}, {"token", "t0k"}, {"dir", "/x"}, {"id", 9}});
    EXPECT_EQ(r["ok"], true) << r;
    EXPECT_EQ(r["id"], 9);
    EXPECT_EQ(r["dir"], "/x");
    EXPECT_EQ(calls, 1);
    r = c.Ask({{"cmd", "ping"}});
    EXPECT_EQ(ErrorCode(r), "busy");
    EXPECT_EQ(r["error"]["message"], "try later");
    EXPECT_EQ(ErrorCode(c.Ask({{"cmd", "pong"}})), "unknown_cmd");
}

// ---------------------------------------------------------------- limits and abuse

TEST(JsonServer, ExtraClientGetsOneErrorLineAndIsClosed) {
    ServerSection cfg = TestConfig();
    cfg.max_clients = 2;
    LoopServer s(cfg);
    s.Start();
    Client a, b, extra;
    ASSERT_TRUE(a.Connect(s.port()));
    ASSERT_TRUE(b.Connect(s.port()));
    // Both are in once they have been answered.
    EXPECT_EQ(a.Ask({{"cmd", "latest"}})["ok"], true);
    EXPECT_EQ(b.Ask({{"cmd", "latest"}})["ok"], true);
    ASSERT_TRUE(extra.Connect(s.port()));
    const json r = extra.ReadJson();
    EXPECT_EQ(ErrorCode(r), "too_many_clients");
    EXPECT_TRUE(extra.WaitEof());
    EXPECT_EQ(s.Stats().dropped.at("max_clients"), 1U);
    // A slot freed is a slot taken again.
    a.Close();
    b.Ask({{"cmd", "latest"}});
    bool served = false;
    for (int attempt = 0; attempt < 50 && !served; ++attempt) {
        // The server learns of a's close asynchronously: retry until a's slot is free.
        Client probe;
        ASSERT_TRUE(probe.Connect(s.port()));
        const json pr = probe.Ask({{"cmd", "latest"}});
        served = pr["ok"] == true;
    }
    EXPECT_TRUE(served);
}

TEST(JsonServer, SixtyFourConcurrentClientsAllGetTheirReplies) {
    ServerSection cfg = TestConfig();
    cfg.max_clients = 64;
    LoopServer s(cfg);
    s.Start();
    s.PublishRange(0, 6, 1000);
    constexpr int kClients = 64;
    constexpr int kRequestsEach = 20;
    std::vector<std::future<int>> done;
    std::promise<void> go;
    std::shared_future<void> start = go.get_future().share();
    for (int k = 0; k < kClients; ++k) {
        done.push_back(std::async(std::launch::async, [&s, start, k] {
            Client c;
            if (!c.Connect(s.port())) {
                return -1;
            }
            start.wait();
            int good = 0;
            for (int i = 0; i < kRequestsEach; ++i) {
                const json r = c.Ask({{"cmd", i % 2 == 0 ? "latest" : "history"},
                                      {"id", std::to_string(k) + ":" + std::to_string(i)},
                                      {"n", 2}});
                const bool ok = r["ok"] == true &&
                                r["id"] == std::to_string(k) + ":" + std::to_string(i) &&
                                (i % 2 == 0 ? r["cycle"]["seq"] == 5 : r["count"] == 2);
                good += ok ? 1 : 0;
            }
            return good;
        }));
    }
    go.set_value();
    for (auto& f : done) {
        ASSERT_EQ(f.wait_for(kTimeout), std::future_status::ready);
        EXPECT_EQ(f.get(), kRequestsEach);
    }
    const JsonServerStats st = s.Stats();
    EXPECT_EQ(st.requests, static_cast<uint64_t>(kClients * kRequestsEach));
    EXPECT_EQ(st.dropped.count("max_clients"), 0U);
}

TEST(JsonServer, ClientThatNeverReadsIsDroppedWhileAGoodSubscriberGetsEveryCycle) {
    ServerSection cfg = TestConfig();
    cfg.client_queue_lines = 8;
    LoopServer s(cfg);
    s.Start();
    Client good, stuck;
    ASSERT_TRUE(good.Connect(s.port()));
    ASSERT_TRUE(stuck.Connect(s.port(), false, 4096));  // a small window fills sooner
    ASSERT_EQ(good.Ask({{"cmd", "subscribe"}})["ok"], true);
    ASSERT_EQ(stuck.Ask({{"cmd", "subscribe"}})["ok"], true);  // ... and never reads again

    // Cycles at the pace the good client reads them (a real cycle takes seconds), big enough
    // to fill the kernel's buffers for the stuck one quickly.
    uint64_t seq = 0;
    bool dropped = false;
    for (; seq < 4000 && !dropped; ++seq) {
        s.Publish(MakeCycle(seq, 16 * 1024));
        ASSERT_EQ(good.ReadJson()["seq"], seq);
        dropped = s.Stats().dropped.count("queue_overflow") == 1;
    }
    ASSERT_TRUE(dropped) << "the stuck client was never dropped";
    std::cout << "[ measure  ] stuck client dropped after " << seq << " cycles of 16 KiB\n";
    for (uint64_t end = seq + 50; seq < end; ++seq) {
        s.Publish(MakeCycle(seq, 16 * 1024));
        ASSERT_EQ(good.ReadJson()["seq"], seq);
    }
    const JsonServerStats st = s.Stats();
    EXPECT_EQ(st.subscribers, 1U);
    EXPECT_EQ(st.dropped.at("queue_overflow"), 1U);
    // The stuck client, once it reads, finds the end of its stream: EOF, with the reason as
    // the last line when it fitted in the socket before the close.
    std::string last;
    EXPECT_TRUE(stuck.WaitEof(&last));
    const json last_json = json::parse(last, nullptr, false);
    if (!last_json.is_discarded() && last_json.contains("error")) {
        EXPECT_EQ(ErrorCode(last_json), "queue_overflow");
    }
}

TEST(JsonServer, PipelinedRequestsBeyondTheQueueAreSlowedNotDropped) {
    ServerSection cfg = TestConfig();
    cfg.client_queue_lines = 8;
    cfg.history_cycles = 50;
    cfg.max_requests_per_s = 1e6;
    LoopServer s(cfg);
    s.Start();
    s.PublishRange(0, 50, 4096);
    Client c;
    ASSERT_TRUE(c.Connect(s.port(), false, 4096));
    // Subscribed too: the cycles must still find room among the pipelined replies.
    ASSERT_EQ(c.Ask({{"cmd", "subscribe"}})["ok"], true);
    // ~12 MB of 4 KB replies: far beyond 8 queued lines and what the kernel buffers, while
    // each reply is small enough that the line limit, not the byte budget, holds them back.
    constexpr int kRequests = 3000;
    std::string batch;
    for (int i = 0; i < kRequests; ++i) {
        batch += json{{"cmd", "history"}, {"n", 1}, {"id", i}}.dump() + "\n";
    }
    std::thread writer([&] { c.Send(batch); });
    int answered = 0;
    uint64_t next_cycle = 1000;
    uint64_t cycles_seen = 1000;
    while (answered < kRequests) {
        const json r = c.ReadJson();
        if (r.value("type", "") == "cycle") {
            if (r["seq"] != cycles_seen) {
                break;
            }
            ++cycles_seen;
            continue;
        }
        if (r["id"] != answered || r["count"] != 1) {
            ADD_FAILURE() << "reply " << answered << ": " << r.dump().substr(0, 200);
            break;
        }
        if (answered % 100 == 0) {
            s.PublishRange(next_cycle++, 1);  // while the queue is full of replies
        }
        ++answered;
    }
    if (answered < kRequests) {
        c.Abort();
    }
    writer.join();
    EXPECT_EQ(answered, kRequests);
    // The kernel's buffers hold replies produced before the latest cycles: read the rest.
    while (cycles_seen < next_cycle) {
        const json r = c.ReadJson();
        ASSERT_EQ(r["seq"], cycles_seen) << r.dump().substr(0, 200);
        ++cycles_seen;
    }
    EXPECT_EQ(cycles_seen, next_cycle);
    EXPECT_EQ(s.Stats().dropped.count("queue_overflow"), 0U);
}

TEST(JsonServer, Ipv6Loopback) {
    ServerSection cfg = TestConfig();
    cfg.bind = "::1";
    std::unique_ptr<LoopServer> s;
    try {
        s = std::make_unique<LoopServer>(cfg);
    } catch (const std::runtime_error& e) {
        GTEST_SKIP() << "no IPv6 loopback here: " << e.what();
    }
    s->Start();
    s->Publish(MakeCycle(3));
    Client c;
    ASSERT_TRUE(c.Connect(s->port(), true));
    const json r = c.Ask({{"cmd", "latest"}});
    EXPECT_EQ(r["cycle"]["seq"], 3);
    Client v4;  // bound to ::1 only: not reachable over IPv4
    EXPECT_FALSE(v4.Connect(s->port()));
}

TEST(JsonServer, StopClosesEveryClientAndTheLoopRunsOut) {
    ServerSection cfg = TestConfig();
    cfg.max_clients = 16;
    LoopServer s(cfg);
    s.Start();
    std::vector<std::unique_ptr<Client>> clients;
    for (int i = 0; i < 10; ++i) {
        clients.push_back(std::make_unique<Client>());
        ASSERT_TRUE(clients.back()->Connect(s.port()));
        const json r = clients.back()->Ask({{"cmd", i % 2 == 0 ? "subscribe" : "latest"}});
        ASSERT_EQ(r["ok"], true);
    }
    // One client is mid-line.
    ASSERT_TRUE(clients[1]->Send("{\"cmd\": \"lat"));
    EXPECT_EQ(s.Stats().connected, 10U);
    EXPECT_TRUE(s.Shutdown()) << "io_context::run() did not return after Stop()";
    for (auto& c : clients) {
        EXPECT_TRUE(c->WaitEof());
    }
    Client late;
    EXPECT_FALSE(late.Connect(s.port()));
}

// ---------------------------------------------------------------- hatchctl

struct Spawned {
    pid_t pid = -1;
    int out_fd = -1;
};

/// Runs hatchctl with `args` (no shell), its stdout on a pipe.
Spawned SpawnHatchctl(const std::vector<std::string>& args) {
    const std::string path = std::string(HATCH_BINARY_DIR) + "/tools/hatchctl/hatchctl";
    int fds[2];
    if (::pipe2(fds, O_CLOEXEC) != 0) {
        return {};
    }
    posix_spawn_file_actions_t fa;
    posix_spawn_file_actions_init(&fa);
    posix_spawn_file_actions_adddup2(&fa, fds[1], 1);
    posix_spawn_file_actions_addopen(&fa, 2, "/dev/null", O_WRONLY, 0);
    std::vector<std::string> all = {path};
    all.insert(all.end(), args.begin(), args.end());
    std::vector<char*> argv;
    for (std::string& a : all) {
        argv.push_back(a.data());
    }
    argv.push_back(nullptr);
    pid_t pid = -1;
    const int rc = posix_spawn(&pid, path.c_str(), &fa, nullptr, argv.data(), environ);
    posix_spawn_file_actions_destroy(&fa);
    ::close(fds[1]);
    if (rc != 0) {
        ::close(fds[0]);
        return {};
    }
    return {pid, fds[0]};
}

/// Reads the child's stdout until `until` appears `count` times (or EOF), with a timeout.
std::string ReadOutput(int fd, const std::string& until = "", int count = 1) {
    std::string out;
    const auto deadline = Clock::now() + kTimeout;
    auto occurrences = [&] {
        int n = 0;
        for (std::size_t at = out.find(until); !until.empty() && at != std::string::npos;
             at = out.find(until, at + 1)) {
            ++n;
        }
        return n;
    };
    while (Clock::now() < deadline && (until.empty() || occurrences() < count)) {
        pollfd p{fd, POLLIN, 0};
        if (::poll(&p, 1, 1000) < 0) {
            break;
        }
        if ((p.revents & (POLLIN | POLLHUP)) == 0) {
            continue;
        }
        char chunk[4096];
        const ssize_t n = ::read(fd, chunk, sizeof chunk);
        if (n <= 0) {
            break;
        }
        out.append(chunk, static_cast<std::size_t>(n));
    }
    return out;
}

int WaitExit(pid_t pid) {
    int status = 0;
    if (::waitpid(pid, &status, 0) != pid) {
        return -1;
    }
    return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
}

/// Runs hatchctl to its end; returns {exit code, stdout}.
std::pair<int, std::string> RunHatchctl(const std::vector<std::string>& args) {
    const Spawned p = SpawnHatchctl(args);
    if (p.pid < 0) {
        ADD_FAILURE() << "cannot start hatchctl under " << HATCH_BINARY_DIR;
        return {-1, ""};
    }
    std::string out = ReadOutput(p.out_fd);
    ::close(p.out_fd);
    return {WaitExit(p.pid), out};
}

TEST(Hatchctl, TalksToTheServer) {
    ServerSection cfg = TestConfig();
    cfg.control_token = "tok";
    LoopServer s(cfg);
    s.server().SetStatusProvider([] { return json{{"pt", {{"connected", false}}}}; });
    s.server().SetScanHandler([](const json&) { return ControlReply{}; });
    s.Start();
    s.PublishRange(0, 4);
    const std::string port = std::to_string(s.port());

    auto [rc, out] = RunHatchctl({"--port", port, "status"});
    EXPECT_EQ(rc, 0) << out;
    json j = json::parse(out, nullptr, false);
    ASSERT_FALSE(j.is_discarded()) << out;
    EXPECT_EQ(j["status"]["pt"]["connected"], false);
    EXPECT_EQ(j["status"]["clients"]["connected"], 1);
    EXPECT_NE(out.find('\n'), out.rfind('\n')) << "pretty-printed over several lines";

    std::tie(rc, out) = RunHatchctl({"--host", "127.0.0.1", "--port", port, "latest"});
    EXPECT_EQ(rc, 0);
    EXPECT_EQ(json::parse(out, nullptr, false)["cycle"]["seq"], 3);

    std::tie(rc, out) = RunHatchctl({"--port", port, "history", "--n", "2"});
    EXPECT_EQ(rc, 0);
    j = json::parse(out, nullptr, false);
    EXPECT_EQ(j["count"], 2);
    EXPECT_EQ(j["cycles"][0]["seq"], 2);

    std::tie(rc, out) = RunHatchctl({"--port", port, "scan"});
    EXPECT_EQ(rc, 1) << "an error reply is a non-zero exit";
    EXPECT_EQ(ErrorCode(json::parse(out, nullptr, false)), "unauthorized");
    std::tie(rc, out) = RunHatchctl({"--port", port, "scan", "--token", "tok"});
    EXPECT_EQ(rc, 0) << out;
}

// Every request of the socket has its hatchctl command, and each sends what the contract says.
TEST(Hatchctl, CoversEveryRequest) {
    ServerSection cfg = TestConfig();
    cfg.control_token = "tok";
    LoopServer s(cfg);
    std::vector<json> seen;  // what the handlers were asked, in order
    auto record = [&seen](const char* answer) {
        return [&seen, answer](const json& req) {
            seen.push_back(req);
            ControlReply r;
            r.data = {{"answer", answer}};
            return r;
        };
    };
    s.server().SetScanHandler(record("scan"));
    s.server().SetPlatformHandler([&seen](const PlatformUpdate& u) {
        seen.push_back({{"x_m", u.x_m}, {"y_m", u.y_m}, {"z_m", u.z_m.value_or(-1.0)}});
        return ControlReply{};
    });
    for (const char* cmd : {"stop", "inhibit", "resume", "debug_images"}) {
        s.server().SetCommandHandler(cmd, record(cmd), true);
    }
    s.Start();
    const std::string port = std::to_string(s.port());
    const std::vector<std::vector<std::string>> commands = {
        {"auth"},
        {"scan"},
        {"set-platform", "--x-m", "1.5", "--y-m", "-2", "--z-m", "3"},
        {"stop"},
        {"inhibit"},
        {"resume"},
        {"debug-images"},
        {"unsubscribe"}};
    for (const auto& args : commands) {
        std::vector<std::string> all = {"--port", port, "--token", "tok"};
        all.insert(all.end(), args.begin(), args.end());
        const auto [rc, out] = RunHatchctl(all);
        EXPECT_EQ(rc, 0) << args[0] << ": " << out;
        EXPECT_EQ(json::parse(out, nullptr, false)["ok"], true) << out;
    }
    const std::vector<json> asked = s.Run([&] { return seen; });
    ASSERT_EQ(asked.size(), 6U);
    EXPECT_EQ(asked[0]["cmd"], "scan");
    EXPECT_EQ(asked[1], (json{{"x_m", 1.5}, {"y_m", -2.0}, {"z_m", 3.0}}));
    EXPECT_EQ(asked[2]["cmd"], "stop");
    EXPECT_EQ(asked[3]["cmd"], "inhibit");
    EXPECT_EQ(asked[4]["cmd"], "resume");
    EXPECT_EQ(asked[5]["cmd"], "debug_images");
    // Without the token the control commands are refused (exit 1), a usage error is exit 3.
    EXPECT_EQ(RunHatchctl({"--port", port, "stop"}).first, 1);
    EXPECT_EQ(RunHatchctl({"--port", port, "set-platform", "--x-m", "1"}).first, 3);
    EXPECT_EQ(RunHatchctl({"--port", port, "frobnicate"}).first, 3);
}

TEST(Hatchctl, WatchPrintsEachCycleUntilInterrupted) {
    LoopServer s(TestConfig());
    s.Start();
    const Spawned p = SpawnHatchctl({"--port", std::to_string(s.port()), "watch"});
    ASSERT_GT(p.pid, 0);
    std::string out = ReadOutput(p.out_fd, "\"subscribed\"");
    ASSERT_NE(out.find("\"subscribed\""), std::string::npos) << out;
    s.PublishRange(40, 3);
    out += ReadOutput(p.out_fd, "\"seq\": 42");
    EXPECT_NE(out.find("\"seq\": 40"), std::string::npos) << out;
    EXPECT_NE(out.find("\"seq\": 41"), std::string::npos) << out;
    EXPECT_NE(out.find("\"seq\": 42"), std::string::npos) << out;
    ::kill(p.pid, SIGINT);
    EXPECT_EQ(WaitExit(p.pid), 0);
    ::close(p.out_fd);
}

TEST(Hatchctl, ConnectionFailureIsExitTwo) {
    uint16_t closed_port = 0;
    {
        // A port that was just free: nothing listens there now.
        asio::io_context io;
        JsonServer probe(io, TestConfig());
        closed_port = probe.port();
    }
    const auto [rc, out] = RunHatchctl({"--port", std::to_string(closed_port), "status"});
    EXPECT_EQ(rc, 2);
    EXPECT_TRUE(out.empty());
}

// ---------------------------------------------------------------- measurements (printed)

long RssKiB() {
    std::ifstream f("/proc/self/status");
    std::string key;
    while (f >> key) {
        if (key == "VmRSS:") {
            long kib = 0;
            f >> kib;
            return kib;
        }
        std::getline(f, key);
    }
    return -1;
}

// ---------------------------------------------------------------- unattended years

// `{"cmd":"status"}` followed by a NUL and more bytes used to be answered as a valid status.
TEST(JsonServer, BytesAfterTheJsonValueAreRefused) {
    LoopServer s(TestConfig());
    s.Start();
    Client c;
    ASSERT_TRUE(c.Connect(s.port()));
    ASSERT_TRUE(c.Send(std::string("{\"cmd\":\"status\"}") + '\0' + "garbage\n"));
    EXPECT_EQ(ErrorCode(c.ReadJson()), "bad_json");
    EXPECT_EQ(ErrorCode(c.Ask(json::parse(R"({"cmd":"status"})"))), "");
    ASSERT_TRUE(c.Send("{\"cmd\":\"status\"} {\"cmd\":\"status\"}\n"));
    EXPECT_EQ(ErrorCode(c.ReadJson()), "bad_json");
    ASSERT_TRUE(c.Send("{\"cmd\":\"status\"}x\n"));
    EXPECT_EQ(ErrorCode(c.ReadJson()), "bad_json");
}

// A connection that never completes a request (idle, or a slow-loris trickling bytes) is told
// and closed after first_request_timeout_s.
TEST(JsonServer, FirstRequestTimeoutClosesSilentAndTricklingClients) {
    ServerSection cfg = TestConfig();
    cfg.first_request_timeout_s = 0.3;
    LoopServer s(cfg);
    s.Start();
    Client idle, loris, good;
    ASSERT_TRUE(idle.Connect(s.port()));
    ASSERT_TRUE(loris.Connect(s.port()));
    ASSERT_TRUE(good.Connect(s.port()));
    EXPECT_EQ(good.Ask({{"cmd", "latest"}})["ok"], true);
    const auto start = Clock::now();
    // The slow-loris sends a byte at a time and never a newline: bytes are no request.
    std::string told;
    for (int i = 0; i < 200 && told.empty() && !loris.eof(); ++i) {
        if (!loris.Send("{")) {
            break;
        }
        told = loris.ReadLine(std::chrono::milliseconds(20)).value_or("");
    }
    EXPECT_NE(told.find("\"timeout\""), std::string::npos) << told;
    EXPECT_TRUE(loris.WaitEof());
    std::string last;
    EXPECT_TRUE(idle.WaitEof(&last));
    EXPECT_NE(last.find("\"timeout\""), std::string::npos) << last;
    const double waited_s = std::chrono::duration<double>(Clock::now() - start).count();
    EXPECT_GT(waited_s, 0.25);
    EXPECT_LT(waited_s, 5.0);
    const JsonServerStats st = s.Stats();
    EXPECT_EQ(st.dropped.at("first_request_timeout"), 2U);
    // The one that asked is not subject to it.
    EXPECT_EQ(good.Ask({{"cmd", "latest"}})["ok"], true);
}

// Silence closes a client after idle_timeout_s; a blank line, a request, or (subscribed) the
// cycles it is sent keep it.
TEST(JsonServer, IdleTimeoutSparesKeepAlivesAndSubscribers) {
    ServerSection cfg = TestConfig();
    cfg.idle_timeout_s = 0.4;
    LoopServer s(cfg);
    s.Start();
    Client quiet, keeper, subscriber;
    ASSERT_TRUE(quiet.Connect(s.port()));
    ASSERT_TRUE(keeper.Connect(s.port()));
    ASSERT_TRUE(subscriber.Connect(s.port()));
    EXPECT_EQ(quiet.Ask({{"cmd", "latest"}})["ok"], true);
    EXPECT_EQ(keeper.Ask({{"cmd", "latest"}})["ok"], true);
    EXPECT_EQ(subscriber.Ask({{"cmd", "subscribe"}})["ok"], true);
    // 1.2 s (three timeouts) of keep-alives and cycles, paced by the subscriber's reads.
    const auto end = Clock::now() + std::chrono::milliseconds(1200);
    uint64_t seq = 1;
    while (Clock::now() < end) {
        ASSERT_TRUE(keeper.Send("\n"));
        s.Publish(MakeCycle(seq++));
        const std::optional<std::string> line = subscriber.ReadLine();
        ASSERT_TRUE(line) << "the subscriber lost its connection";
        // Pace: wait for a line that will not come within 100 ms (nothing else is sent).
        EXPECT_FALSE(keeper.ReadLine(std::chrono::milliseconds(100)));
    }
    std::string last;
    EXPECT_TRUE(quiet.WaitEof(&last));
    EXPECT_NE(last.find("\"timeout\""), std::string::npos) << last;
    EXPECT_EQ(keeper.Ask({{"cmd", "latest"}})["ok"], true);
    EXPECT_FALSE(subscriber.eof());
    EXPECT_EQ(s.Stats().dropped.at("idle_timeout"), 1U);
}

// Every accepted connection has TCP keepalive on, with the configured idle time.
TEST(JsonServer, AcceptedConnectionsHaveTcpKeepalive) {
    if (::system("command -v ss >/dev/null 2>&1") != 0) {
        GTEST_SKIP() << "ss (iproute2) is not installed";
    }
    ServerSection cfg = TestConfig();
    cfg.tcp_keepalive_s = 7;
    LoopServer s(cfg);
    s.Start();
    Client c;
    ASSERT_TRUE(c.Connect(s.port()));
    EXPECT_EQ(c.Ask({{"cmd", "latest"}})["ok"], true);
    const std::string cmd =
        "ss -tnoH state established '( sport = :" + std::to_string(s.port()) + " )' 2>&1";
    FILE* p = ::popen(cmd.c_str(), "r");
    ASSERT_NE(p, nullptr);
    std::string out;
    char buf[512];
    while (std::fgets(buf, sizeof buf, p) != nullptr) {
        out += buf;
    }
    ::pclose(p);
    // ss shows the server side's timer: "timer:(keepalive,6.9sec,0)".
    EXPECT_NE(out.find("timer:(keepalive,"), std::string::npos) << out;
}

// The target for unattended sites: 200 idle connections and 50 slow-loris clients cannot keep the
// PLC gateway's token-bearing client from being served within 1 s, whether it was connected before
// the flood or connects during it; nor can anonymous clients take its slot.
TEST(JsonServer, IdleAndSlowLorisFloodCannotLockOutTheTokenClient) {
    ServerSection cfg = TestConfig();
    cfg.max_clients = 16;
    cfg.max_control_clients = 2;
    cfg.control_token = "s3cret";
    LoopServer s(cfg);
    s.Start();
    const json with_token = {{"cmd", "status"}, {"token", "s3cret"}};
    Client before;
    ASSERT_TRUE(before.Connect(s.port()));
    EXPECT_EQ(before.Ask(with_token)["ok"], true);

    std::vector<std::unique_ptr<Client>> idle, loris;
    for (int i = 0; i < 200; ++i) {
        idle.push_back(std::make_unique<Client>());
        ASSERT_TRUE(idle.back()->Connect(s.port()));
    }
    for (int i = 0; i < 50; ++i) {
        loris.push_back(std::make_unique<Client>());
        ASSERT_TRUE(loris.back()->Connect(s.port()));
        (void)loris.back()->Send("{\"cmd\":");
    }
    // The slow-loris clients go on trickling while the gateway is served (bounded: 100 rounds).
    std::atomic<bool> done{false};
    std::thread trickle([&] {
        for (int round = 0; round < 100 && !done.load(); ++round) {
            for (auto& c : loris) {
                (void)c->Send("\"");
            }
            std::this_thread::yield();
        }
    });
    const auto t0 = Clock::now();
    Client during;
    ASSERT_TRUE(during.Connect(s.port()));
    const json r = during.Ask(with_token);
    const double served_s = std::chrono::duration<double>(Clock::now() - t0).count();
    EXPECT_EQ(r["ok"], true) << r.dump();
    EXPECT_LT(served_s, 1.0);
    std::printf("token client connected during the flood, served in %.3f ms\n", served_s * 1e3);
    const auto t1 = Clock::now();
    const json r_before = before.Ask(with_token);
    EXPECT_EQ(r_before["ok"], true) << r_before.dump();
    EXPECT_LT(std::chrono::duration<double>(Clock::now() - t1).count(), 1.0);
    // More anonymous connections, even ones that then ask something, cannot take the slots.
    std::vector<std::unique_ptr<Client>> more;
    for (int i = 0; i < 40; ++i) {
        more.push_back(std::make_unique<Client>());
        ASSERT_TRUE(more.back()->Connect(s.port()));
        (void)more.back()->SendJson({{"cmd", "latest"}});
    }
    EXPECT_EQ(during.Ask(with_token)["ok"], true);
    EXPECT_EQ(before.Ask(with_token)["ok"], true);
    done = true;
    trickle.join();
    const JsonServerStats st = s.Stats();
    EXPECT_EQ(st.authenticated, 2U);
    EXPECT_LE(st.connected, 2U + 16U + 2U);  // the pools, plus lines still on their way out
    EXPECT_GT(st.dropped.at("evicted"), 200U);
}

// Anonymous slots full of clients that have asked something: a newcomer gets a control slot on
// probation, so the token gets in and nothing else does.
TEST(JsonServer, WhenFullOnlyARequestWithTheTokenIsTaken) {
    ServerSection cfg = TestConfig();
    cfg.max_clients = 2;
    cfg.max_control_clients = 1;
    cfg.control_token = "s3cret";
    LoopServer s(cfg);
    s.Start();
    Client a, b, stranger, gateway;
    ASSERT_TRUE(a.Connect(s.port()));
    ASSERT_TRUE(b.Connect(s.port()));
    EXPECT_EQ(a.Ask({{"cmd", "latest"}})["ok"], true);
    EXPECT_EQ(b.Ask({{"cmd", "latest"}})["ok"], true);
    ASSERT_TRUE(stranger.Connect(s.port()));
    EXPECT_EQ(ErrorCode(stranger.Ask({{"cmd", "latest"}})), "too_many_clients");
    EXPECT_TRUE(stranger.WaitEof());
    ASSERT_TRUE(gateway.Connect(s.port()));
    const json r = gateway.Ask({{"cmd", "auth"}, {"token", "s3cret"}});
    EXPECT_EQ(r["ok"], true) << r.dump();
    EXPECT_EQ(r["authenticated"], true);
    EXPECT_EQ(s.Stats().dropped.at("probation"), 1U);
    // Without a configured token there is no way in, and `auth` says why.
    LoopServer open(TestConfig());
    open.Start();
    Client c;
    ASSERT_TRUE(c.Connect(open.port()));
    EXPECT_EQ(ErrorCode(c.Ask({{"cmd", "auth"}})), "unavailable");
    EXPECT_EQ(ErrorCode(c.Ask({{"cmd", "auth"}, {"token", "x"}})), "unauthorized");
}

// Refused tokens reach the daemon's log, at most once per interval, with the count held back.
TEST(JsonServer, RefusedTokensAreLoggedRateLimited) {
    ServerSection cfg = TestConfig();
    cfg.control_token = "s3cret";
    cfg.auth_log_interval_s = 3600.0;
    LoopServer s(cfg);
    std::vector<std::string> lines;
    s.server().SetLogHandler([&](const std::string& l) { lines.push_back(l); });
    s.Start();
    Client c;
    ASSERT_TRUE(c.Connect(s.port()));
    for (int i = 0; i < 5; ++i) {
        EXPECT_EQ(ErrorCode(c.Ask({{"cmd", "scan"}, {"token", "guess" + std::to_string(i)}})),
                  "unauthorized");
    }
    EXPECT_EQ(ErrorCode(c.Ask({{"cmd", "scan"}})), "unauthorized");  // no token at all
    const std::vector<std::string> got = s.Run([&] { return lines; });
    ASSERT_EQ(got.size(), 1U);
    EXPECT_NE(got[0].find("127.0.0.1:"), std::string::npos) << got[0];
    EXPECT_NE(got[0].find("\"scan\""), std::string::npos) << got[0];
    EXPECT_EQ(s.Stats().auth_failures, 6U);

    // Interval 0: each one is a line, and the count says how many in all.
    ServerSection every = cfg;
    every.auth_log_interval_s = 0.0;
    LoopServer s2(every);
    std::vector<std::string> lines2;
    s2.server().SetLogHandler([&](const std::string& l) { lines2.push_back(l); });
    s2.Start();
    Client d;
    ASSERT_TRUE(d.Connect(s2.port()));
    for (int i = 0; i < 3; ++i) {
        (void)d.Ask({{"cmd", "status"}, {"token", "nope"}});
    }
    const std::vector<std::string> got2 = s2.Run([&] { return lines2; });
    ASSERT_EQ(got2.size(), 3U);
    EXPECT_NE(got2[2].find("3 in all"), std::string::npos) << got2[2];
}

TEST(JsonServerMeasure, RepliesPerSecondAndMemoryWith64Clients) {
    ServerSection cfg = TestConfig();
    cfg.max_clients = 64;
    cfg.max_requests_per_s = 1e9;
    LoopServer s(cfg);
    s.Start();
    s.Publish(MakeCycle(1, 2000));  // a realistic cycle is about 2 KB

    Client one;
    ASSERT_TRUE(one.Connect(s.port()));
    constexpr int kRoundTrips = 5000;
    auto t0 = Clock::now();
    for (int i = 0; i < kRoundTrips; ++i) {
        ASSERT_EQ(one.Ask({{"cmd", "latest"}, {"id", i}})["id"], i);
    }
    const double rt_s = std::chrono::duration<double>(Clock::now() - t0).count();

    constexpr int kPipelined = 20000;
    std::string batch;
    for (int i = 0; i < kPipelined; ++i) {
        batch += "{\"cmd\":\"latest\",\"id\":" + std::to_string(i) + "}\n";
    }
    t0 = Clock::now();
    std::thread writer([&] { one.Send(batch); });
    for (int i = 0; i < kPipelined; ++i) {
        if (!one.ReadLine()) {
            ADD_FAILURE() << "pipelined reply " << i << " missing";
            one.Abort();
            break;
        }
    }
    writer.join();
    const double pipe_s = std::chrono::duration<double>(Clock::now() - t0).count();

    const long rss0 = RssKiB();
    const std::size_t heap0 = mallinfo2().uordblks;
    std::vector<std::unique_ptr<Client>> many;
    for (int i = 0; i < 63; ++i) {
        many.push_back(std::make_unique<Client>());
        ASSERT_TRUE(many.back()->Connect(s.port()));
        ASSERT_EQ(many.back()->Ask({{"cmd", "subscribe"}})["ok"], true);
    }
    t0 = Clock::now();
    constexpr uint64_t kFanout = 200;
    for (uint64_t seq = 2; seq < 2 + kFanout; ++seq) {
        s.Publish(MakeCycle(seq, 2000));
        for (auto& c : many) {
            ASSERT_EQ(c->ReadJson()["seq"], seq);
        }
    }
    const double fan_s = std::chrono::duration<double>(Clock::now() - t0).count();
    const long rss1 = RssKiB();
    const std::size_t heap1 = mallinfo2().uordblks;
    std::cout << "[ measure  ] one client, request/reply round trips: " << kRoundTrips / rt_s
              << " replies/s\n"
              << "[ measure  ] one client, pipelined: " << kPipelined / pipe_s << " replies/s\n"
              << "[ measure  ] 63 subscribers, 2 KB cycles: " << kFanout / fan_s
              << " cycles/s delivered to all (" << kFanout * 63 / fan_s << " lines/s)\n"
              << "[ measure  ] RSS (server and clients in one process) " << rss0 << " KiB -> "
              << rss1 << " KiB with 64 clients connected; heap in use grew by "
              << (static_cast<double>(heap1) - static_cast<double>(heap0)) / 1024.0
              << " KiB for 63 more clients (server and test clients)\n";
    EXPECT_EQ(s.Stats().connected, 64U);
}

}  // namespace
}  // namespace hatch::daemon
