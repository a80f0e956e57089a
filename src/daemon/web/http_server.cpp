#include "http_server.hpp"

#include <boost/asio.hpp>
#include <boost/beast/core/flat_buffer.hpp>
#include <boost/beast/http.hpp>

#include <algorithm>
#include <array>
#include <chrono>
#include <deque>
#include <filesystem>
#include <fstream>
#include <map>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <string_view>
#include <unordered_map>

namespace hatch::daemon::web {
namespace asio = boost::asio;
namespace http = boost::beast::http;
namespace fs = std::filesystem;
using asio::ip::tcp;
using nlohmann::json;

namespace {

constexpr std::string_view kTokenHeader = "X-Hatch-Token";

// Content types by extension: what the page folder holds, and a safe default for the rest.
struct MimeEntry {
    std::string_view extension;
    std::string_view type;
};
constexpr std::array<MimeEntry, 10> kMimeTypes{{
    {".html", "text/html; charset=utf-8"},
    {".js", "text/javascript; charset=utf-8"},
    {".css", "text/css; charset=utf-8"},
    {".json", "application/json"},
    {".png", "image/png"},
    {".svg", "image/svg+xml"},
    {".ico", "image/x-icon"},
    {".txt", "text/plain; charset=utf-8"},
    {".woff2", "font/woff2"},
    {".map", "application/json"},
}};

std::string_view MimeType(const std::string& name) {
    const std::string ext = fs::path(name).extension().string();
    for (const MimeEntry& e : kMimeTypes) {
        if (e.extension == ext) {
            return e.type;
        }
    }
    return "application/octet-stream";
}

struct StaticFile {
    std::string body;
    std::string_view type;
};

// Every regular file below `dir`, by its URL path. Links are not followed: what is served is
// what lies in the folder, and a request can only name one of these keys.
std::map<std::string, StaticFile> ReadStaticFolder(const std::string& dir, std::size_t max_bytes) {
    std::map<std::string, StaticFile> files;
    if (dir.empty()) {
        return files;
    }
    std::error_code ec;
    if (!fs::is_directory(dir, ec)) {
        throw std::runtime_error("http.static_dir: '" + dir + "' is not a directory");
    }
    std::size_t total = 0;
    for (auto it = fs::recursive_directory_iterator(dir, ec); !ec && it != fs::end(it);
         it.increment(ec)) {
        const fs::file_status st = it->symlink_status(ec);
        if (ec || !fs::is_regular_file(st)) {
            continue;
        }
        std::ifstream in(it->path(), std::ios::binary);
        std::ostringstream body;
        body << in.rdbuf();
        if (!in) {
            throw std::runtime_error("http.static_dir: cannot read '" + it->path().string() + "'");
        }
        StaticFile f{body.str(), {}};
        total += f.body.size();
        if (total > max_bytes) {
            throw std::runtime_error("http.static_dir: '" + dir + "' holds more than " +
                                     std::to_string(max_bytes) + " bytes");
        }
        const std::string key = "/" + fs::relative(it->path(), dir).generic_string();
        f.type = MimeType(key);
        files.emplace(key, std::move(f));
    }
    if (ec) {
        throw std::runtime_error("http.static_dir: cannot list '" + dir + "': " + ec.message());
    }
    return files;
}

// Host without its port: "[::1]:8080" → "::1", "example:80" → "example".
std::string HostName(std::string_view host) {
    if (!host.empty() && host.front() == '[') {
        const std::size_t close = host.find(']');
        return std::string(host.substr(1, close == std::string_view::npos ? close : close - 1));
    }
    const std::size_t colon = host.find(':');
    return std::string(host.substr(0, colon));
}

bool IsIpLiteral(const std::string& s) {
    boost::system::error_code ec;
    (void)asio::ip::make_address(s, ec);
    return !ec;
}

std::chrono::steady_clock::duration Seconds(double s) {
    return std::chrono::duration_cast<std::chrono::steady_clock::duration>(
        std::chrono::duration<double>(s));
}

// Beast 1.74 speaks boost::string_view.
std::string_view Std(boost::beast::string_view s) {
    return {s.data(), s.size()};
}
boost::beast::string_view Beast(std::string_view s) {
    return {s.data(), s.size()};
}

std::string EventText(const std::string& event, const json& data) {
    // dump() escapes control characters, so the data is one line, as the format needs.
    return "event: " + event + "\ndata: " + data.dump() + "\n\n";
}

}  // namespace

bool TokenEquals(const std::string& given, const std::string& expected) {
    // Every byte of the longer string is visited whatever the contents; only the lengths and
    // the accumulated difference decide.
    const std::size_t n = std::max(given.size(), expected.size());
    unsigned diff = given.size() == expected.size() ? 0U : 1U;
    for (std::size_t i = 0; i < n; ++i) {
        const auto a = static_cast<unsigned char>(i < given.size() ? given[i] : 0);
        const auto b = static_cast<unsigned char>(i < expected.size() ? expected[i] : 0);
        diff |= static_cast<unsigned>(a ^ b);
    }
    return diff == 0U && !expected.empty();
}

void HttpConfig::Validate() const {
    if (!IsIpLiteral(bind)) {
        throw std::invalid_argument("http.bind: '" + bind +
                                    "' is not an IP literal (e.g. 127.0.0.1 or ::1)");
    }
    if (max_connections < 1 || max_connections > 4096) {
        throw std::invalid_argument("http.max_connections: must be in [1, 4096]");
    }
    if (max_event_clients > max_connections) {
        throw std::invalid_argument("http.max_event_clients: must be <= http.max_connections");
    }
    if (max_header_bytes < 512 || max_header_bytes > (1u << 20)) {
        throw std::invalid_argument("http.max_header_bytes: must be in [512, 1048576]");
    }
    if (max_body_bytes > (1u << 20)) {
        throw std::invalid_argument("http.max_body_bytes: must be <= 1048576");
    }
    if (!(request_timeout_s > 0.0 && request_timeout_s <= 3600.0)) {
        throw std::invalid_argument("http.request_timeout_s: must be in (0, 3600]");
    }
    if (!(write_timeout_s > 0.0 && write_timeout_s <= 3600.0)) {
        throw std::invalid_argument("http.write_timeout_s: must be in (0, 3600]");
    }
    if (event_queue_bytes < 4096) {
        throw std::invalid_argument("http.event_queue_bytes: must be >= 4096");
    }
    if (!(event_keepalive_s > 0.0 && event_keepalive_s <= 3600.0)) {
        throw std::invalid_argument("http.event_keepalive_s: must be in (0, 3600]");
    }
    if (!control_token.empty() && control_token.size() < 8) {
        throw std::invalid_argument("http.control_token: at least 8 characters when set");
    }
}

// ---------------------------------------------------------------- the server's state

class Session;

struct HttpServer::Impl : std::enable_shared_from_this<Impl> {
    Impl(asio::io_context& io_, const HttpConfig& config) : io(io_), cfg(config), acceptor(io_) {}

