// The commissioning page's HTTP server: static files, server-sent events, Prometheus metrics,
// JSON views and token-gated actions, on the caller's io_context. Nothing here blocks the loop:
// static files are read once at construction, every socket operation is asynchronous, and every
// provider or action callback runs on the loop thread and must itself be quick (the daemon's own
// status and config objects are).
//
// What a misbehaving client can cost is bounded: connections (max_connections, events clients
// among them by max_event_clients), header and body bytes, the time a request may take to arrive
// (a slow-loris client is closed after request_timeout_s whatever it sends), the time a response
// may take to leave, and the bytes queued for an events client (a browser that does not read is
// dropped and counted, never allowed to hold memory or slow the others).
#pragma once

// Boost 1.74 asio uses std::exchange without including <utility> under C++20.
#include <utility>

#include <boost/asio/io_context.hpp>
#include <nlohmann/json.hpp>

#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

namespace hatch::daemon::web {

/// The `http:` section of hatchd.yaml (README.md in this folder has the keys and checks).
struct HttpConfig {
    bool enabled = false;
    /// An IP literal (v4 or v6). Loopback by default: the page offers control to the token holder
    /// only, but what it shows is the site's configuration.
    std::string bind = "127.0.0.1";
    uint16_t port = 8080;  ///< 0: any free port (tests)
    /// Folder of the page's files, read once at start (empty: no static files, only the API).
    std::string static_dir;
    /// Actions need this in `X-Hatch-Token` (or `Authorization: Bearer`). Empty: every action is
    /// refused, even on loopback, since any web page the engineer opens could post to it.
    std::string control_token;
    /// Host names a request may name besides IP literals and `localhost` (a DNS-rebinding page
    /// names its own host and is refused).
    std::vector<std::string> allowed_host_names;
    std::size_t max_connections = 32;
    std::size_t max_event_clients = 8;  ///< of max_connections
    std::size_t max_header_bytes = 8192;
    std::size_t max_body_bytes = 4096;
    /// From the moment a request is awaited until it has been read whole (idle keep-alive
    /// included): a slow-loris client is closed after this whatever it trickles in.
    double request_timeout_s = 10.0;
    double write_timeout_s = 10.0;  ///< a response, or one event, that cannot leave in this time
    /// Bytes waiting for one events client; more and the client is dropped (slow or gone).
    std::size_t event_queue_bytes = std::size_t{2} << 20;
    double event_keepalive_s = 15.0;  ///< a comment line so that proxies and dead peers show
    std::size_t max_static_bytes = 4u << 20;  ///< the static folder, in total

    /// Throws std::invalid_argument naming the first bad field (`http.bind` when not an IP
    /// literal).
    void Validate() const;
};

/// What an action callback answers; `ok` false gives HTTP 409 with the code and message.
struct ActionReply {
    bool ok = true;
    std::string code;     ///< "busy", "stopped", "unavailable", ... when not ok
    std::string message;  ///< for a person
    nlohmann::json data = nlohmann::json::object();
};

struct HttpServerStats {
    uint64_t connections_accepted = 0;
    uint64_t connections_refused = 0;  ///< over max_connections: closed at once
    uint64_t connections_open = 0;
    uint64_t requests = 0;
    uint64_t responses_2xx = 0, responses_4xx = 0, responses_5xx = 0;
    uint64_t bad_requests = 0;  ///< unparsable, headers or body too large
    uint64_t request_timeouts = 0;
    uint64_t write_timeouts = 0;
    uint64_t event_clients = 0;          ///< connected now
    uint64_t event_clients_total = 0;    ///< ever connected
    uint64_t event_clients_refused = 0;  ///< over max_event_clients
    uint64_t event_clients_dropped = 0;  ///< too slow: their queue overflowed or a write timed out
    uint64_t events_published = 0;
    uint64_t event_bytes_sent = 0;
    uint64_t actions_ok = 0, actions_refused = 0;  ///< refused: by the callback (409)
    uint64_t auth_failures = 0;                    ///< actions without the right token
    uint64_t bytes_sent = 0;
};

class HttpServer {
  public:
    using JsonProvider = std::function<nlohmann::json()>;
    using TextProvider = std::function<std::string()>;
    using Action = std::function<ActionReply(const nlohmann::json& body)>;

    /// Validates the config, reads the static folder, opens and binds the socket (listening
    /// starts with Start). @throw std::invalid_argument (config), std::runtime_error naming the
    /// address or the file that failed.
    HttpServer(boost::asio::io_context& io, const HttpConfig& config);
    ~HttpServer();
    HttpServer(const HttpServer&) = delete;
    HttpServer& operator=(const HttpServer&) = delete;

    /// GET /api/<name>: the provider's JSON (e.g. "status", "config", "view", "history").
    void SetJsonProvider(const std::string& name, JsonProvider provider);
    /// GET /metrics: the Prometheus text (metrics.hpp builds it).
    void SetMetricsProvider(TextProvider provider);
    /// POST /api/actions/<name> with the token: e.g. "scan", "stop". The body, when there is
    /// one, must be a JSON object; it is passed on ({} otherwise).
    void SetAction(const std::string& name, Action action);

    /// One event to every /events client, as `event: <name>` with `data: <json>` on one line.
    /// `sticky`: kept and sent first to every client that connects later (the last cycle and
    /// its view, so a page opened between cycles draws at once).
    void Publish(const std::string& event, const nlohmann::json& data, bool sticky = true);

    void Start();  ///< accepts; call on (or before running) the loop
    void Stop();   ///< closes the listener and every connection; idempotent; on the loop

    uint16_t port() const;  ///< the bound port (useful with port 0)
    HttpServerStats stats() const;
    /// The same as JSON, for the daemon's status.
    nlohmann::json StatsJson() const;

    struct Impl;

  private:
    std::shared_ptr<Impl> impl_;
};

/// Constant-time comparison: the time taken does not depend on where the strings differ.
bool TokenEquals(const std::string& given, const std::string& expected);

}  // namespace hatch::daemon::web
