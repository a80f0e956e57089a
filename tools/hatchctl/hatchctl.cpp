// hatchctl: the JSON socket from a shell (tools/hatchctl/README.md).
//
//   hatchctl [--host H --port P] [--token T] COMMAND [ARGS]
//
// One subcommand per request of the socket (tools/hatchctl/README.md): status, latest,
// history, watch (subscribe), unsubscribe, auth, scan, set-platform, stop, inhibit, resume,
// debug-images. Sends one request, prints the reply as pretty JSON. `watch` subscribes and
// prints every cycle until interrupted. Exit codes: 0 ok, 1 the daemon answered with an error,
// 2 no connection, a timeout or a reply that is not JSON, 3 a usage error.
#include <netdb.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <cerrno>
#include <csignal>
#include <cstring>
#include <iostream>
#include <optional>
#include <string>

namespace {

constexpr int kExitOk = 0;
constexpr int kExitErrorReply = 1;
constexpr int kExitConnection = 2;
constexpr int kExitUsage = 3;
constexpr std::size_t kMaxReplyBytes = std::size_t{256} << 20;  // a whole history fits easily

volatile std::sig_atomic_t g_interrupted = 0;

extern "C" void OnInterrupt(int) {
    g_interrupted = 1;
}

std::string Pretty(const nlohmann::json& j) {
    return j.dump(2, ' ', false, nlohmann::json::error_handler_t::replace);
}

/// A connected TCP socket, closed on destruction.
class Connection {
  public:
    ~Connection() {
        if (fd_ >= 0) {
            ::close(fd_);
        }
    }

    /// Tries every address the name resolves to. On failure `error` says why.
    bool Open(const std::string& host, uint16_t port, int timeout_ms, std::string& error) {
        addrinfo hints{};
        hints.ai_family = AF_UNSPEC;
        hints.ai_socktype = SOCK_STREAM;
        addrinfo* found = nullptr;
        const int rc = ::getaddrinfo(host.c_str(), std::to_string(port).c_str(), &hints, &found);
        if (rc != 0) {
            error = host + ": " + ::gai_strerror(rc);
            return false;
        }
        timeval tv{};
        tv.tv_sec = timeout_ms / 1000;
        tv.tv_usec = static_cast<suseconds_t>((timeout_ms % 1000) * 1000);
        for (addrinfo* a = found; a != nullptr; a = a->ai_next) {
            const int fd = ::socket(a->ai_family, a->ai_socktype | SOCK_CLOEXEC, a->ai_protocol);
            if (fd < 0) {
                error = std::strerror(errno);
                continue;
            }
            // SO_SNDTIMEO bounds connect() on Linux as well as send().
            ::setsockopt(fd, SOL_SOCKET, SO_SNDTIMEO, &tv, sizeof tv);
            if (::connect(fd, a->ai_addr, a->ai_addrlen) == 0) {
                fd_ = fd;
                break;
            }
            error = std::strerror(errno);
            ::close(fd);
        }
        ::freeaddrinfo(found);
        if (fd_ < 0) {
            error = "cannot connect to " + host + ":" + std::to_string(port) + ": " + error;
            return false;
        }
        return true;
    }

    bool SendLine(const std::string& text, std::string& error) {
        const std::string line = text + "\n";
        std::size_t sent = 0;
        while (sent < line.size()) {
            const ssize_t n = ::send(fd_, line.data() + sent, line.size() - sent, MSG_NOSIGNAL);
            if (n < 0) {
                if (errno == EINTR) {
                    continue;
                }
                error = std::string("send: ") + std::strerror(errno);
                return false;
            }
            sent += static_cast<std::size_t>(n);
        }
        return true;
    }

    /// The next line without its newline. timeout_ms < 0 waits until interrupted.
    /// nullopt on EOF, error, timeout or interruption (`error` says which; empty when
    /// interrupted).
    std::optional<std::string> ReadLine(int timeout_ms, std::string& error) {
        for (;;) {
            const std::size_t nl = buffer_.find('\n');
            if (nl != std::string::npos) {
                std::string line = buffer_.substr(0, nl);
                buffer_.erase(0, nl + 1);
                return line;
            }
            if (buffer_.size() > kMaxReplyBytes) {
                error = "reply longer than " + std::to_string(kMaxReplyBytes) + " bytes";
                return std::nullopt;
            }
            pollfd p{fd_, POLLIN, 0};
            // Wake up now and then while watching, to notice Ctrl-C.
            const int wait_ms = timeout_ms < 0 ? 200 : timeout_ms;
            const int rc = ::poll(&p, 1, wait_ms);
            if (g_interrupted != 0) {
                error.clear();
                return std::nullopt;
            }
            if (rc < 0) {
                if (errno == EINTR) {
                    continue;
                }
                error = std::string("poll: ") + std::strerror(errno);
                return std::nullopt;
            }
            if (rc == 0) {
                if (timeout_ms < 0) {
                    continue;
                }
                error = "no reply within " + std::to_string(timeout_ms) + " ms";
                return std::nullopt;
            }
            char chunk[65536];
            const ssize_t n = ::recv(fd_, chunk, sizeof chunk, 0);
            if (n < 0) {
                if (errno == EINTR) {
                    continue;
                }
                error = std::string("recv: ") + std::strerror(errno);
                return std::nullopt;
            }
            if (n == 0) {
                error = "connection closed by the daemon";
                return std::nullopt;
            }
            buffer_.append(chunk, static_cast<std::size_t>(n));
        }
    }

