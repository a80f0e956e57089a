#include "plc_modbus.hpp"

#include <arpa/inet.h>
#include <fcntl.h>
#include <modbus.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <pthread.h>
#include <sys/eventfd.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstring>
#include <mutex>
#include <stdexcept>
#include <thread>
#include <vector>

namespace hatch::daemon {

namespace {

constexpr std::size_t kMbapBytes = 7;  // transaction, protocol, length, unit
constexpr std::size_t kMaxAdu = 260;   // MODBUS_TCP_MAX_ADU_LENGTH
constexpr int kPollPeriodMs = 50;      // timeouts are checked this often
constexpr uint8_t kFcReadHolding = 0x03;
constexpr uint8_t kFcReadInput = 0x04;
constexpr uint8_t kFcWriteSingle = 0x06;
constexpr uint8_t kFcWriteMultiple = 0x10;
constexpr uint8_t kFcReadWrite = 0x17;
constexpr uint16_t kMaxReadRegisters = 125;     // Modbus spec, FC03/04
constexpr uint16_t kMaxWriteRegisters = 123;    // FC16
constexpr uint16_t kMaxRwWriteRegisters = 121;  // FC23

int64_t NowNs() {
    return std::chrono::duration_cast<std::chrono::nanoseconds>(
               std::chrono::steady_clock::now().time_since_epoch())
        .count();
}

uint16_t Be16(const uint8_t* p) {
    return static_cast<uint16_t>((p[0] << 8) | p[1]);
}

struct Client {
    int fd = -1;
    std::array<uint8_t, kMaxAdu> buf{};
    std::size_t have = 0;
    int64_t last_activity_ns = 0;
    int64_t frame_start_ns = 0;
};

// What a request asks to write: none, or [first, first + count).
struct WriteRange {
    bool writes = false;
    uint16_t first = 0;
    uint16_t count = 0;
};

}  // namespace

struct PlcModbusServer::Impl {
    Impl(const PlcModbusConfig& c, PlcCommandHandler h) : cfg(c), on_command(std::move(h)) {}
    ~Impl() {
        for (Client& c : clients) {
            ::close(c.fd);
        }
        if (listen_fd >= 0) {
            ::close(listen_fd);
        }
        if (wake_fd >= 0) {
            ::close(wake_fd);
        }
        if (mapping != nullptr) {
            modbus_mapping_free(mapping);
        }
        if (ctx != nullptr) {
            modbus_free(ctx);
        }
    }

    void Open();
    void Run();
    void Accept();
    void ReadFrom(Client& c, int64_t now);
    bool HandleFrame(Client& c, const uint8_t* frame, std::size_t length);
    void ApplyImage();
    void Exception(Client& c, const uint8_t* frame, int code);
    void CloseClient(std::size_t index);
    template <typename F>
    void Count(F f) {
        const std::lock_guard<std::mutex> lock(stats_mu);
        f(stats);
    }

    PlcModbusConfig cfg;
    PlcCommandHandler on_command;
    int listen_fd = -1;
    int wake_fd = -1;
    uint16_t bound_port = 0;
    modbus_t* ctx = nullptr;
    modbus_mapping_t* mapping = nullptr;
    std::vector<Client> clients;
    std::thread thread;
    std::atomic<bool> stopping{false};
    bool started = false;
    uint16_t last_command_seq = 0;

    std::mutex image_mu;  // pending and version: the daemon's loop writes, this thread reads
    plc::RegisterImage pending;
    uint64_t version = 0;
    uint64_t applied_version = 0;

