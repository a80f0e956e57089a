#include "json_server.hpp"

#include <netinet/in.h>
#include <netinet/tcp.h>
#include <sys/socket.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <deque>
#include <stdexcept>
#include <vector>

namespace hatch::daemon {

namespace asio = boost::asio;
using tcp = asio::ip::tcp;
using nlohmann::json;

namespace {

// One read's buffer per client: small, so 64 idle clients cost little (lines longer than a
// chunk are assembled in the session's line buffer, up to max_line_bytes).
constexpr std::size_t kReadChunkBytes = 16 * 1024;
// A dropped client gets this long to take its final error line before the socket is closed.
constexpr auto kDropLinger = std::chrono::seconds(2);
// After a failed accept (e.g. EMFILE) wait before trying again instead of spinning the loop.
constexpr auto kAcceptRetry = std::chrono::milliseconds(100);
// Lines handed to one gathered write.
constexpr std::size_t kMaxGather = 64;
// A client's requests wait (TCP pushes back) while this much of its output is queued, so a
// client pipelining `history` requests cannot make the server hold queue-lines x history bytes.
constexpr std::size_t kPauseQueuedBytes = std::size_t{1} << 20;

using Line = JsonLine;

json CountsToJson(const std::map<std::string, uint64_t>& counts) {
    json j = json::object();
    for (const auto& [k, v] : counts) {
        j[k] = v;
    }
    return j;
}

}  // namespace

// ---------------------------------------------------------------- the server's state

class Session;

struct JsonServer::Impl : std::enable_shared_from_this<Impl> {
    Impl(asio::io_context& io_in, const ServerSection& c)
        : io(io_in), config(c), acceptor(io_in), retry_timer(io_in), sweep_timer(io_in) {
        // The commands own no connection: what they report of the connections comes from here.
        commands.SetAuthFailedHandler(
            [this](const std::string& peer, const std::string& cmd) { AuthFailed(peer, cmd); });
        commands.SetClientsProvider([this] { return ClientsJson(); });
    }

    void Accept();
    void Admit(tcp::socket socket);
    void Refuse(tcp::socket& socket);
    /// Sessions open and not on their way out, in the anonymous or the control pool.
    std::size_t PoolSize(bool control) const;
    /// Closes the oldest connection that has not sent a request yet (a slow or idle one);
    /// false when there is none.
    bool EvictOldestSilent();
    /// Moves `id` into the control pool (making room there by closing the pool's least
    /// recently active other member when it is full).
    void Authenticate(uint64_t id);
    void Sweep();
    void ArmSweep();
    void AuthFailed(const std::string& peer, const std::string& cmd);
    void Publish(const json& cycle);
    void Stop();
    void Closed(uint64_t id) { sessions.erase(id); }
    JsonServerStats Stats() const;
    json ClientsJson() const;

    asio::io_context& io;
    ServerSection config;
    tcp::acceptor acceptor;
    asio::steady_timer retry_timer;
    asio::steady_timer sweep_timer;  // first-request and idle timeouts
    uint16_t bound_port = 0;
    LogHandler log_handler;
    std::chrono::steady_clock::time_point last_auth_log{};
    uint64_t auth_log_held = 0;  // refusals not logged since the last line
    bool running = false;
    std::map<uint64_t, std::shared_ptr<Session>> sessions;
    uint64_t next_id = 1;
    JsonServerStats stats;
    CommandDispatcher commands{config, stats};  // after what it refers to
};

// ---------------------------------------------------------------- one client

class Session final : public std::enable_shared_from_this<Session>, public CommandPeer {
  public:
    Session(JsonServer::Impl& server, tcp::socket socket, uint64_t id, bool probation)
        : server_(&server),
          socket_(std::move(socket)),
          linger_(server.io),
          rx_(kReadChunkBytes),
          id_(id),
          tokens_(Burst()),
          last_refill_(std::chrono::steady_clock::now()),
          connected_at_(last_refill_),
          last_activity_(last_refill_),
          control_pool_(probation) {
        boost::system::error_code ec;
        const tcp::endpoint peer = socket_.remote_endpoint(ec);
        peer_ =
            ec ? std::string("?") : peer.address().to_string() + ":" + std::to_string(peer.port());
    }