    void Accept();
    void Remove(uint64_t id);
    bool HostAllowed(std::string_view host) const;

    asio::io_context& io;
    HttpConfig cfg;
    tcp::acceptor acceptor;
    bool running = false;
    std::map<std::string, StaticFile> files;
    std::map<std::string, JsonProvider> providers;
    TextProvider metrics;
    std::map<std::string, Action> actions;
    // The last event of each sticky kind, in the order they were first published.
    std::vector<std::pair<std::string, std::shared_ptr<const std::string>>> sticky;
    std::unordered_map<uint64_t, std::shared_ptr<Session>> sessions;
    uint64_t next_id = 1;
    HttpServerStats stats;
};

// One connection: requests and responses, or (after GET /events) an events stream.
class Session : public std::enable_shared_from_this<Session> {
  public:
    Session(std::shared_ptr<HttpServer::Impl> server, tcp::socket socket, uint64_t id)
        : server_(std::move(server)),
          socket_(std::move(socket)),
          timer_(server_->io),
          keepalive_(server_->io),
          id_(id) {}

    void Start() { ReadRequest(); }
    void Close();
    void Enqueue(const std::shared_ptr<const std::string>& text);
    bool events() const { return events_; }

  private:
    using Response = http::response<http::string_body>;

    void ArmTimer(double seconds, bool reading);
    void ReadRequest();
    void OnRead(const boost::system::error_code& ec);
    void Handle(const http::request<http::string_body>& req);
    void Reply(http::status status,
               std::string body,
               std::string_view type,
               bool close,
               std::string_view allow = {});
    void ReplyJson(http::status status, const json& body, bool close = false) {
        Reply(status, body.dump(), "application/json", close);
    }
    void ReplyError(http::status status,
                    const std::string& code,
                    const std::string& message,
                    std::string_view allow = {}) {
        Reply(status, json{{"ok", false}, {"code", code}, {"message", message}}.dump(),
              "application/json", true, allow);
    }
    void MethodNotAllowed(std::string_view allow);
    void HandleAction(const http::request<http::string_body>& req, const std::string& name);
    void StartEvents();
    void WriteNext();
    void ScheduleKeepalive();

