// The JSON socket for the PLC gateway (tools/hatchctl/README.md "The protocol", "Limits and
// why"): newline-delimited JSON on TCP, one object a line, UTF-8.
//
// Everything runs on the caller's io_context thread (one loop runs the data path and the
// server) and nothing here ever blocks it: reads and writes are asynchronous, every client has
// a bounded queue, and a client that falls too far behind is dropped rather than waited for, so
// that no client can stall the data path. Errors on the wire are replies, never exceptions; the
// connection survives every one of them except a queue overflow.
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
#include "json_commands.hpp"  // what the requests answer, the handler types and the stats
#include "json_request.hpp"   // PlatformUpdate, IsValidUtf8 and the line parser

namespace hatch::daemon {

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
    /// cycle's "seq" (a non-negative integer) orders the stream; without one the server numbers it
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

}  // namespace hatch::daemon