    void Start() { Read(); }
    bool subscribed() const { return subscribed_ && !closing_ && !closed_; }
    /// Still counted against a pool: open and not being dropped.
    bool live() const { return !closing_ && !closed_; }
    bool control_pool() const { return control_pool_; }
    bool authenticated() const { return authenticated_; }
    bool got_request() const { return got_request_; }
    std::chrono::steady_clock::time_point connected_at() const { return connected_at_; }
    std::chrono::steady_clock::time_point last_activity() const { return last_activity_; }
    void JoinControlPool() {
        control_pool_ = true;
        authenticated_ = true;
    }

    /// Timeouts, checked by the server's sweep.
    void CheckTimeouts(std::chrono::steady_clock::time_point now) {
        if (!live()) {
            return;
        }
        const auto since = [&](std::chrono::steady_clock::time_point t) {
            return std::chrono::duration<double>(now - t).count();
        };
        const ServerSection& c = server_->config;
        if (!got_request_ && since(connected_at_) > c.first_request_timeout_s) {
            Drop("first_request_timeout", "timeout",
                 "no request within " + Seconds(c.first_request_timeout_s));
        } else if (since(last_activity_) > c.idle_timeout_s) {
            Drop("idle_timeout", "timeout",
                 "nothing received for " + Seconds(c.idle_timeout_s) +
                     " (send a request or a blank line to stay connected)");
        }
    }

    /// Closed to make room for a newer connection: one line if it fits at once, then closed.
    void Evict(const std::string& reason, const std::string& message) {
        if (!live()) {
            return;
        }
        ++server_->stats.dropped[reason];
        if (!writing_) {
            const std::string line =
                DumpJson({{"ok", false},
                          {"error", {{"code", "too_many_clients"}, {"message", message}}}}) +
                "\n";
            boost::system::error_code ignored;
            socket_.non_blocking(true, ignored);
            socket_.write_some(asio::buffer(line), ignored);
        }
        Close(true);
    }

    /// Queue a published cycle; a client whose queue is full is dropped ("a slow
    /// client has a bounded queue and is dropped when it overflows, never stalling the loop").
    void Deliver(const Line& line) {
        if (!subscribed()) {
            return;
        }
        if (queue_.size() >= server_->config.client_queue_lines) {
            Drop("queue_overflow", "client queue overflow: read faster or ask for history");
            return;
        }
        Push(line);
    }

    /// Close now. `tell_server` is false when the server is clearing its own table (Stop()).
    void Close(bool tell_server) {
        if (closed_) {
            return;
        }
        closed_ = true;
        boost::system::error_code ignored;
        linger_.cancel();
        socket_.shutdown(tcp::socket::shutdown_both, ignored);
        socket_.close(ignored);
        if (tell_server) {
            server_->Closed(id_);  // may release the last owner but one: callers hold `self`
        }
    }

  private:
    double Burst() const { return std::max(1.0, server_->config.max_requests_per_s); }
    /// Requests wait once half the queue is taken, so a subscriber that also pipelines
    /// requests always has room left for the cycles it subscribed to.
    bool QueueFull() const {
        return queue_.size() * 2 >= server_->config.client_queue_lines ||
               queued_bytes_ >= kPauseQueuedBytes;
    }
    void Forget(std::size_t from, std::size_t to) {
        for (std::size_t i = from; i < to; ++i) {
            queued_bytes_ -= queue_[i]->size();
        }
        queue_.erase(queue_.begin() + static_cast<std::ptrdiff_t>(from),
                     queue_.begin() + static_cast<std::ptrdiff_t>(to));
    }

    void Read() {
        reading_ = true;
        socket_.async_read_some(
            asio::buffer(rx_), [self = shared_from_this()](boost::system::error_code ec,
                                                           std::size_t n) { self->OnRead(ec, n); });
    }

    void OnRead(boost::system::error_code ec, std::size_t n) {
        reading_ = false;
        if (closed_ || closing_) {
            return;
        }
        if (ec) {
            // EOF or a reset: the peer left. Replies still queued go out first (a client may
            // half-close after its last request), then the socket is closed.
            peer_gone_ = true;
            if (queue_.empty()) {
                Close(true);
            }
            return;
        }
        rx_pos_ = 0;
        rx_end_ = n;
        ProcessInput();
    }