    std::shared_ptr<HttpServer::Impl> server_;
    tcp::socket socket_;
    asio::steady_timer timer_;
    asio::steady_timer keepalive_;
    uint64_t id_;
    uint64_t timer_generation_ = 0;
    bool closed_ = false;
    boost::beast::flat_buffer buffer_;
    std::optional<http::request_parser<http::string_body>> parser_;
    std::shared_ptr<Response> response_;
    bool head_ = false;  // the response to a HEAD request: headers only
    // Events stream.
    bool events_ = false;
    std::deque<std::shared_ptr<const std::string>> queue_;
    std::size_t queued_bytes_ = 0;
    bool writing_ = false;
    std::array<char, 64> probe_{};
};

void Session::Close() {
    if (closed_) {
        return;
    }
    closed_ = true;
    boost::system::error_code ignored;
    socket_.shutdown(tcp::socket::shutdown_both, ignored);
    socket_.close(ignored);
    timer_.cancel();
    keepalive_.cancel();
    if (events_ && server_->stats.event_clients > 0) {
        --server_->stats.event_clients;
    }
    // Last: this may release the server's reference to this session.
    server_->Remove(id_);
}

void Session::ArmTimer(double seconds, bool reading) {
    const uint64_t generation = ++timer_generation_;
    timer_.expires_after(Seconds(seconds));
    timer_.async_wait(
        [self = shared_from_this(), generation, reading](const boost::system::error_code& ec) {
            if (ec || self->closed_ || generation != self->timer_generation_) {
                return;
            }
            if (reading) {
                ++self->server_->stats.request_timeouts;
            } else {
                ++self->server_->stats.write_timeouts;
                if (self->events_) {
                    ++self->server_->stats.event_clients_dropped;
                }
            }
            self->Close();
        });
}

void Session::ReadRequest() {
    parser_.emplace();
    parser_->header_limit(static_cast<std::uint32_t>(server_->cfg.max_header_bytes));
    parser_->body_limit(server_->cfg.max_body_bytes);
    ArmTimer(server_->cfg.request_timeout_s, true);
    http::async_read(socket_, buffer_, *parser_,
                     [self = shared_from_this()](const boost::system::error_code& ec, std::size_t) {
                         self->OnRead(ec);
                     });
}

void Session::OnRead(const boost::system::error_code& ec) {
    if (closed_) {
        return;
    }
    ++timer_generation_;  // the request is in (or failed): its deadline no longer applies
    timer_.cancel();
    if (ec) {
        // Errors of the HTTP parser are the client's: they get an answer. Socket errors and a
        // clean end of stream only close.
        if (ec.category() != http::make_error_code(http::error::bad_method).category() ||
            ec == http::error::end_of_stream || ec == http::error::partial_message) {
            Close();
            return;
        }
        ++server_->stats.requests;
        ++server_->stats.bad_requests;
        if (ec == http::error::header_limit) {
            ReplyError(
                http::status::request_header_fields_too_large, "header_too_large",
                "request headers over " + std::to_string(server_->cfg.max_header_bytes) + " bytes");
        } else if (ec == http::error::body_limit) {
            ReplyError(
                http::status::payload_too_large, "body_too_large",
                "request body over " + std::to_string(server_->cfg.max_body_bytes) + " bytes");
        } else {
            ReplyError(http::status::bad_request, "bad_request", ec.message());
        }
        return;
    }
    ++server_->stats.requests;
    Handle(parser_->get());
}

void Session::Reply(http::status status,
                    std::string body,
                    std::string_view type,
                    bool close,
                    std::string_view allow) {
    auto res = std::make_shared<Response>(status, 11);
    if (!allow.empty()) {
        res->set(http::field::allow, Beast(allow));
    }
    res->set(http::field::server, "hatchd");
    res->set(http::field::content_type, Beast(type));
    res->set(http::field::cache_control, "no-store");
    res->set("X-Content-Type-Options", "nosniff");
    res->set("X-Frame-Options", "DENY");
    res->set("Content-Security-Policy",
             "default-src 'self'; img-src 'self' data:; connect-src 'self'; "
             "frame-ancestors 'none'");
    res->keep_alive(!close);
    res->body() = std::move(body);
    res->prepare_payload();
    const auto code = static_cast<unsigned>(status);
    if (code < 300) {
        ++server_->stats.responses_2xx;
    } else if (code < 500) {
        ++server_->stats.responses_4xx;
    } else {
        ++server_->stats.responses_5xx;
    }
    response_ = res;
    ArmTimer(server_->cfg.write_timeout_s, false);
    auto done = [self = shared_from_this(), close](const boost::system::error_code& ec,
                                                   std::size_t n) {
        if (self->closed_) {
            return;
        }
        self->server_->stats.bytes_sent += n;
        self->response_.reset();
        if (ec || close) {
            self->Close();
            return;
        }
        self->ReadRequest();
    };
    if (head_) {
        // HEAD: the headers a GET would have sent, Content-Length included, and no body.
        auto serializer = std::make_shared<http::response_serializer<http::string_body>>(*res);
        http::async_write_header(socket_, *serializer,
                                 [serializer, done](const boost::system::error_code& ec,
                                                    std::size_t n) { done(ec, n); });
        return;
    }
    http::async_write(socket_, *res, done);
}

void Session::MethodNotAllowed(std::string_view allow) {
    ReplyError(http::status::method_not_allowed, "method_not_allowed",
               "allowed: " + std::string(allow), allow);
}

void Session::Handle(const http::request<http::string_body>& req) {
    head_ = req.method() == http::verb::head;
    if (!server_->HostAllowed(Std(req[http::field::host]))) {
        ReplyError(http::status::forbidden, "host_not_allowed",
                   "the Host header names no address of this server");
        return;
    }
    const std::string_view target(req.target().data(), req.target().size());
    std::string path(target.substr(0, target.find_first_of("?#")));
    if (path.empty() || path.front() != '/') {
        ReplyError(http::status::bad_request, "bad_target", "the target must be a path");
        return;
    }
    const bool get = req.method() == http::verb::get || head_;

    constexpr std::string_view kActions = "/api/actions/";
    if (path.rfind(kActions, 0) == 0) {
        if (req.method() != http::verb::post) {
            MethodNotAllowed("POST");
            return;
        }
        HandleAction(req, path.substr(kActions.size()));
        return;
    }
    if (path == "/events") {
        if (req.method() != http::verb::get) {
            MethodNotAllowed("GET");
            return;
        }
        StartEvents();
        return;
    }
    if (path == "/metrics") {
        if (!get) {
            MethodNotAllowed("GET, HEAD");
            return;
        }
        if (!server_->metrics) {
            ReplyError(http::status::not_found, "not_found", "no metrics here");
            return;
        }
        Reply(http::status::ok, server_->metrics(), "text/plain; version=0.0.4; charset=utf-8",
              !req.keep_alive());
        return;
    }
    constexpr std::string_view kApi = "/api/";
    if (path.rfind(kApi, 0) == 0) {
        const auto it = server_->providers.find(path.substr(kApi.size()));
        if (it == server_->providers.end()) {
            ReplyError(http::status::not_found, "not_found", "no such resource: " + path);
            return;
        }
        if (!get) {
            MethodNotAllowed("GET, HEAD");
            return;
        }
        Reply(http::status::ok, it->second().dump(), "application/json", !req.keep_alive());
        return;
    }
    if (path == "/") {
        path = "/index.html";
    }
    const auto it = server_->files.find(path);
    if (it == server_->files.end()) {
        ReplyError(http::status::not_found, "not_found", "no such file: " + path);
        return;
    }
    if (!get) {
        MethodNotAllowed("GET, HEAD");
        return;
    }
    Reply(http::status::ok, it->second.body, it->second.type, !req.keep_alive());
}

void Session::HandleAction(const http::request<http::string_body>& req, const std::string& name) {
    const auto it = server_->actions.find(name);
    if (it == server_->actions.end()) {
        ReplyError(http::status::not_found, "not_found", "no such action: " + name);
        return;
    }
    std::string token(Std(req[Beast(kTokenHeader)]));
    if (token.empty()) {
        constexpr std::string_view kBearer = "Bearer ";
        const std::string_view auth = Std(req[http::field::authorization]);
        if (auth.rfind(kBearer, 0) == 0) {
            token = std::string(auth.substr(kBearer.size()));
        }
    }
    if (server_->cfg.control_token.empty() || !TokenEquals(token, server_->cfg.control_token)) {
        ++server_->stats.auth_failures;
        ReplyError(http::status::forbidden, "unauthorized",
                   server_->cfg.control_token.empty()
                       ? "actions are disabled: http.control_token is not set"
                       : "this action needs the control token (X-Hatch-Token)");
        return;
    }
    json body = json::object();
    if (!req.body().empty()) {
        body = json::parse(req.body(), nullptr, false);
        if (!body.is_object()) {
            ReplyError(http::status::bad_request, "bad_body", "the body must be a JSON object");
            return;
        }
    }
    ActionReply r;
    try {
        r = it->second(body);
    } catch (const std::exception& e) {
        // The callback's failure is the server's, not the client's; the loop carries on.
        r = {false, "failed", e.what(), json::object()};
        ++server_->stats.actions_refused;
        ReplyJson(http::status::internal_server_error,
                  {{"ok", false}, {"code", r.code}, {"message", r.message}}, !req.keep_alive());
        return;
    }
    if (r.ok) {
        ++server_->stats.actions_ok;
        ReplyJson(http::status::ok, {{"ok", true}, {"data", r.data}}, !req.keep_alive());
    } else {
        ++server_->stats.actions_refused;
        ReplyJson(http::status::conflict,
                  {{"ok", false}, {"code", r.code}, {"message", r.message}, {"data", r.data}},
                  !req.keep_alive());
    }
}

void Session::StartEvents() {
    HttpServerStats& st = server_->stats;
    if (st.event_clients >= server_->cfg.max_event_clients) {
        ++st.event_clients_refused;
        ReplyError(
            http::status::service_unavailable, "too_many_event_clients",
            "at most " + std::to_string(server_->cfg.max_event_clients) + " event streams at once");
        return;
    }
    events_ = true;
    ++st.event_clients;
    ++st.event_clients_total;
    ++st.responses_2xx;
    // The stream never ends, so its header is written by hand rather than by a serializer.
    Enqueue(std::make_shared<const std::string>(
        "HTTP/1.1 200 OK\r\nServer: hatchd\r\nContent-Type: text/event-stream\r\n"
        "Cache-Control: no-store\r\nX-Content-Type-Options: nosniff\r\n"
        "Connection: keep-alive\r\n\r\nretry: 2000\n\n"));
    for (const auto& [name, text] : server_->sticky) {
        Enqueue(text);
    }
    // An events client sends nothing: bytes or an end of stream mean it is done.
    socket_.async_read_some(asio::buffer(probe_),
                            [self = shared_from_this()](const boost::system::error_code&,
                                                        std::size_t) { self->Close(); });
    ScheduleKeepalive();
}

void Session::ScheduleKeepalive() {
    keepalive_.expires_after(Seconds(server_->cfg.event_keepalive_s));
    keepalive_.async_wait([self = shared_from_this()](const boost::system::error_code& ec) {
        if (ec || self->closed_) {
            return;
        }
        static const auto kComment = std::make_shared<const std::string>(": keepalive\n\n");
        self->Enqueue(kComment);
        self->ScheduleKeepalive();
    });
}

void Session::Enqueue(const std::shared_ptr<const std::string>& text) {
    if (closed_) {
        return;
    }
    if (queued_bytes_ + text->size() > server_->cfg.event_queue_bytes) {
        ++server_->stats.event_clients_dropped;
        Close();
        return;
    }
    queue_.push_back(text);
    queued_bytes_ += text->size();
    if (!writing_) {
        WriteNext();
    }
}

void Session::WriteNext() {
    if (closed_ || queue_.empty()) {
        writing_ = false;
        if (!closed_) {
            ++timer_generation_;
            timer_.cancel();
        }
        return;
    }
    writing_ = true;
    ArmTimer(server_->cfg.write_timeout_s, false);
    asio::async_write(
        socket_, asio::buffer(*queue_.front()),
        [self = shared_from_this()](const boost::system::error_code& ec, std::size_t n) {
            if (self->closed_) {
                return;
            }
            if (ec) {
                self->Close();
                return;
            }
            self->server_->stats.bytes_sent += n;
            self->server_->stats.event_bytes_sent += n;
            self->queued_bytes_ -= self->queue_.front()->size();
            self->queue_.pop_front();
            self->WriteNext();
        });
}

void HttpServer::Impl::Remove(uint64_t id) {
    const auto it = sessions.find(id);
    if (it != sessions.end()) {
        const std::shared_ptr<Session> keep = it->second;  // outlives the erase
        sessions.erase(it);
        stats.connections_open = sessions.size();
    }
}

bool HttpServer::Impl::HostAllowed(std::string_view host) const {
    if (host.empty()) {
        return true;  // HTTP/1.0: no Host, no rebinding either
    }
    const std::string name = HostName(host);
    if (name == "localhost" || IsIpLiteral(name)) {
        return true;
    }
    return std::find(cfg.allowed_host_names.begin(), cfg.allowed_host_names.end(), name) !=
           cfg.allowed_host_names.end();
}

void HttpServer::Impl::Accept() {
    acceptor.async_accept(
        [self = shared_from_this()](const boost::system::error_code& ec, tcp::socket socket) {
            if (!self->running) {
                return;
            }
            if (!ec) {
                if (self->sessions.size() >= self->cfg.max_connections) {
                    ++self->stats.connections_refused;
                    boost::system::error_code ignored;
                    socket.close(ignored);
                } else {
                    ++self->stats.connections_accepted;
                    const uint64_t id = self->next_id++;
                    auto s = std::make_shared<Session>(self, std::move(socket), id);
                    self->sessions.emplace(id, s);
                    self->stats.connections_open = self->sessions.size();
                    s->Start();
                }
            }
            // EMFILE and the like: the next accept may succeed; the loop never stops serving.
            self->Accept();
        });
}

// ---------------------------------------------------------------- HttpServer

HttpServer::HttpServer(asio::io_context& io, const HttpConfig& config)
    : impl_(std::make_shared<Impl>(io, config)) {
    config.Validate();
    impl_->files = ReadStaticFolder(config.static_dir, config.max_static_bytes);
    const tcp::endpoint ep(asio::ip::make_address(config.bind), config.port);
    boost::system::error_code ec;
    impl_->acceptor.open(ep.protocol(), ec);
    if (!ec) {
        impl_->acceptor.set_option(tcp::acceptor::reuse_address(true), ec);
    }
    if (!ec) {
        impl_->acceptor.bind(ep, ec);
    }
    if (!ec) {
        impl_->acceptor.listen(asio::socket_base::max_listen_connections, ec);
    }
    if (ec) {
        throw std::runtime_error("http: cannot listen on " + config.bind + ":" +
                                 std::to_string(config.port) + ": " + ec.message());
    }
}

HttpServer::~HttpServer() {
    Stop();
}

void HttpServer::SetJsonProvider(const std::string& name, JsonProvider provider) {
    impl_->providers[name] = std::move(provider);
}

void HttpServer::SetMetricsProvider(TextProvider provider) {
    impl_->metrics = std::move(provider);
}

void HttpServer::SetAction(const std::string& name, Action action) {
    impl_->actions[name] = std::move(action);
}

void HttpServer::Publish(const std::string& event, const json& data, bool sticky) {
    auto text = std::make_shared<const std::string>(EventText(event, data));
    ++impl_->stats.events_published;
    if (sticky) {
        auto& list = impl_->sticky;
        const auto it =
            std::find_if(list.begin(), list.end(), [&](const auto& e) { return e.first == event; });
        if (it == list.end()) {
            list.emplace_back(event, text);
        } else {
            it->second = text;
        }
    }
    // A copy: a client dropped while enqueueing leaves the map.
    std::vector<std::shared_ptr<Session>> clients;
    for (const auto& [id, s] : impl_->sessions) {
        if (s->events()) {
            clients.push_back(s);
        }
    }
    for (const auto& s : clients) {
        s->Enqueue(text);
    }
}

void HttpServer::Start() {
    if (impl_->running) {
        return;
    }
    impl_->running = true;
    impl_->Accept();
}

void HttpServer::Stop() {
    Impl& m = *impl_;
    if (!m.running && !m.acceptor.is_open()) {
        return;
    }
    m.running = false;
    boost::system::error_code ignored;
    m.acceptor.close(ignored);
    std::vector<std::shared_ptr<Session>> all;
    for (const auto& [id, s] : m.sessions) {
        all.push_back(s);
    }
    for (const auto& s : all) {
        s->Close();
    }
}

uint16_t HttpServer::port() const {
    boost::system::error_code ec;
    const tcp::endpoint ep = impl_->acceptor.local_endpoint(ec);
    return ec ? uint16_t{0} : ep.port();
}

HttpServerStats HttpServer::stats() const {
    return impl_->stats;
}

json HttpServer::StatsJson() const {
    const HttpServerStats& s = impl_->stats;
    return {{"connections_accepted", s.connections_accepted},
            {"connections_refused", s.connections_refused},
            {"connections_open", s.connections_open},
            {"requests", s.requests},
            {"responses_2xx", s.responses_2xx},
            {"responses_4xx", s.responses_4xx},
            {"responses_5xx", s.responses_5xx},
            {"bad_requests", s.bad_requests},
            {"request_timeouts", s.request_timeouts},
            {"write_timeouts", s.write_timeouts},
            {"event_clients", s.event_clients},
            {"event_clients_total", s.event_clients_total},
            {"event_clients_refused", s.event_clients_refused},
            {"event_clients_dropped", s.event_clients_dropped},
            {"events_published", s.events_published},
            {"event_bytes_sent", s.event_bytes_sent},
            {"actions_ok", s.actions_ok},
            {"actions_refused", s.actions_refused},
            {"auth_failures", s.auth_failures},
            {"bytes_sent", s.bytes_sent}};
}

}  // namespace hatch::daemon::web
