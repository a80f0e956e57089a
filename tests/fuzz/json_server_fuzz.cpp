// libFuzzer target for the JSON socket end to end (JSON request parsing
// and dispatch): a real JsonServer on an io_context, a real loopback TCP client, the fuzz input
// sent as the request stream in chunks of fuzzed sizes (so lines are split across reads),
// cycles published in between. Everything runs on this one thread: the loop is driven by hand.
//
// Input: byte 0 = flags (token on, low rate limit, short line limit, cycles to publish, cycles
// without seq), byte 1 = chunking seed, the rest = bytes sent to the server. A final
// "\n" + sentinel request is appended. Checked on every input:
//   - the server answers every request line exactly once, in order (the sentinel's reply is the
//     last one and the number of replies equals the number of non-blank lines, a line over the
//     limit counting once), and never closes the connection (unless it dropped it for a queue
//     overflow, the documented outcome);
//   - every line it sends is a JSON object: a reply with a boolean "ok" (errors with a string
//     code and message) or a published cycle;
//   - its counters agree: requests = non-blank lines within the limit, errors = "ok": false
//     replies;
//   - Stop() lets the loop run out (no work left behind), and ASan/UBSan/LeakSanitizer see
//     nothing.
#include "json_server.hpp"

#include <algorithm>
#include <array>
#include <chrono>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <stdexcept>
#include <string>
#include <string_view>

namespace {

namespace asio = boost::asio;
using tcp = asio::ip::tcp;
using hatch::daemon::ControlReply;
using nlohmann::json;

constexpr std::size_t kMaxInputBytes = 16 * 1024;
constexpr auto kDeadline = std::chrono::seconds(10);

/// A broken promise: says which one on stderr (run-fuzz.sh and the CI digest print lines that
/// start "fuzz check failed"), then traps, which libFuzzer reports as a crash with the input.
[[noreturn]] void Fail(const std::string& what) {
    std::fprintf(stderr, "fuzz check failed: %s\n", what.c_str());
    std::fflush(stderr);
    __builtin_trap();
}

/// Replies the server owes for `stream` (tools/hatchctl/README.md, its limits): one per
/// newline-terminated line that is over the limit or not blank.
struct Expected {
    std::size_t replies = 0;
    std::size_t requests = 0;
};

Expected Count(std::string_view stream, std::size_t max_line) {
    Expected e;
    std::size_t pos = 0;
    while (pos < stream.size()) {
        const std::size_t nl = stream.find('\n', pos);
        if (nl == std::string_view::npos) {
            break;  // the stream always ends with a newline; nothing is left here
        }
        const std::string_view line = stream.substr(pos, nl - pos);
        if (line.size() > max_line) {
            ++e.replies;
        } else if (hatch::daemon::RequestText(line)) {
            ++e.replies;
            ++e.requests;
        }
        pos = nl + 1;
    }
    return e;
}

/// The client: reads every line the server sends and checks its shape as it arrives.
struct Client {
    explicit Client(asio::io_context& io) : socket(io) {}

    void Read() {
        socket.async_read_some(asio::buffer(buf),
                               [this](boost::system::error_code ec, std::size_t n) {
                                   if (ec) {
                                       closed = true;
                                       return;
                                   }
                                   rx.append(buf.data(), n);
                                   std::size_t nl = 0;
                                   while ((nl = rx.find('\n')) != std::string::npos) {
                                       Line(std::string_view(rx).substr(0, nl));
                                       rx.erase(0, nl + 1);
                                   }
                                   Read();
                               });
    }

    void Line(std::string_view text) {
        const json j = json::parse(text, nullptr, false);
        if (j.is_discarded() || !j.is_object()) {
            Fail("the server sent a line that is not a JSON object");
        }
        const auto ok = j.find("ok");
        if (ok == j.end()) {
            if (j.value("type", "") != "cycle") {
                Fail("a line without \"ok\" that is not a cycle");
            }
            ++cycles;
            return;
        }
        if (!ok->is_boolean()) {
            Fail("\"ok\" is not a boolean");
        }
        if (!ok->get<bool>()) {
            const auto err = j.find("error");
            if (err == j.end() || !err->is_object() || !err->contains("code") ||
                !(*err)["code"].is_string() || !err->contains("message") ||
                !(*err)["message"].is_string()) {
                Fail("an error reply without a string code and message");
            }
            ++errors;
        }
        ++replies;
        last_id = j.contains("id") ? j["id"] : json();
    }