    /// Handle the complete lines of the read buffer while the queue has room for their
    /// replies; when it has none, stop reading until writes drain (back-pressure on the
    /// client's requests, so a pipelining client is slowed by TCP rather than dropped).
    void ProcessInput() {
        const std::size_t max_line = server_->config.max_line_bytes;
        while (rx_pos_ < rx_end_ && !closed_ && !closing_) {
            if (QueueFull()) {
                paused_ = true;
                return;
            }
            const char* begin = rx_.data() + rx_pos_;
            const char* end = rx_.data() + rx_end_;
            const char* nl = std::find(begin, end, '\n');
            const auto part = static_cast<std::size_t>(nl - begin);
            if (!discarding_) {
                if (line_.size() + part > max_line) {
                    // A line over the limit gets an error, the rest of it is skipped.
                    discarding_ = true;
                    line_.clear();
                    line_.shrink_to_fit();
                    ReplyError(json(), "line_too_long",
                               "request line longer than " + std::to_string(max_line) + " bytes");
                } else {
                    line_.append(begin, part);
                }
            }
            rx_pos_ += part;
            if (nl == end) {
                break;
            }
            ++rx_pos_;  // the newline
            if (discarding_) {
                discarding_ = false;
            } else {
                std::string line;
                line.swap(line_);
                HandleLine(line);
            }
        }
        if (!closed_ && !closing_ && rx_pos_ >= rx_end_ && !reading_) {
            paused_ = false;
            Read();
        }
    }

    bool TakeToken() {
        // Token bucket per client: a burst of one second's worth.
        const auto now = std::chrono::steady_clock::now();
        const double dt_s = std::chrono::duration<double>(now - last_refill_).count();
        last_refill_ = now;
        tokens_ = std::min(Burst(), tokens_ + dt_s * server_->config.max_requests_per_s);
        if (tokens_ < 1.0) {
            return false;
        }
        tokens_ -= 1.0;
        return true;
    }

    static std::string Seconds(double s) {
        char buf[32];
        std::snprintf(buf, sizeof buf, "%g s", s);
        return buf;
    }

    void HandleLine(std::string_view line) {
        last_activity_ = std::chrono::steady_clock::now();
        const std::optional<std::string_view> text = RequestText(line);
        if (!text) {
            return;  // blank lines are keep-alives, not requests
        }
        const bool first = !got_request_;
        got_request_ = true;
        ++server_->stats.requests;
        const bool allowed = TakeToken();
        const ParsedRequest parsed =
            ParseRequest(*text, allowed, server_->config.max_requests_per_s);
        if (!parsed.ok) {
            if (first && control_pool_ && !authenticated_) {
                Probation(parsed.id);
                return;
            }
            ReplyError(parsed.id, parsed.error_code, parsed.error_message);
            return;
        }
        // A token in any request authenticates the connection (or is refused): that is how a
        // client earns a slot no anonymous client can take.
        if (parsed.request.contains("token")) {
            if (!server_->commands.TokenMatches(parsed.request)) {
                server_->AuthFailed(peer_, parsed.cmd);
                if (first && control_pool_ && !authenticated_) {
                    Probation(parsed.id);
                    return;
                }
                ReplyError(parsed.id, "unauthorized",
                           "wrong \"token\" (or none is configured: server.control_token)");
                return;
            }
            if (!authenticated_) {
                server_->Authenticate(id_);
            }
        } else if (first && control_pool_ && !authenticated_) {
            Probation(parsed.id);
            return;
        }
        server_->commands.Dispatch(*this, parsed.cmd, parsed.request, parsed.id);
    }

    /// A connection admitted to the control pool while the server was full must show the
    /// token with its first request; otherwise it is told so and closed.
    void Probation(const json& id) {
        (void)id;
        Drop("probation", "too_many_clients",
             "server full: " + std::to_string(server_->config.max_clients) +
                 " clients connected; only a request carrying the control token is taken now");
    }

