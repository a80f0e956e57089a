// The JSON socket's commands (tools/hatchctl/README.md), apart from the connections they come
// on. json_server.cpp owns the sockets, the queues, the timeouts, the pools and the token gate;
// this file decides what a request answers, from the cycles published so far and the daemon's
// handlers. It holds no socket, so every command is tested without one (json_commands_test).
#pragma once

#include <nlohmann/json.hpp>

#include <cstddef>
#include <cstdint>
#include <deque>
#include <functional>
#include <map>
#include <memory>
#include <string>
#include <string_view>

#include "config.hpp"
#include "json_request.hpp"  // PlatformUpdate and the request's members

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

/// One JSON text and its '\n', shared by every client it goes to (a cycle is dumped once).
using JsonLine = std::shared_ptr<const std::string>;
/// The text on the wire. Never throws: invalid UTF-8 in a value becomes U+FFFD.
std::string DumpJson(const nlohmann::json& j);
JsonLine MakeJsonLine(const nlohmann::json& j);

/// The connection a request came on, as a command sees it.
class CommandPeer {
  public:
    /// Queues one line to this client.
    virtual void Send(JsonLine line) = 0;
    virtual void SetSubscribed(bool on) = 0;
    /// Lines queued and not yet written: a replay of the history must fit beside them.
    virtual std::size_t QueuedLines() const = 0;
    virtual bool Authenticated() const = 0;
    /// The peer's address:port, for the log.
    virtual const std::string& Address() const = 0;

  protected:
    ~CommandPeer() = default;
};

class CommandDispatcher {
  public:
    struct Held {
        uint64_t seq = 0;
        JsonLine line;
    };

    /// `config` and `stats` must outlive the dispatcher (the server's own).
    CommandDispatcher(const ServerSection& config, JsonServerStats& stats);

    void SetStatusProvider(StatusProvider provider) { status_provider_ = std::move(provider); }
    void SetScanHandler(ScanHandler handler) { scan_handler_ = std::move(handler); }
    void SetPlatformHandler(PlatformHandler handler) { platform_handler_ = std::move(handler); }
    /// @throw std::invalid_argument for a built-in command's name or an empty handler.
    void SetCommandHandler(const std::string& cmd, CommandHandler handler, bool control);
    /// A wrong or missing control token (peer address, command): the server counts and logs it.
    void SetAuthFailedHandler(std::function<void(const std::string&, const std::string&)> h) {
        auth_failed_ = std::move(h);
    }
    /// The "clients" part of `status`, which only the server knows.
    void SetClientsProvider(std::function<nlohmann::json()> provider) {
        clients_ = std::move(provider);
    }

    /// Keeps a published cycle in the bounded history and returns its line. The cycle's "seq"
    /// (a non-negative integer) orders the stream; without one it follows the previous cycle.
    JsonLine Remember(const nlohmann::json& cycle);
    const std::deque<Held>& history() const { return history_; }

    /// Answers one request that passed the server's gate (parsed, rate-limited, any token
    /// shown already checked): its replies go to `peer`.
    void Dispatch(CommandPeer& peer,
                  const std::string& cmd,
                  const nlohmann::json& request,
                  const nlohmann::json& id);

    /// The request carries the configured control token (compared in constant time); false
    /// when none is configured.
    bool TokenMatches(const nlohmann::json& request) const;

    void ReplyOk(CommandPeer& peer, const nlohmann::json& id, const nlohmann::json& data) const;
    /// Counted in the stats' errors by `code`.
    void ReplyError(CommandPeer& peer,
                    const nlohmann::json& id,
                    const std::string& code,
                    const std::string& message) const;

  private:
    void Latest(CommandPeer& peer, const nlohmann::json& id) const;
    void History(CommandPeer& peer, const nlohmann::json& req, const nlohmann::json& id) const;
    void Subscribe(CommandPeer& peer, const nlohmann::json& req, const nlohmann::json& id) const;
    void Status(CommandPeer& peer, const nlohmann::json& id) const;
    void Auth(CommandPeer& peer, const nlohmann::json& id) const;
    bool Authorised(CommandPeer& peer, const nlohmann::json& req, const nlohmann::json& id) const;
    void SetPlatform(CommandPeer& peer, const nlohmann::json& req, const nlohmann::json& id) const;
    /// Runs a control callback; none registered is "unavailable", a throwing one "internal".
    void Control(CommandPeer& peer,
                 const nlohmann::json& id,
                 const std::function<bool(ControlReply&)>& call) const;

    struct Extra {
        CommandHandler handler;
        bool control = false;
    };

    const ServerSection& config_;
    JsonServerStats& stats_;
    std::deque<Held> history_;  // oldest first, at most config.history_cycles
    bool have_seq_ = false;
    uint64_t last_seq_ = 0;
    StatusProvider status_provider_;
    ScanHandler scan_handler_;
    PlatformHandler platform_handler_;
    std::map<std::string, Extra, std::less<>> extra_handlers_;
    std::function<void(const std::string&, const std::string&)> auth_failed_;
    std::function<nlohmann::json()> clients_;
};

/// Same length and same bytes, in time that depends only on the lengths ("Security":
/// the control token is compared in constant time).
bool ConstantTimeEquals(std::string_view a, std::string_view b);

}  // namespace hatch::daemon
