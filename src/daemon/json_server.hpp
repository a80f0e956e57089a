// The JSON socket for the PLC gateway (design.md "JSON over TCP",
// "Security"): newline-delimited JSON on TCP, one object a line, UTF-8.
//
// Everything runs on the caller's io_context thread (design.md "The flow": one loop runs the
// data path and the server) and nothing here ever blocks it: reads and writes are asynchronous,
// every client has a bounded queue, and a client that falls too far behind is dropped rather
// than waited for. Errors on the wire are replies, never exceptions; the connection survives
// every one of them except a queue overflow.
//
// Capacity (unattended years on a PLC network): connections that never send a request are
// closed after server.first_request_timeout_s, silent ones after server.idle_timeout_s (a
// subscriber is kept alive by the cycles it is sent), vanished peers by TCP keepalive. A
// client that shows the control token (in any request, or `auth`) moves to a pool of
// server.max_control_clients slots that no anonymous client can take; when every anonymous
// slot is full, a newcomer closes the oldest connection that has sent nothing yet, or is let
// into a free control slot on probation (its first request must carry the token). So no
// number of idle or slow clients can keep the PLC gateway out (json_server_test.cpp).
#pragma once

// Boost 1.74 asio uses std::exchange without including <utility> under C++20.
#include <utility>

#include <boost/asio.hpp>
#include <nlohmann/json.hpp>

#include <cstddef>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <string_view>

#include "config.hpp"
#include "json_request.hpp"  // PlatformUpdate, IsValidUtf8 and the line parser

namespace hatch::daemon {

/// What a control callback (scan, set_platform) answers. On failure, `code` and `message` go
/// into the reply's "error"; on success, `data` (when an object) is merged into the reply.
struct ControlReply {
    bool ok = true;
    std::string code;  ///< e.g. "busy", "unavailable"; empty when ok
    std::string message;
    nlohmann::json data = nlohmann::json::object();
};

using StatusProvider = std::function<nlohmann::json()>;
using ScanHandler = std::function<ControlReply(const nlohmann::json& request)>;
using PlatformHandler = std::function<ControlReply(const PlatformUpdate& update)>;
/// Any further command (e.g. `debug_images`): gets the whole request, answers like a control.
using CommandHandler = std::function<ControlReply(const nlohmann::json& request)>;
/// A line for the daemon's log (refused tokens, already rate-limited by the server).
using LogHandler = std::function<void(const std::string& line)>;

/// The server's own counters (the "clients" section of `status`).
struct JsonServerStats {
    uint64_t accepted = 0;   ///< connections taken (including those refused for max_clients)
    uint64_t connected = 0;  ///< open now
    uint64_t subscribers = 0;
    std::map<std::string, uint64_t> dropped;  ///< closed by the server, by reason
    uint64_t requests = 0;                    ///< complete lines handled
    std::map<std::string, uint64_t> errors;   ///< error replies, by code
    uint64_t published = 0;                   ///< cycles given to Publish
    uint64_t lines_sent = 0;                  ///< lines fully written to clients
    uint64_t authenticated = 0;               ///< open connections that showed the token
    uint64_t auth_failures = 0;               ///< wrong or missing tokens
};

class JsonServer {
  public:
    /// Opens the listening socket on config.bind:config.port (an IPv4 or IPv6 literal; port 0
    /// picks an ephemeral one, see port()).
    /// @throw std::invalid_argument naming the server.* field for a value out of range or a
    /// bind address that is not a literal; std::runtime_error when the socket cannot be bound.
    JsonServer(boost::asio::io_context& io, const ServerSection& config);
    ~JsonServer();
    JsonServer(const JsonServer&) = delete;
    JsonServer& operator=(const JsonServer&) = delete;

    /// The callbacks run on the io_context thread and must not block. Register before Start().
    void SetStatusProvider(StatusProvider provider);
    void SetScanHandler(ScanHandler handler);
    void SetPlatformHandler(PlatformHandler handler);
    /// Registers `cmd` (not one of the built-in ones); `control` commands need the token.
    void SetCommandHandler(const std::string& cmd, CommandHandler handler, bool control);
    /// Where refused tokens are reported (at most once per server.auth_log_interval_s).
    void SetLogHandler(LogHandler handler);

    /// Begin accepting. Call once, on (or before running) the io_context thread.
    void Start();
    /// Close the acceptor and every client; the io_context can then run out. Idempotent.
    void Stop();

    /// Stores the cycle in the bounded history and queues its line to every subscriber. The
    /// cycle's "seq" (an unsigned integer) orders the stream; without one the server numbers it
    /// after the previous cycle. Never throws on the content (invalid UTF-8 is replaced).
    void Publish(const nlohmann::json& cycle);

    /// The port actually bound (useful with port 0).
    uint16_t port() const;
    JsonServerStats stats() const;
    /// The "clients" part of `status`, as the `status` reply carries it (the page's status too).
    nlohmann::json ClientsJson() const;

    struct Impl;  // public only so the .cpp's session type can name it

  private:
    std::shared_ptr<Impl> impl_;
};

/// Same length and same bytes, in time that depends only on the lengths ("Security":
/// the control token is compared in constant time).
bool ConstantTimeEquals(std::string_view a, std::string_view b);

}  // namespace hatch::daemon