    // CommandPeer: what a command does to this connection.
    void Send(JsonLine line) override { Push(std::move(line)); }
    void SetSubscribed(bool on) override { subscribed_ = on; }
    std::size_t QueuedLines() const override { return queue_.size(); }
    bool Authenticated() const override { return authenticated_; }
    const std::string& Address() const override { return peer_; }

    void ReplyError(const json& id, const std::string& code, const std::string& message) {
        server_->commands.ReplyError(*this, id, code, message);
    }

    void Push(Line line) {
        queued_bytes_ += line->size();
        queue_.push_back(std::move(line));
        Write();
    }

    /// Stop serving this client: count it, replace what it has not been sent with one final
    /// error line, and close once that is written or after kDropLinger, whichever is first.
    void Drop(const std::string& reason, const std::string& message) {
        Drop(reason, reason, message);
    }
    /// `reason` counts it (dropped.<reason>); `code` is the final line's error code.
    void Drop(const std::string& reason, const std::string& code, const std::string& message) {
        if (closing_ || closed_) {
            return;
        }
        closing_ = true;
        ++server_->stats.dropped[reason];
        Forget(in_flight_, queue_.size());
        Push(MakeJsonLine({{"ok", false}, {"error", {{"code", code}, {"message", message}}}}));
        linger_.expires_after(kDropLinger);
        linger_.async_wait([self = shared_from_this()](boost::system::error_code ec) {
            if (!ec) {
                self->Close(true);
            }
        });
    }

    void Write() {
        if (writing_ || closed_ || queue_.empty()) {
            return;
        }
        gather_.clear();
        in_flight_ = std::min(queue_.size(), kMaxGather);
        for (std::size_t i = 0; i < in_flight_; ++i) {
            gather_.push_back(asio::buffer(*queue_[i]));
        }
        writing_ = true;
        asio::async_write(socket_, gather_,
                          [self = shared_from_this()](boost::system::error_code ec, std::size_t) {
                              self->OnWrite(ec);
                          });
    }

    void OnWrite(boost::system::error_code ec) {
        writing_ = false;
        if (closed_) {
            return;
        }
        if (ec) {
            Close(true);  // the peer went away; nothing more can be sent
            return;
        }
        server_->stats.lines_sent += in_flight_;
        if (subscribed_) {
            last_activity_ = std::chrono::steady_clock::now();  // the cycles keep it alive
        }
        Forget(0, in_flight_);
        in_flight_ = 0;
        if (queue_.empty() && (closing_ || peer_gone_)) {
            Close(true);
            return;
        }
        Write();
        if (paused_ && !QueueFull()) {
            paused_ = false;
            ProcessInput();
        }
    }