    tcp::socket socket;
    std::array<char, 64 * 1024> buf{};
    std::string rx;
    std::size_t replies = 0;
    std::size_t errors = 0;
    std::size_t cycles = 0;
    json last_id;
    bool closed = false;
};

unsigned status_calls = 0;  // reset per input, so a run depends only on its input

void RegisterHandlers(hatch::daemon::JsonServer& server) {
    server.SetStatusProvider([] {
        if (++status_calls % 3 == 0) {
            throw std::runtime_error("status source failed");  // must become "internal"
        }
        return json{{"daemon", {{"uptime_s", status_calls}}}};
    });
    server.SetScanHandler([](const json& req) {
        if (req.contains("throw")) {
            throw std::runtime_error("scan failed");
        }
        ControlReply r;
        if (req.contains("fail")) {
            r.ok = false;
            r.code = req.value("fail", json()).is_string() ? req["fail"].get<std::string>() : "";
            r.message = "refused";
        } else {
            r.data = req.contains("data") ? req["data"] : json{{"scan_id", 1}};
        }
        return r;
    });
    server.SetPlatformHandler([](const hatch::daemon::PlatformUpdate& u) {
        ControlReply r;
        r.data = {{"x_m", u.x_m}, {"y_m", u.y_m}};
        return r;
    });
    server.SetCommandHandler(
        "debug_images",
        [](const json&) {
            ControlReply r;
            r.data = {{"dir", "/tmp/x"}};
            return r;
        },
        true);
    server.SetCommandHandler(
        "echo",
        [](const json& req) {
            if (req.contains("throw")) {
                throw 7;  // not a std::exception
            }
            ControlReply r;
            r.data = {{"echo", req}};
            return r;
        },
        false);
}

void Publish(hatch::daemon::JsonServer& server,
             uint64_t& seq,
             bool with_seq,
             std::string_view reason) {
    json cycle = {{"type", "cycle"}, {"found", false}, {"reason", std::string(reason)}};
    if (with_seq) {
        cycle["seq"] = seq;
    }
    ++seq;
    server.Publish(cycle);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, std::size_t size) {
    if (size < 2 || size > kMaxInputBytes) {
        return 0;
    }
    static uint64_t run = 0;
    ++run;
    status_calls = 0;
    const uint8_t flags = data[0];
    uint32_t chunk_seed = data[1];
    const std::string_view body(reinterpret_cast<const char*>(data + 2), size - 2);

    hatch::daemon::ServerSection cfg;
    cfg.bind = "127.0.0.1";
    cfg.port = 0;
    cfg.history_cycles = 8;
    cfg.control_token = (flags & 1U) != 0 ? "tok" : "";
    cfg.max_requests_per_s = (flags & 2U) != 0 ? 20.0 : 1e9;
    cfg.max_line_bytes = (flags & 4U) != 0 ? 256 : 4096;
    const std::size_t publish_before = (flags >> 3) & 3U;
    const bool publish_between = (flags & 0x20U) != 0;
    const bool with_seq = (flags & 0x40U) == 0;

    const std::string sentinel_id = "fuzz-end-" + std::to_string(run);
    std::string stream(body);
    stream += "\n{\"cmd\":\"latest\",\"id\":\"" + sentinel_id + "\"}\n";
    const Expected expected = Count(stream, cfg.max_line_bytes);

    asio::io_context io;
    hatch::daemon::JsonServer server(io, cfg);
    RegisterHandlers(server);
    server.Start();
    uint64_t seq = 1;
    for (std::size_t i = 0; i < publish_before; ++i) {
        Publish(server, seq, with_seq, body.substr(0, std::min<std::size_t>(body.size(), 40)));
    }

    Client client(io);
    boost::system::error_code ec;
    client.socket.connect(tcp::endpoint(asio::ip::address_v4::loopback(), server.port()), ec);
    if (ec) {
        Fail("connect to the server: " + ec.message());
    }
    client.socket.set_option(asio::socket_base::linger(true, 0), ec);  // RST: no TIME_WAIT
    client.socket.non_blocking(true, ec);
    client.Read();

    const auto deadline = std::chrono::steady_clock::now() + kDeadline;
    const auto check_time = [&] {
        if (std::chrono::steady_clock::now() > deadline) {
            Fail("no reply for 10 s: " + std::to_string(client.replies) + " of " +
                 std::to_string(expected.replies) + " replies");
        }
    };
    std::size_t pos = 0;
    while (pos < stream.size() && !client.closed) {
        static constexpr std::size_t kSizes[] = {1, 2, 7, 64, 255, 256, 257, 1500, 4096, 70000};
        chunk_seed = chunk_seed * 1103515245U + 12345U;
        const std::size_t want = kSizes[(chunk_seed >> 16) % std::size(kSizes)];
        const std::size_t n = std::min(want, stream.size() - pos);
        std::size_t sent = 0;
        while (sent < n && !client.closed) {
            sent +=
                client.socket.write_some(asio::buffer(stream.data() + pos + sent, n - sent), ec);
            if (ec == asio::error::would_block || ec == asio::error::try_again) {
                io.run_one_for(std::chrono::milliseconds(10));  // let the server drain us
                check_time();
            } else if (ec) {
                client.closed = true;
            }
        }
        pos += n;
        io.poll();
        if (publish_between) {
            Publish(server, seq, with_seq, stream.substr(pos - n, std::min<std::size_t>(n, 40)));
        }
    }
    while (client.replies < expected.replies && !client.closed) {
        io.run_one_for(std::chrono::milliseconds(100));
        check_time();
    }
    const hatch::daemon::JsonServerStats stats = server.stats();
    if (stats.dropped.count("queue_overflow") == 0) {
        if (client.replies != expected.replies || client.last_id != sentinel_id) {
            // A request went unanswered, or one was answered twice, or the connection closed.
            Fail(std::to_string(client.replies) + " replies for " +
                 std::to_string(expected.replies) + " lines, last id " + client.last_id.dump() +
                 ", closed " + (client.closed ? "yes" : "no") + ", drops " +
                 json(stats.dropped).dump());
        }
        if (stats.requests != expected.requests) {
            Fail("server counted " + std::to_string(stats.requests) + " requests for " +
                 std::to_string(expected.requests));
        }
        std::size_t error_count = 0;
        for (const auto& [code, n] : stats.errors) {
            error_count += n;
        }
        if (error_count != client.errors) {
            Fail("server counted " + std::to_string(error_count) + " errors, client saw " +
                 std::to_string(client.errors));
        }
    }
    client.socket.close(ec);
    server.Stop();
    io.run_for(std::chrono::seconds(5));
    if (!io.stopped()) {
        Fail("Stop() left work on the loop after 5 s");
    }
    return 0;
}