  private:
    int fd_ = -1;
    std::string buffer_;
};

/// Parses a reply line; prints it and returns the exit code it stands for.
int PrintReply(const std::string& line) {
    const nlohmann::json reply = nlohmann::json::parse(line, nullptr, false);
    if (reply.is_discarded() || !reply.is_object()) {
        std::cerr << "hatchctl: the daemon sent something that is not a JSON object\n";
        return kExitConnection;
    }
    std::cout << Pretty(reply) << std::endl;
    return reply.value("ok", true) ? kExitOk : kExitErrorReply;
}

int Watch(Connection& conn, const nlohmann::json& request) {
    std::string error;
    if (!conn.SendLine(request.dump(), error)) {
        std::cerr << "hatchctl: " << error << "\n";
        return kExitConnection;
    }
    std::signal(SIGINT, OnInterrupt);
    std::signal(SIGTERM, OnInterrupt);
    for (;;) {
        const std::optional<std::string> line = conn.ReadLine(-1, error);
        if (!line) {
            if (error.empty()) {
                return kExitOk;  // interrupted: the normal way to end a watch
            }
            std::cerr << "hatchctl: " << error << "\n";
            return kExitConnection;
        }
        const int rc = PrintReply(*line);
        if (rc != kExitOk) {
            return rc;  // e.g. dropped for a full queue: the daemon says so in its last line
        }
    }
}

}  // namespace

int main(int argc, char** argv) {
    CLI::App app{"hatchctl: talk to hatchd's JSON socket"};
    app.require_subcommand(1);
    app.fallthrough();  // --host/--port/--token also after the command
    std::string host = "127.0.0.1";
    uint16_t port = 4242;
    std::string token;
    int timeout_ms = 5000;
    app.add_option("--host", host, "daemon address or name")->capture_default_str();
    app.add_option("--port", port, "daemon port")->capture_default_str();
    app.add_option("--token", token,
                   "control token (scan, set-platform, stop, inhibit, resume, debug-images, "
                   "save-ring, auth), when the daemon has one");
    app.add_option("--timeout-ms", timeout_ms, "wait this long for a reply")
        ->capture_default_str()
        ->check(CLI::Range(1, 3600000));

    app.add_subcommand("status", "health of every link and of the clients");
    app.add_subcommand("latest", "the newest cycle");
    auto* watch = app.add_subcommand("watch", "print every cycle as it comes, until Ctrl-C");
    uint64_t from_seq = 0;
    auto* from_opt = watch->add_option("--from-seq", from_seq, "first replay what history holds");
    app.add_subcommand("scan", "ask for a scan (needs --token when the daemon has one)");
    auto* history = app.add_subcommand("history", "the last cycles, oldest first");
    uint64_t n = 10;
    history->add_option("--n", n, "how many")->capture_default_str();
    app.add_subcommand("unsubscribe", "stop a subscription (on this connection: a no-op check)");
    app.add_subcommand("auth", "check the control token (it reserves a control slot)");
    auto* platform = app.add_subcommand(
        "set-platform", "where the carrier has put the PT, in W (world.platform.source json)");
    double x_m = 0.0, y_m = 0.0, z_m = 0.0, yaw_deg = 0.0;
    platform->add_option("--x-m", x_m, "x in W, metres")->required();
    platform->add_option("--y-m", y_m, "y in W, metres")->required();
    auto* z_opt = platform->add_option("--z-m", z_m, "z in W, metres (default: unchanged)");
    auto* yaw_opt = platform->add_option("--yaw-deg", yaw_deg, "ψ_W (default: unchanged)");
    app.add_subcommand("stop", "stop and park the PT; no sweep until resume");
    app.add_subcommand("inhibit", "no automatic sweeps until resume");
    app.add_subcommand("resume", "clear a stop and the inhibit");
    app.add_subcommand("debug-images", "PM^x/PM^y/Hough PNGs and the cloud of the last cycle");
    auto* save_ring = app.add_subcommand("save-ring", "keep the recording ring as a named set");
    std::string ring_name;
    auto* name_opt = save_ring->add_option(
        "--name", ring_name, "1-64 of A-Z a-z 0-9 . _ - (default: manual-<UTC time>)");

    try {
        app.parse(argc, argv);
    } catch (const CLI::ParseError& e) {
        const int code = app.exit(e);
        return code == 0 ? kExitOk : kExitUsage;
    }

    const CLI::App* cmd = app.get_subcommands().front();
    std::string name = cmd->get_name();
    for (char& c : name) {
        c = c == '-' ? '_' : c;  // set-platform -> set_platform, debug-images -> debug_images,
                                 // save-ring -> save_ring
    }
    nlohmann::json request = {{"cmd", name}, {"id", 1}};
    if (cmd == watch) {
        request["cmd"] = "subscribe";
        if (*from_opt) {
            request["from_seq"] = from_seq;
        }
    } else if (cmd == history) {
        request["n"] = n;
    } else if (cmd == save_ring && *name_opt) {
        request["name"] = ring_name;
    } else if (cmd == platform) {
        request["x_m"] = x_m;
        request["y_m"] = y_m;
        if (*z_opt) {
            request["z_m"] = z_m;
        }
        if (*yaw_opt) {
            request["yaw_deg"] = yaw_deg;
        }
    }
    if (!token.empty()) {
        request["token"] = token;
    }

    Connection conn;
    std::string error;
    if (!conn.Open(host, port, timeout_ms, error)) {
        std::cerr << "hatchctl: " << error << "\n";
        return kExitConnection;
    }
    if (cmd == watch) {
        return Watch(conn, request);
    }
    if (!conn.SendLine(request.dump(), error)) {
        std::cerr << "hatchctl: " << error << "\n";
        return kExitConnection;
    }
    const std::optional<std::string> line = conn.ReadLine(timeout_ms, error);
    if (!line) {
        std::cerr << "hatchctl: " << error << "\n";
        return kExitConnection;
    }
    return PrintReply(*line);
}