    JsonServer::Impl* server_;  // valid while !closed_: Stop() closes every session first
    tcp::socket socket_;
    asio::steady_timer linger_;
    std::vector<char> rx_;
    std::size_t rx_pos_ = 0;
    std::size_t rx_end_ = 0;
    std::string line_;  // the line being assembled, at most max_line_bytes
    bool discarding_ = false;
    std::deque<Line> queue_;  // the first in_flight_ are being written
    std::size_t in_flight_ = 0;
    std::size_t queued_bytes_ = 0;
    std::vector<asio::const_buffer> gather_;
    uint64_t id_;
    double tokens_;
    std::chrono::steady_clock::time_point last_refill_;
    std::chrono::steady_clock::time_point connected_at_;
    std::chrono::steady_clock::time_point last_activity_;  // a line received, or cycles sent
    std::string peer_;
    bool control_pool_ = false;  // counted against max_control_clients
    bool authenticated_ = false;
    bool got_request_ = false;
    bool reading_ = false;
    bool writing_ = false;
    bool paused_ = false;
    bool subscribed_ = false;
    bool peer_gone_ = false;
    bool closing_ = false;  // dropped: only the final line is still to go
    bool closed_ = false;
};

// ---------------------------------------------------------------- the server

void JsonServer::Impl::Accept() {
    acceptor.async_accept(
        [weak = weak_from_this()](boost::system::error_code ec, tcp::socket socket) {
            const auto self = weak.lock();
            if (!self || !self->running) {
                return;
            }
            if (ec) {
                // Out of descriptors or similar: count, wait a little, and try again.
                ++self->stats.dropped["accept_error"];
                self->retry_timer.expires_after(kAcceptRetry);
                self->retry_timer.async_wait([weak](boost::system::error_code timer_ec) {
                    const auto again = weak.lock();
                    if (!timer_ec && again && again->running) {
                        again->Accept();
                    }
                });
                return;
            }
            ++self->stats.accepted;
            self->Admit(std::move(socket));
            self->Accept();
        });
}

std::size_t JsonServer::Impl::PoolSize(bool control) const {
    return static_cast<std::size_t>(
        std::count_if(sessions.begin(), sessions.end(), [control](const auto& entry) {
            return entry.second->live() && entry.second->control_pool() == control;
        }));
}

// Capacity. Anonymous clients share max_clients slots; max_control_clients more are held by
// clients that have shown the control token. When the anonymous slots are full, a newcomer is
// let into a free control slot on probation: its first request must carry the token. And a
// newcomer, when every slot is taken, first closes the oldest connection that has not sent a
// request yet. So idle or slow-loris connections can never keep the gateway out: they hold no
// slot a newcomer cannot take, and a connection holding the token cannot be taken over by
// anyone without it.
void JsonServer::Impl::Admit(tcp::socket socket) {
    const auto place = [this]() -> std::optional<bool> {
        if (PoolSize(false) < static_cast<std::size_t>(config.max_clients)) {
            return false;
        }
        if (!config.control_token.empty() &&
            PoolSize(true) < static_cast<std::size_t>(config.max_control_clients)) {
            return true;
        }
        return std::nullopt;
    };
    std::optional<bool> probation = place();
    if (!probation && EvictOldestSilent()) {
        probation = place();
    }
    if (!probation) {
        Refuse(socket);
        return;
    }
    boost::system::error_code ignored;
    socket.set_option(tcp::no_delay(true), ignored);
    if (config.tcp_keepalive_s > 0.0) {
        // A peer that vanished without a FIN (a cut cable, a PLC powered off) holds its slot
        // only until the probes fail.
        const int idle = std::max(1, static_cast<int>(std::lround(config.tcp_keepalive_s)));
        const int interval = std::max(1, idle / 3);
        const int count = 3;
        socket.set_option(asio::socket_base::keep_alive(true), ignored);
        const int fd = socket.native_handle();
        ::setsockopt(fd, IPPROTO_TCP, TCP_KEEPIDLE, &idle, sizeof idle);
        ::setsockopt(fd, IPPROTO_TCP, TCP_KEEPINTVL, &interval, sizeof interval);
        ::setsockopt(fd, IPPROTO_TCP, TCP_KEEPCNT, &count, sizeof count);
    }
    const uint64_t id = next_id++;
    auto session = std::make_shared<Session>(*this, std::move(socket), id, *probation);
    sessions.emplace(id, session);
    session->Start();
}

bool JsonServer::Impl::EvictOldestSilent() {
    std::shared_ptr<Session> oldest;
    for (const auto& [id, s] : sessions) {
        if (s->live() && !s->got_request() && !s->authenticated() &&
            (!oldest || s->connected_at() < oldest->connected_at())) {
            oldest = s;
        }
    }
    if (!oldest) {
        return false;
    }
    oldest->Evict("evicted",
                  "server full: closed for a newer connection (this one sent no request)");
    return true;
}

void JsonServer::Impl::Authenticate(uint64_t id) {
    const auto me = sessions.find(id);
    if (me == sessions.end()) {
        return;
    }
    const std::shared_ptr<Session> self = me->second;
    if (!self->control_pool() &&
        PoolSize(true) >= static_cast<std::size_t>(config.max_control_clients)) {
        // Room is made by a connection on probation first (it has shown no token), else by
        // the token holder heard from least recently (a gateway's connection from before it
        // restarted, say).
        std::shared_ptr<Session> stale;
        const auto worse = [](const Session& a, const Session& b) {
            if (a.authenticated() != b.authenticated()) {
                return !a.authenticated();
            }
            return a.last_activity() < b.last_activity();
        };
        for (const auto& [other_id, s] : sessions) {
            if (other_id != id && s->live() && s->control_pool() && (!stale || worse(*s, *stale))) {
                stale = s;
            }
        }
        if (stale) {
            stale->Evict(stale->authenticated() ? "evicted_control" : "evicted",
                         "closed for a newer connection presenting the control token");
        }
    }
    self->JoinControlPool();
}

void JsonServer::Impl::ArmSweep() {
    const double shortest = std::min(config.first_request_timeout_s, config.idle_timeout_s);
    const double period_s = std::clamp(shortest / 4.0, 0.01, 0.5);
    sweep_timer.expires_after(std::chrono::duration_cast<std::chrono::steady_clock::duration>(
        std::chrono::duration<double>(period_s)));
    sweep_timer.async_wait([weak = weak_from_this()](boost::system::error_code ec) {
        const auto self = weak.lock();
        if (!ec && self && self->running) {
            self->Sweep();
        }
    });
}

void JsonServer::Impl::Sweep() {
    const auto now = std::chrono::steady_clock::now();
    // CheckTimeouts may close a session, which erases it from the table: walk a copy.
    std::vector<std::shared_ptr<Session>> all;
    all.reserve(sessions.size());
    for (const auto& [id, s] : sessions) {
        all.push_back(s);
    }
    for (const auto& s : all) {
        s->CheckTimeouts(now);
    }
    ArmSweep();
}

void JsonServer::Impl::AuthFailed(const std::string& peer, const std::string& cmd) {
    ++stats.auth_failures;
    if (!log_handler) {
        return;
    }
    const auto now = std::chrono::steady_clock::now();
    const bool first = last_auth_log == std::chrono::steady_clock::time_point{};
    if (!first &&
        std::chrono::duration<double>(now - last_auth_log).count() < config.auth_log_interval_s) {
        ++auth_log_held;
        return;
    }
    std::string line = "json: control token refused from " + peer + " (cmd \"" + cmd + "\")";
    if (auth_log_held > 0) {
        line += "; " + std::to_string(auth_log_held) + " more since the last report";
    }
    line += "; " + std::to_string(stats.auth_failures) + " in all";
    auth_log_held = 0;
    last_auth_log = now;
    try {
        log_handler(line);
    } catch (...) {  // logging must never cost a client its reply
    }
}

void JsonServer::Impl::Refuse(tcp::socket& socket) {
    // One error line, best effort and without blocking: a fresh socket's send buffer is empty.
    ++stats.dropped["max_clients"];
    const std::string line =
        DumpJson({{"ok", false},
                  {"error",
                   {{"code", "too_many_clients"},
                    {"message", "server full: " + std::to_string(config.max_clients) +
                                    " clients connected"}}}}) +
        "\n";
    boost::system::error_code ignored;
    socket.non_blocking(true, ignored);
    socket.write_some(asio::buffer(line), ignored);
    socket.shutdown(tcp::socket::shutdown_both, ignored);
    socket.close(ignored);
}

void JsonServer::Impl::Publish(const json& cycle) {
    const Line line = commands.Remember(cycle);
    // Deliver never closes a session synchronously, so the table is stable during the loop.
    for (const auto& [id, session] : sessions) {
        session->Deliver(line);
    }
}

void JsonServer::Impl::Stop() {
    running = false;
    boost::system::error_code ignored;
    acceptor.close(ignored);
    retry_timer.cancel();
    sweep_timer.cancel();
    const auto all = std::exchange(sessions, {});
    for (const auto& [id, session] : all) {
        session->Close(false);
    }
}

JsonServerStats JsonServer::Impl::Stats() const {
    JsonServerStats s = stats;
    s.connected = sessions.size();
    s.subscribers = static_cast<uint64_t>(
        std::count_if(sessions.begin(), sessions.end(),
                      [](const auto& entry) { return entry.second->subscribed(); }));
    s.authenticated = static_cast<uint64_t>(std::count_if(
        sessions.begin(), sessions.end(),
        [](const auto& entry) { return entry.second->live() && entry.second->authenticated(); }));
    return s;
}

json JsonServer::Impl::ClientsJson() const {
    const JsonServerStats s = Stats();
    return {{"connected", s.connected},
            {"max_clients", config.max_clients},
            {"control_clients", PoolSize(true)},
            {"max_control_clients", config.max_control_clients},
            {"authenticated", s.authenticated},
            {"auth_failures", s.auth_failures},
            {"subscribers", s.subscribers},
            {"accepted", s.accepted},
            {"requests", s.requests},
            {"errors", CountsToJson(s.errors)},
            {"dropped", CountsToJson(s.dropped)},
            {"published", s.published},
            {"lines_sent", s.lines_sent}};
}

// ---------------------------------------------------------------- the public face

JsonServer::JsonServer(asio::io_context& io, const ServerSection& config) {
    if (config.max_clients < 1) {
        throw std::invalid_argument("server.max_clients: must be >= 1");
    }
    if (config.max_line_bytes < 16) {
        throw std::invalid_argument("server.max_line_bytes: must be >= 16");
    }
    if (config.client_queue_lines < 1 || config.client_queue_lines > kMaxClientQueueLines) {
        throw std::invalid_argument("server.client_queue_lines: must be in [1, " +
                                    std::to_string(kMaxClientQueueLines) + "]");
    }
    if (config.history_cycles > kMaxHistoryCycles) {
        throw std::invalid_argument("server.history_cycles: at most " +
                                    std::to_string(kMaxHistoryCycles));
    }
    if (config.max_control_clients < 1) {
        throw std::invalid_argument("server.max_control_clients: must be >= 1");
    }
    if (!(config.first_request_timeout_s > 0.0) || !(config.idle_timeout_s > 0.0)) {
        throw std::invalid_argument(
            "server.first_request_timeout_s/idle_timeout_s: must be positive");
    }
    if (!(config.max_requests_per_s > 0.0) || !std::isfinite(config.max_requests_per_s)) {
        throw std::invalid_argument("server.max_requests_per_s: must be a positive number");
    }
    boost::system::error_code ec;
    const asio::ip::address address = asio::ip::make_address(config.bind, ec);
    if (ec) {
        throw std::invalid_argument("server.bind: '" + config.bind +
                                    "' is not an IPv4 or IPv6 address literal");
    }
    impl_ = std::make_shared<Impl>(io, config);
    const tcp::endpoint endpoint(address, config.port);
    tcp::acceptor& a = impl_->acceptor;
    a.open(endpoint.protocol(), ec);
    if (!ec) {
        a.set_option(tcp::acceptor::reuse_address(true), ec);
    }
    if (!ec) {
        a.bind(endpoint, ec);
    }
    if (!ec) {
        a.listen(asio::socket_base::max_listen_connections, ec);
    }
    if (ec) {
        throw std::runtime_error("server.bind/server.port: cannot listen on " + config.bind + ":" +
                                 std::to_string(config.port) + ": " + ec.message());
    }
    impl_->bound_port = a.local_endpoint(ec).port();
}

JsonServer::~JsonServer() {
    Stop();
}

void JsonServer::SetStatusProvider(StatusProvider provider) {
    impl_->commands.SetStatusProvider(std::move(provider));
}
void JsonServer::SetScanHandler(ScanHandler handler) {
    impl_->commands.SetScanHandler(std::move(handler));
}
void JsonServer::SetPlatformHandler(PlatformHandler handler) {
    impl_->commands.SetPlatformHandler(std::move(handler));
}

void JsonServer::SetLogHandler(LogHandler handler) {
    impl_->log_handler = std::move(handler);
}

void JsonServer::SetCommandHandler(const std::string& cmd, CommandHandler handler, bool control) {
    impl_->commands.SetCommandHandler(cmd, std::move(handler), control);
}

void JsonServer::Start() {
    if (impl_->running || !impl_->acceptor.is_open()) {
        return;
    }
    impl_->running = true;
    impl_->Accept();
    impl_->ArmSweep();
}

void JsonServer::Stop() {
    impl_->Stop();
}

void JsonServer::Publish(const nlohmann::json& cycle) {
    impl_->Publish(cycle);
}

uint16_t JsonServer::port() const {
    return impl_->bound_port;
}

JsonServerStats JsonServer::stats() const {
    return impl_->Stats();
}

nlohmann::json JsonServer::ClientsJson() const {
    return impl_->ClientsJson();
}

}  // namespace hatch::daemon