    mutable std::mutex stats_mu;
    PlcModbusStats stats;
};

void PlcModbusServer::Impl::Open() {
    in6_addr a6{};
    in_addr a4{};
    sockaddr_storage ss{};
    socklen_t len = 0;
    if (::inet_pton(AF_INET, cfg.bind.c_str(), &a4) == 1) {
        auto* sa = reinterpret_cast<sockaddr_in*>(&ss);
        sa->sin_family = AF_INET;
        sa->sin_addr = a4;
        sa->sin_port = htons(cfg.port);
        len = sizeof(sockaddr_in);
    } else if (::inet_pton(AF_INET6, cfg.bind.c_str(), &a6) == 1) {
        auto* sa = reinterpret_cast<sockaddr_in6*>(&ss);
        sa->sin6_family = AF_INET6;
        sa->sin6_addr = a6;
        sa->sin6_port = htons(cfg.port);
        len = sizeof(sockaddr_in6);
    } else {
        throw std::invalid_argument("plc.modbus.bind: '" + cfg.bind +
                                    "' is not an IPv4 or IPv6 address literal");
    }
    listen_fd = ::socket(ss.ss_family, SOCK_STREAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
    const int one = 1;
    if (listen_fd < 0 || ::setsockopt(listen_fd, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one) != 0 ||
        ::bind(listen_fd, reinterpret_cast<sockaddr*>(&ss), len) != 0 ||
        ::listen(listen_fd, 16) != 0) {
        const std::string why = std::strerror(errno);
        throw std::runtime_error("plc.modbus.bind/port: cannot listen on " + cfg.bind + ":" +
                                 std::to_string(cfg.port) + ": " + why);
    }
    sockaddr_storage got{};
    socklen_t got_len = sizeof got;
    ::getsockname(listen_fd, reinterpret_cast<sockaddr*>(&got), &got_len);
    bound_port = ntohs(got.ss_family == AF_INET6 ? reinterpret_cast<sockaddr_in6*>(&got)->sin6_port
                                                 : reinterpret_cast<sockaddr_in*>(&got)->sin_port);
    wake_fd = ::eventfd(0, EFD_NONBLOCK | EFD_CLOEXEC);
    // A TCP context only to build replies: it never connects or listens; each reply goes to
    // the socket set just before it.
    ctx = modbus_new_tcp("127.0.0.1", 502);
    mapping = modbus_mapping_new(0, 0, static_cast<int>(plc::kRegisterCount),
                                 static_cast<int>(plc::kRegisterCount));
    if (wake_fd < 0 || ctx == nullptr || mapping == nullptr) {
        throw std::runtime_error("plc.modbus: cannot allocate the server's context");
    }
}

void PlcModbusServer::Impl::ApplyImage() {
    plc::RegisterImage image;
    {
        const std::lock_guard<std::mutex> lock(image_mu);
        if (version == applied_version) {
            return;
        }
        image = pending;
        applied_version = version;
    }
    for (std::size_t i = 0; i < plc::kRegisterCount; ++i) {
        const bool plc_owned = i >= plc::kWritableFirst && i <= plc::kWritableLast;
        if (!plc_owned) {
            mapping->tab_registers[i] = image.words[i];
        }
        mapping->tab_input_registers[i] = mapping->tab_registers[i];
    }
}

void PlcModbusServer::Impl::Run() {
    std::vector<pollfd> fds;
    while (!stopping.load()) {
        fds.clear();
        fds.push_back({wake_fd, POLLIN, 0});
        fds.push_back({listen_fd, POLLIN, 0});
        for (const Client& c : clients) {
            fds.push_back({c.fd, POLLIN, 0});
        }
        const int rc = ::poll(fds.data(), fds.size(), kPollPeriodMs);
        if (rc < 0 && errno != EINTR) {
            break;
        }
        const int64_t now = NowNs();
        if (rc > 0 && (fds[1].revents & POLLIN) != 0) {
            Accept();
        }
        // Clients accepted just now are not in fds yet: only the first n are polled.
        const std::size_t polled = fds.size() - 2;
        for (std::size_t i = polled; i-- > 0;) {
            const short ev = fds[i + 2].revents;
            if (ev != 0) {
                ReadFrom(clients[i], now);
            }
        }
        const auto idle_ns = static_cast<int64_t>(cfg.idle_timeout_s * 1e9);
        const auto frame_ns = static_cast<int64_t>(cfg.frame_timeout_s * 1e9);
        for (std::size_t i = clients.size(); i-- > 0;) {
            const Client& c = clients[i];
            const bool gone = c.fd < 0;
            const bool idle = now - c.last_activity_ns > idle_ns;
            const bool slow = c.have > 0 && now - c.frame_start_ns > frame_ns;
            if (!gone && (idle || slow)) {
                Count([](PlcModbusStats& s) { ++s.timeouts; });
            }
            if (gone || idle || slow) {
                CloseClient(i);
            }
        }
    }
}

void PlcModbusServer::Impl::Accept() {
    for (;;) {
        const int fd = ::accept4(listen_fd, nullptr, nullptr, SOCK_NONBLOCK | SOCK_CLOEXEC);
        if (fd < 0) {
            return;  // EAGAIN, or out of descriptors: the next poll tries again
        }
        if (clients.size() >= static_cast<std::size_t>(cfg.max_clients)) {
            ::close(fd);
            Count([](PlcModbusStats& s) {
                ++s.accepted;
                ++s.refused;
            });
            continue;
        }
        const int one = 1;
        ::setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
        ::setsockopt(fd, SOL_SOCKET, SO_KEEPALIVE, &one, sizeof one);
        Client c;
        c.fd = fd;
        c.last_activity_ns = NowNs();
        clients.push_back(c);
        Count([](PlcModbusStats& s) {
            ++s.accepted;
            ++s.connected;
        });
    }
}

void PlcModbusServer::Impl::CloseClient(std::size_t index) {
    if (clients[index].fd >= 0) {
        ::close(clients[index].fd);
    }
    Count([](PlcModbusStats& s) { --s.connected; });
    clients.erase(clients.begin() + static_cast<std::ptrdiff_t>(index));
}

void PlcModbusServer::Impl::ReadFrom(Client& c, int64_t now) {
    const ssize_t n = ::recv(c.fd, c.buf.data() + c.have, c.buf.size() - c.have, 0);
    if (n == 0 || (n < 0 && errno != EAGAIN && errno != EINTR)) {
        ::close(c.fd);
        c.fd = -1;  // removed by the timeout pass
        return;
    }
    if (n < 0) {
        return;
    }
    if (c.have == 0) {
        c.frame_start_ns = now;
    }
    c.have += static_cast<std::size_t>(n);
    c.last_activity_ns = now;
    // Every complete frame in the buffer; a partial one waits (within frame_timeout_s).
    std::size_t used = 0;
    while (c.have - used >= 6) {
        const uint8_t* f = c.buf.data() + used;
        const uint16_t protocol = Be16(f + 2);
        const uint16_t length = Be16(f + 4);  // unit id + PDU
        if (protocol != 0 || length < 2 || length > kMaxAdu - 6) {
            Count([](PlcModbusStats& s) { ++s.bad_frames; });
            ::close(c.fd);
            c.fd = -1;
            return;
        }
        const std::size_t total = 6U + length;
        if (c.have - used < total) {
            break;
        }
        if (!HandleFrame(c, f, total)) {
            ::close(c.fd);
            c.fd = -1;
            return;
        }
        used += total;
    }
    if (used > 0) {
        std::memmove(c.buf.data(), c.buf.data() + used, c.have - used);
        c.have -= used;
        c.frame_start_ns = now;
    }
}

void PlcModbusServer::Impl::Exception(Client& c, const uint8_t* frame, int code) {
    modbus_set_socket(ctx, c.fd);
    const int rc = modbus_reply_exception(ctx, frame, static_cast<unsigned>(code));
    Count([&](PlcModbusStats& s) {
        ++s.exceptions;
        ++s.exception_by_code[std::min<std::size_t>(static_cast<std::size_t>(code), 11)];
        if (rc < 0) {
            ++s.send_failures;
        }
    });
}

bool PlcModbusServer::Impl::HandleFrame(Client& c, const uint8_t* frame, std::size_t length) {
    Count([](PlcModbusStats& s) { ++s.requests; });
    // The newest image, between requests: this one reads a single cycle's values.
    ApplyImage();
    const std::size_t pdu = length - kMbapBytes;  // function code and data
    const uint8_t unit = frame[6];
    const uint8_t fc = frame[7];
    const uint8_t* d = frame + 8;
    if (unit != cfg.unit_id) {
        Count([](PlcModbusStats& s) { ++s.wrong_unit; });
        Exception(c, frame, MODBUS_EXCEPTION_GATEWAY_TARGET);
        return true;
    }
    uint16_t read_first = 0, read_count = 0;
    WriteRange w;
    bool well_formed = false;
    switch (fc) {
        case kFcReadHolding:
        case kFcReadInput:
            well_formed = pdu == 5;
            read_first = Be16(d);
            read_count = Be16(d + 2);
            break;
        case kFcWriteSingle:
            well_formed = pdu == 5;
            w = {true, Be16(d), 1};
            break;
        case kFcWriteMultiple:
            w = {true, Be16(d), Be16(d + 2)};
            well_formed = pdu >= 6 && d[4] == 2U * w.count && pdu == 6U + d[4] && w.count >= 1 &&
                          w.count <= kMaxWriteRegisters;
            break;
        case kFcReadWrite:
            read_first = Be16(d);
            read_count = Be16(d + 2);
            w = {true, Be16(d + 4), Be16(d + 6)};
            well_formed = pdu >= 10 && d[8] == 2U * w.count && pdu == 10U + d[8] && w.count >= 1 &&
                          w.count <= kMaxRwWriteRegisters;
            break;
        default:
            // Coils, discrete inputs, diagnostics, mask writes...: this map has none of them.
            Exception(c, frame, MODBUS_EXCEPTION_ILLEGAL_FUNCTION);
            return true;
    }
    if (w.writes && !cfg.allow_control) {
        Count([](PlcModbusStats& s) { ++s.writes_refused; });
        Exception(c, frame, MODBUS_EXCEPTION_ILLEGAL_FUNCTION);
        return true;
    }
    if (!well_formed) {
        Exception(c, frame, MODBUS_EXCEPTION_ILLEGAL_DATA_VALUE);
        return true;
    }
    if (fc != kFcWriteSingle && fc != kFcWriteMultiple &&
        (read_count < 1 || read_count > kMaxReadRegisters)) {
        Exception(c, frame, MODBUS_EXCEPTION_ILLEGAL_DATA_VALUE);
        return true;
    }
    if (fc != kFcWriteSingle && fc != kFcWriteMultiple &&
        static_cast<std::size_t>(read_first) + read_count > plc::kRegisterCount) {
        Exception(c, frame, MODBUS_EXCEPTION_ILLEGAL_DATA_ADDRESS);
        return true;
    }
    if (w.writes && (w.first < plc::kWritableFirst ||
                     static_cast<std::size_t>(w.first) + w.count > plc::kWritableLast + 1U)) {
        Count([](PlcModbusStats& s) { ++s.writes_refused; });
        Exception(c, frame, MODBUS_EXCEPTION_ILLEGAL_DATA_ADDRESS);
        return true;
    }
    modbus_set_socket(ctx, c.fd);
    const int rc = modbus_reply(ctx, frame, static_cast<int>(length), mapping);
    if (rc < 0) {
        Count([](PlcModbusStats& s) { ++s.send_failures; });
        return false;  // the reply could not be sent whole: the client is not reading
    }
    Count([](PlcModbusStats& s) { ++s.replies; });
    if (w.writes) {
        for (uint16_t a = plc::kWritableFirst; a <= plc::kWritableLast; ++a) {
            mapping->tab_input_registers[a] = mapping->tab_registers[a];
        }
        const uint16_t seq = mapping->tab_registers[plc::kCommandSeq];
        if (seq != last_command_seq) {
            last_command_seq = seq;
            Count([](PlcModbusStats& s) { ++s.commands; });
            if (on_command) {
                on_command(PlcCommand{seq, mapping->tab_registers[plc::kCommand]});
            }
        }
    }
    return true;
}

// ---------------------------------------------------------------- the public face

PlcModbusServer::PlcModbusServer(const PlcModbusConfig& config, PlcCommandHandler on_command)
    : impl_(std::make_unique<Impl>(config, std::move(on_command))) {
    config.Validate();
    impl_->Open();
}

PlcModbusServer::~PlcModbusServer() {
    Stop();
}

void PlcModbusServer::Start() {
    if (impl_->started) {
        return;
    }
    impl_->started = true;
    impl_->thread = std::thread([this] { impl_->Run(); });
    // Named so that its CPU can be told apart (docs/performance.md).
    pthread_setname_np(impl_->thread.native_handle(), "hatchd-plc");
}

void PlcModbusServer::Stop() {
    if (!impl_->thread.joinable()) {
        return;
    }
    impl_->stopping.store(true);
    const uint64_t one = 1;
    (void)!::write(impl_->wake_fd, &one, sizeof one);
    impl_->thread.join();
}

void PlcModbusServer::Publish(const plc::RegisterImage& image) {
    {
        const std::lock_guard<std::mutex> lock(impl_->image_mu);
        impl_->pending = image;
        ++impl_->version;
    }
    impl_->Count([](PlcModbusStats& s) { ++s.images; });
}

uint16_t PlcModbusServer::port() const {
    return impl_->bound_port;
}

PlcModbusStats PlcModbusServer::stats() const {
    const std::lock_guard<std::mutex> lock(impl_->stats_mu);
    PlcModbusStats s = impl_->stats;
    return s;
}

nlohmann::json PlcModbusServer::StatsJson() const {
    const PlcModbusStats s = stats();
    nlohmann::json by_code = nlohmann::json::object();
    for (std::size_t i = 1; i < std::size(s.exception_by_code); ++i) {
        if (s.exception_by_code[i] != 0) {
            by_code[std::to_string(i)] = s.exception_by_code[i];
        }
    }
    return {{"port", impl_->bound_port},
            {"connected", s.connected},
            {"unit_id", impl_->cfg.unit_id},
            {"allow_control", impl_->cfg.allow_control},
            {"accepted", s.accepted},
            {"refused", s.refused},
            {"requests", s.requests},
            {"replies", s.replies},
            {"exceptions", by_code},
            {"wrong_unit", s.wrong_unit},
            {"writes_refused", s.writes_refused},
            {"commands", s.commands},
            {"bad_frames", s.bad_frames},
            {"timeouts", s.timeouts},
            {"send_failures", s.send_failures},
            {"images", s.images}};
}

}  // namespace hatch::daemon
