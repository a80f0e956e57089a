// hatch-sim --live (live.hpp): one event-loop thread owns every socket (the
// M8 listener and its clients or the UDP socket, the deviceInfo listener, the pty relay) and the
// simulator; the PT simulator runs its own libmodbus thread. Each chunk (every chunk_ms) the loop
// advances the simulator to "now" and sends every packet whose last firing's time has come.
//
// Clocks (docs/frames.md "Time"), mapped once, at construction, by one offset:
//   host UNIX ns = CLOCK_MONOTONIC ns + offset_ns_.
// The simulator's host_time_ns is UNIX ns (its timeline starts at the UNIX time of construction);
// PtSimServer's kinematics run on CLOCK_MONOTONIC, so the pose of a firing at host time t is the
// PT's at t − offset. The M8's own clock is the simulator's sensor_stamp_ns: GPS (= host UNIX) or
// free-running from the sensor's boot with the scene's drift; after `reboot` it restarts from a
// new boot epoch (reboot_uptime_s at the first packet after it).
#include "hatch/sim/live.hpp"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <sys/eventfd.h>
#include <sys/socket.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstring>
#include <deque>
#include <mutex>
#include <span>
#include <sstream>
#include <stdexcept>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "hatch/m8/encoder.hpp"
#include "hatch/sim/capture_sink.hpp"
#include "hatch/sim/rng.hpp"
#include "hatch/sim/simulator.hpp"
#include "hatch/sim/truth.hpp"
#include "live_parts.hpp"

namespace hatch::sim {

namespace {

std::int64_t ClockNs(clockid_t id) {
    timespec ts{};
    clock_gettime(id, &ts);
    return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

std::int64_t MonoNs() {
    return ClockNs(CLOCK_MONOTONIC);
}

std::int64_t MsToNs(double ms) {
    return std::llround(ms * 1e6);
}

void CloseFd(int& fd) {
    if (fd >= 0) {
        ::close(fd);
        fd = -1;
    }
}

/// A non-blocking TCP listener on 127.0.0.1:port (0: ephemeral); returns the fd and the port.
int ListenLoopback(int port, const char* what, int& bound_port) {
    const int fd = ::socket(AF_INET, SOCK_STREAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
    if (fd < 0) {
        throw std::runtime_error(std::string(what) + ": socket: " + std::strerror(errno));
    }
    const int one = 1;
    (void)setsockopt(fd, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_port = htons(static_cast<std::uint16_t>(port));
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    if (::bind(fd, reinterpret_cast<const sockaddr*>(&a), sizeof a) != 0 || ::listen(fd, 16) != 0) {
        const int e = errno;
        ::close(fd);
        throw std::runtime_error(std::string(what) + ": cannot listen on 127.0.0.1:" +
                                 std::to_string(port) + ": " + std::strerror(e));
    }
    socklen_t len = sizeof a;
    (void)getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len);
    bound_port = ntohs(a.sin_port);
    return fd;
}

void Check(bool ok, const char* field, const std::string& why) {
    if (!ok) {
        throw std::invalid_argument(std::string("live.") + field + ": " + why);
    }
}

void ValidateConfig(const LiveConfig& c) {
    Check(c.m8_port >= 0 && c.m8_port <= 65535, "m8_port", "must be 0..65535");
    Check(c.m8_udp_port >= 1 && c.m8_udp_port <= 65535, "m8_udp_port", "must be 1..65535");
    Check(c.device_info_port >= -1 && c.device_info_port <= 65535, "device_info_port",
          "must be -1 (off) or 0..65535");
    Check(c.pt_port >= 0 && c.pt_port <= 65535, "pt_port", "must be 0..65535");
    Check(c.pt_rtu_baud >= 1200 && c.pt_rtu_baud <= 4'000'000, "pt_rtu_baud",
          "must be 1200..4000000");
    Check(c.max_m8_clients >= 1 && c.max_m8_clients <= 64, "max_m8_clients", "must be 1..64");
    Check(c.client_buffer_bytes >= m8::kMaxPacketBytes && c.client_buffer_bytes <= (64U << 20),
          "client_buffer_bytes", "must hold one packet and be at most 64 MiB");
    Check(std::isfinite(c.chunk_ms) && c.chunk_ms >= 1.0 && c.chunk_ms <= 50.0, "chunk_ms",
          "must be 1..50");
    Check(std::isfinite(c.duration_s) && c.duration_s >= 0.0, "duration_s", "must be >= 0");
    Check(std::isfinite(c.live_motion_period_s) && c.live_motion_period_s >= 0.0,
          "live_motion_period_s", "must be >= 0");
    Check(std::isfinite(c.reboot_uptime_s) && c.reboot_uptime_s >= 0.0 && c.reboot_uptime_s <= 1e6,
          "reboot_uptime_s", "must be 0..1e6");
}

/// The scene as served live: the timeline starts now (UNIX), the scripted scans never happen
/// (the PT moves as hatchd commands it), the grab is left out (it hangs in view around scripted
/// scan starts, which do not exist here). Static: the hatch keeps cycle 0's pose for the whole
/// timeline, which the scene validator caps at 7 days (7 cycles of one day each, motion off).
/// Live motion: cycle i's pose takes effect at the end of the i−1-th "scan" slot, i.e. every
/// live_motion_period_s after the first sweep's duration; after the last cycle it stays.
Scene LiveScene(Scene s, const LiveConfig& c, std::int64_t unix_now_ns) {
    s.start_unix_s = static_cast<double>(unix_now_ns) * 1e-9;
    s.cycles.grab.enabled = false;
    s.cycles.lead_in_s = 0.0;
    s.cycles.lead_out_s = 3600.0;
    if (c.live_motion_period_s > 0.0) {
        const double min_s = SweepDurationS(s.pt) + ReturnDurationS(s.pt);
        Check(c.live_motion_period_s >= min_s, "live_motion_period_s",
              "must be at least the sweep and return time, " + std::to_string(min_s) + " s");
        s.cycles.period_s = c.live_motion_period_s;
    } else {
        s.cycles.motion = MotionConfig{};
        s.cycles.count = 7;
        s.cycles.period_s = 86400.0;
    }
    return s;
}

struct M8Client {
    int fd = -1;
    std::vector<std::uint8_t> buf;  // unsent bytes from `head` on; capacity reserved at accept
    std::size_t head = 0;
    std::size_t pending() const { return buf.size() - head; }
};

struct HttpConn {
    int fd = -1;
    std::string in;
    std::string out;
    std::size_t sent = 0;
    std::int64_t deadline_ns = 0;
};

constexpr std::size_t kMaxHttpConns = 16;
constexpr std::size_t kMaxHttpRequestBytes = 8192;
constexpr std::int64_t kHttpTimeoutNs = 2'000'000'000;

}  // namespace

struct LiveServer::Impl : public SimSink {
    Impl(Scene scene, LiveConfig config);
    ~Impl() override;

    // SimSink: the physics gives firings in time order; 50 a packet (docs/m8-wire.md "Timing").
    void OnFiring(const SimFiring& f) override;

    void Run();
    void RunLoop();
    void Chunk(std::int64_t now_mono);
    void Emit(std::span<const std::uint8_t> bytes, std::int64_t last_firing_unix_ns);
    void ApplyFault(const live::FaultCommand& c, std::int64_t now_mono);
    void AcceptM8();
    void AcceptHttp(std::int64_t now_mono);
    void ServeHttp(HttpConn& h, short revents);
    void Flush(M8Client& c);
    void DropClient(std::size_t i);
    void ReadClient(M8Client& c);
    void RelayPty(live::PtyPair& from, live::PtyPair& to);
    void SendGarbage(int n);
    void QueueToAll(std::span<const std::uint8_t> bytes);
    void Wake();

    Scene scene_orig_;
    LiveConfig cfg_;
    std::int64_t offset_ns_ = 0;  // host UNIX ns − CLOCK_MONOTONIC ns
    std::int64_t start_mono_ = 0;
    Scene scene_;
    std::unique_ptr<Simulator> sim_;
    std::unique_ptr<pt::PtSimServer> pt_;
    pt::RegisterMapConfig pt_map_;
    live::PtyPair pty_sim_, pty_hatchd_;  // the PT server opens the first, hatchd the second
    std::int64_t rtu_reply_delay_ns_ = 0;

    int m8_listen_ = -1, http_listen_ = -1, udp_fd_ = -1, wake_fd_ = -1;
    int m8_port_ = 0, http_port_ = 0;
    sockaddr_in udp_dest_{};
    std::vector<M8Client> clients_;
    std::vector<HttpConn> http_;
    std::string device_info_reply_cache_;

    // Encoder state (m8::EncodePacket of 50 firings).
    m8::PacketSpec spec_;
    std::size_t in_packet_ = 0;
    double distance_unit_m_ = 1e-5;
    std::array<std::uint8_t, m8::kMaxPacketBytes> packet_buf_{};

    // Faults in force (loop thread only).
    std::int64_t stall_from_mono_ = 0, stall_until_mono_ = 0;  // firings in [from, until) lost
    std::int64_t down_from_mono_ = 0, down_until_mono_ = 0;
    bool rebooted_ = false;
    std::int64_t reboot_unix_ns_ = 0;
    bool drop_next_ = false;
    int garbage_next_ = 0;
    Rng garbage_rng_;
    Rng loss_rng_;  // capture.udp_datagram_loss_probability, its own stream of the seed

    std::thread thread_;
    std::atomic<bool> stop_{false};
    mutable std::mutex mu_;  // stats_, hist, commands_, finished_
    mutable std::condition_variable finished_cv_;
    bool finished_ = false;
    std::string error_;
    std::deque<live::FaultCommand> commands_;
    LiveStats stats_;
    live::LatenessHistogram chunk_hist_, age_hist_;
};

LiveServer::Impl::Impl(Scene scene, LiveConfig config)
    : scene_orig_(std::move(scene)), cfg_(std::move(config)), garbage_rng_(0x6a7ba6e) {
    ValidateConfig(cfg_);
    Validate(scene_orig_);
    // The one clock map of the run (see the file comment).
    const std::int64_t unix_ns = ClockNs(CLOCK_REALTIME);
    start_mono_ = MonoNs();
    offset_ns_ = unix_ns - start_mono_;
    scene_ = LiveScene(scene_orig_, cfg_, unix_ns);
    sim_ = std::make_unique<Simulator>(scene_);
    garbage_rng_ = Rng(scene_.seed ^ 0x9e3779b97f4a7c15ULL);
    loss_rng_ = Rng(DeriveSeed(scene_.seed, 1));

    spec_.type = static_cast<std::uint8_t>(scene_.sensor.packet_type);
    spec_.body_version = static_cast<std::uint16_t>(scene_.sensor.body_version);
    spec_.return_id = static_cast<std::uint8_t>(scene_.sensor.return_id);
    // docs/m8-wire.md "Type 0x00": 10 µm from body version 5 (always for 0x04), 10 mm below.
    distance_unit_m_ = (spec_.type != m8::kTypeM8Full || spec_.body_version >= 5) ? 1e-5 : 1e-2;

    // The PT starts at the scene's initial pose and moves only as its registers are written.
    const PtConfig& p = scene_.pt;
    pt::PtSimConfig pc;
    const bool swipe = p.pattern == ScanPattern::kSwipe;
    pc.pan0_deg = swipe ? p.fixed_deg : p.sweep_from_deg;
    pc.tilt0_deg = swipe ? p.sweep_from_deg : p.fixed_deg;
    // The scripted sweep may have no ramp (accel 0); a real PT has one. The speed registers of
    // the default map stop at 30 deg/s (register_map.cpp), so the axes need no more.
    const double accel = p.accel_deg_s2 > 0.0 ? p.accel_deg_s2 : 120.0;
    pc.pan_limits = {30.0, accel};
    pc.tilt_limits = {30.0, accel};
    pc.default_speed_deg_s = std::clamp(p.speed_deg_s, 0.1, 30.0);
    if (cfg_.pt_platform_registers) {
        for (const auto& [sig, address] :
             {std::pair{pt::Signal::kPlatformX, 20}, std::pair{pt::Signal::kPlatformY, 22},
              std::pair{pt::Signal::kPlatformZ, 24}}) {
            pt::SignalSpec& spec = pc.map[sig];
            spec.enabled = true;
            spec.address = static_cast<std::uint16_t>(address);
            spec.type = pt::ValueType::kInt32;
            spec.scale = 0.001;
        }
    }
    pt_map_ = pc.map;
    if (cfg_.pt_rtu_pty) {
        pty_sim_ = live::OpenPtyPair();
        pty_hatchd_ = live::OpenPtyPair();
        pc.link = pt::LinkKind::kRtu;
        pc.rtu.device = pty_sim_.slave_path;
        pc.rtu.baud = cfg_.pt_rtu_baud;
        // A pty delivers a frame at once; a serial line takes its wire time. hatchd's poller
        // drops replies faster than 0.95 × the wire time of request + response as stale
        // (PollerConfig::rtu_min_rtt_fraction), so the server waits out the wire time of the
        // map's poll: one FC03 of holding 0..N−1, 8 + 5 + 2·N characters, plus 10 %.
        int registers = 0;
        for (const pt::SignalSpec& spec : pc.map.signals) {
            if (spec.enabled && spec.table == pt::Table::kHolding) {
                registers = std::max<int>(registers, spec.address + pt::RegisterMap::Width(spec));
            }
        }
        rtu_reply_delay_ns_ =
            std::llround(1.10 * (13.0 + 2.0 * registers) * live::RtuCharNs(cfg_.pt_rtu_baud));
        pc.reply_delay_ns = rtu_reply_delay_ns_;
    } else {
        pc.link = pt::LinkKind::kTcp;
        pc.tcp_host = "127.0.0.1";
        pc.tcp_port = cfg_.pt_port;
    }
    pt_ = std::make_unique<pt::PtSimServer>(pc);

    // Every beam is cast with the pose the PT simulator had at that firing's instant.
    sim_->SetPoseSource([this](std::int64_t host_unix_ns) {
        const std::int64_t mono = host_unix_ns - offset_ns_;
        return PtPose{pt_->PanAt(mono).pos * kDegToRad, pt_->TiltAt(mono).pos * kDegToRad};
    });

    wake_fd_ = eventfd(0, EFD_NONBLOCK | EFD_CLOEXEC);
    if (wake_fd_ < 0) {
        throw std::runtime_error(std::string("live: eventfd: ") + std::strerror(errno));
    }
    if (cfg_.m8_udp) {
        udp_fd_ = ::socket(AF_INET, SOCK_DGRAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
        if (udp_fd_ < 0) {
            throw std::runtime_error(std::string("--m8-udp: socket: ") + std::strerror(errno));
        }
        std::string host = cfg_.m8_udp_host;
        int port = cfg_.m8_udp_port;
        ParseLoopbackEndpoint(host + ":" + std::to_string(port), host, port);
        udp_dest_.sin_family = AF_INET;
        udp_dest_.sin_port = htons(static_cast<std::uint16_t>(port));
        (void)inet_pton(AF_INET, host.c_str(), &udp_dest_.sin_addr);
        const int sndbuf = 4 << 20;
        (void)setsockopt(udp_fd_, SOL_SOCKET, SO_SNDBUF, &sndbuf, sizeof sndbuf);
    } else {
        m8_listen_ = ListenLoopback(cfg_.m8_port, "--m8-port", m8_port_);
    }
    if (cfg_.device_info_port >= 0) {
        http_listen_ = ListenLoopback(cfg_.device_info_port, "--device-info-port", http_port_);
    }
    device_info_reply_cache_ = live::DeviceInfoHttpReply("GET /PSIA/System/deviceInfo", scene_);
    clients_.reserve(static_cast<std::size_t>(cfg_.max_m8_clients));
    http_.reserve(kMaxHttpConns);
}

LiveServer::Impl::~Impl() {
    stop_ = true;
    Wake();
    if (thread_.joinable()) {
        thread_.join();
    }
    if (pt_) {
        pt_->Stop();
    }
    for (M8Client& c : clients_) {
        CloseFd(c.fd);
    }
    for (HttpConn& h : http_) {
        CloseFd(h.fd);
    }
    CloseFd(m8_listen_);
    CloseFd(http_listen_);
    CloseFd(udp_fd_);
    CloseFd(wake_fd_);
    pt_.reset();  // closes its end of the first pty before the masters go
    live::ClosePtyPair(pty_sim_);
    live::ClosePtyPair(pty_hatchd_);
}

void LiveServer::Impl::Wake() {
    if (wake_fd_ >= 0) {
        const std::uint64_t one = 1;
        (void)::write(wake_fd_, &one, sizeof one);
    }
}

void LiveServer::Impl::OnFiring(const SimFiring& f) {
    m8::FiringSpec& fs = spec_.firings[in_packet_];
    fs.position = f.position;
    for (std::size_t r = 0; r < m8::kReturns; ++r) {
        for (std::size_t l = 0; l < m8::kLasers; ++l) {
            const double d = static_cast<double>(f.distance_m[r][l]);
            fs.distance_raw[r][l] =
                d > 0.0 ? static_cast<std::uint32_t>(std::lround(d / distance_unit_m_)) : 0U;
            fs.intensity[r][l] = f.intensity[r][l];
        }
    }
    if (++in_packet_ < m8::kFiringsPerPacket) {
        return;
    }
    in_packet_ = 0;
    std::int64_t stamp = f.sensor_stamp_ns;
    if (rebooted_) {
        // A new boot epoch: uptime since the reboot, ticking at the scene's drift (a sensor
        // without GPS; a GPS unit also runs free until it has a fix again).
        const std::int64_t since = f.host_time_ns - reboot_unix_ns_;
        stamp = std::llround(cfg_.reboot_uptime_s * 1e9) + since +
                std::llround(static_cast<double>(since) * scene_.sensor.drift_ppm * 1e-6);
    }
    stamp = std::max<std::int64_t>(stamp, 0);
    // docs/m8-wire.md "Timing": the packet stamp is its last firing's time, in header and body.
    spec_.stamp_seconds = static_cast<std::uint32_t>(stamp / 1'000'000'000);
    spec_.stamp_nanoseconds = static_cast<std::uint32_t>(stamp % 1'000'000'000);
    const std::size_t n = m8::EncodePacket(spec_, packet_buf_);
    ++stats_.packets;
    if (n > 0) {
        Emit(std::span<const std::uint8_t>(packet_buf_.data(), n), f.host_time_ns);
    }
}

void LiveServer::Impl::Emit(std::span<const std::uint8_t> bytes, std::int64_t last_unix_ns) {
    const std::int64_t now = MonoNs();
    const std::int64_t fired_mono = last_unix_ns - offset_ns_;
    const bool stalled = fired_mono >= stall_from_mono_ && fired_mono < stall_until_mono_;
    const bool down = fired_mono >= down_from_mono_ && fired_mono < down_until_mono_;
    if (stalled || down) {
        ++stats_.packets_unsent;  // fired while stalled or rebooting: into nothing
        return;
    }
    age_hist_.Add(now + offset_ns_ - last_unix_ns);
    if (garbage_next_ > 0) {
        SendGarbage(garbage_next_);
        garbage_next_ = 0;
    }
    if (cfg_.m8_udp) {
        const double p_lost = scene_.capture.udp_datagram_loss_probability;
        if (p_lost > 0.0 && loss_rng_.Uniform() < p_lost) {
            ++stats_.udp_lost;  // the scene's loss: the network ate it
            return;
        }
        const ssize_t r = ::sendto(udp_fd_, bytes.data(), bytes.size(), MSG_DONTWAIT,
                                   reinterpret_cast<const sockaddr*>(&udp_dest_), sizeof udp_dest_);
        if (r == static_cast<ssize_t>(bytes.size())) {
            ++stats_.packets_sent;
            stats_.bytes_sent += bytes.size();
        } else {
            ++stats_.udp_errors;  // no receiver yet (ECONNREFUSED) or a full buffer
            ++stats_.packets_unsent;
        }
        return;
    }
    if (clients_.empty()) {
        ++stats_.packets_unsent;
        drop_next_ = false;
        return;
    }
    if (drop_next_) {
        // Close every client mid-packet: the first half of this packet, then FIN.
        drop_next_ = false;
        for (M8Client& c : clients_) {
            c.buf.insert(c.buf.end(), bytes.begin(),
                         bytes.begin() + static_cast<std::ptrdiff_t>(bytes.size() / 2));
            Flush(c);
            CloseFd(c.fd);
            ++stats_.clients_closed;
        }
        clients_.clear();
        ++stats_.packets_sent;
        return;
    }
    QueueToAll(bytes);
    ++stats_.packets_sent;
}

void LiveServer::Impl::QueueToAll(std::span<const std::uint8_t> bytes) {
    for (std::size_t i = clients_.size(); i-- > 0;) {
        M8Client& c = clients_[i];
        if (c.pending() + bytes.size() > cfg_.client_buffer_bytes) {
            // Like the sensor: a client that cannot keep up loses its connection, not the data
            // of the others.
            ++stats_.clients_slow;
            DropClient(i);
            continue;
        }
        if (c.head > 0) {
            c.buf.erase(c.buf.begin(), c.buf.begin() + static_cast<std::ptrdiff_t>(c.head));
            c.head = 0;
        }
        c.buf.insert(c.buf.end(), bytes.begin(), bytes.end());
        Flush(c);
        if (c.fd < 0) {
            ++stats_.clients_closed;
            DropClient(i);
        }
    }
}

void LiveServer::Impl::SendGarbage(int n) {
    std::vector<std::uint8_t> junk(static_cast<std::size_t>(n));
    for (std::uint8_t& b : junk) {
        b = static_cast<std::uint8_t>(garbage_rng_.Uniform() * 256.0);
    }
    if (cfg_.m8_udp) {
        (void)::sendto(udp_fd_, junk.data(), junk.size(), MSG_DONTWAIT,
                       reinterpret_cast<const sockaddr*>(&udp_dest_), sizeof udp_dest_);
        return;
    }
    QueueToAll(junk);
}

void LiveServer::Impl::Flush(M8Client& c) {
    while (c.fd >= 0 && c.pending() > 0) {
        const ssize_t r =
            ::send(c.fd, c.buf.data() + c.head, c.pending(), MSG_NOSIGNAL | MSG_DONTWAIT);
        if (r > 0) {
            c.head += static_cast<std::size_t>(r);
            stats_.bytes_sent += static_cast<std::uint64_t>(r);
        } else if (r < 0 && (errno == EAGAIN || errno == EWOULDBLOCK)) {
            return;
        } else if (r < 0 && errno == EINTR) {
            continue;
        } else {
            CloseFd(c.fd);  // reset or broken pipe: the caller removes it
        }
    }
    if (c.pending() == 0) {
        c.buf.clear();
        c.head = 0;
    }
}

void LiveServer::Impl::DropClient(std::size_t i) {
    CloseFd(clients_[i].fd);
    clients_.erase(clients_.begin() + static_cast<std::ptrdiff_t>(i));
}

void LiveServer::Impl::ReadClient(M8Client& c) {
    // The client only reads (docs/m8-wire.md "Transport"): read to notice EOF, discard the rest.
    std::array<std::uint8_t, 512> sink{};
    for (;;) {
        const ssize_t r = ::recv(c.fd, sink.data(), sink.size(), MSG_DONTWAIT);
        if (r > 0) {
            continue;
        }
        if (r < 0 && (errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR)) {
            return;
        }
        CloseFd(c.fd);
        return;
    }
}

void LiveServer::Impl::AcceptM8() {
    for (;;) {
        const int fd = ::accept4(m8_listen_, nullptr, nullptr, SOCK_NONBLOCK | SOCK_CLOEXEC);
        if (fd < 0) {
            return;
        }
        const std::int64_t now = MonoNs();
        if (clients_.size() >= static_cast<std::size_t>(cfg_.max_m8_clients) ||
            now < down_until_mono_) {
            ::close(fd);
            ++stats_.clients_refused;
            continue;
        }
        // The stream starts at the next whole packet: a client gets what is fired while it
        // is connected, as from a real sensor.
        M8Client c;
        c.fd = fd;
        c.buf.reserve(cfg_.client_buffer_bytes + live::kMaxGarbageBytes);
        clients_.push_back(std::move(c));
        ++stats_.clients;
    }
}

void LiveServer::Impl::AcceptHttp(std::int64_t now_mono) {
    for (;;) {
        const int fd = ::accept4(http_listen_, nullptr, nullptr, SOCK_NONBLOCK | SOCK_CLOEXEC);
        if (fd < 0) {
            return;
        }
        if (http_.size() >= kMaxHttpConns) {
            ::close(fd);
            continue;
        }
        HttpConn h;
        h.fd = fd;
        h.deadline_ns = now_mono + kHttpTimeoutNs;
        http_.push_back(std::move(h));
    }
}

void LiveServer::Impl::ServeHttp(HttpConn& h, short revents) {
    if ((revents & POLLIN) != 0 && h.out.empty()) {
        std::array<char, 2048> buf{};
        const ssize_t r = ::recv(h.fd, buf.data(), buf.size(), MSG_DONTWAIT);
        if (r <= 0) {
            if (r == 0 || (errno != EAGAIN && errno != EWOULDBLOCK && errno != EINTR)) {
                CloseFd(h.fd);
            }
            return;
        }
        h.in.append(buf.data(), static_cast<std::size_t>(r));
        const bool complete =
            h.in.find("\r\n\r\n") != std::string::npos || h.in.find("\n\n") != std::string::npos;
        if (complete || h.in.size() >= kMaxHttpRequestBytes) {
            ++stats_.device_info_requests;
            h.out = h.in.rfind("GET /PSIA/System/deviceInfo ", 0) == 0
                        ? device_info_reply_cache_
                        : live::DeviceInfoHttpReply(h.in, scene_);
        }
    }
    if (!h.out.empty()) {
        while (h.sent < h.out.size()) {
            const ssize_t r = ::send(h.fd, h.out.data() + h.sent, h.out.size() - h.sent,
                                     MSG_NOSIGNAL | MSG_DONTWAIT);
            if (r > 0) {
                h.sent += static_cast<std::size_t>(r);
            } else if (r < 0 && (errno == EAGAIN || errno == EWOULDBLOCK)) {
                return;
            } else {
                break;
            }
        }
        CloseFd(h.fd);  // HTTP/1.0, Connection: close: the body ends at EOF
    }
}

void LiveServer::Impl::RelayPty(live::PtyPair& from, live::PtyPair& to) {
    std::array<std::uint8_t, 4096> buf{};
    for (;;) {
        const ssize_t r = ::read(from.master_fd, buf.data(), buf.size());
        if (r <= 0) {
            return;
        }
        // Modbus frames are a few hundred bytes at most; a peer that does not read loses them
        // (as on a serial line without a listener).
        const ssize_t w = ::write(to.master_fd, buf.data(), static_cast<std::size_t>(r));
        if (w > 0) {
            stats_.pty_bytes += static_cast<std::uint64_t>(w);
        }
    }
}

void LiveServer::Impl::ApplyFault(const live::FaultCommand& c, std::int64_t now_mono) {
    ++stats_.faults;
    switch (c.kind) {
        case live::FaultKind::kDrop:
            drop_next_ = true;
            break;
        case live::FaultKind::kGarbage:
            garbage_next_ = c.count;
            break;
        case live::FaultKind::kStall:
            stall_from_mono_ = now_mono;
            stall_until_mono_ = now_mono + MsToNs(c.value);
            break;
        case live::FaultKind::kReboot:
            // The connection goes with the sensor; the clock restarts from a new boot epoch.
            for (M8Client& cl : clients_) {
                CloseFd(cl.fd);
                ++stats_.clients_closed;
            }
            clients_.clear();
            rebooted_ = true;
            reboot_unix_ns_ = now_mono + offset_ns_ + MsToNs(c.value);
            down_from_mono_ = now_mono;
            down_until_mono_ = now_mono + MsToNs(c.value);
            break;
        default:
            break;  // PT faults are applied in Command()
    }
}

void LiveServer::Impl::Chunk(std::int64_t now_mono) {
    const bool more = sim_->Advance(now_mono + offset_ns_ + 1, *this);
    stats_.firings = sim_->stats().firings;
    const bool timed_out =
        cfg_.duration_s > 0.0 && now_mono - start_mono_ >= std::llround(cfg_.duration_s * 1e9);
    if (!more || timed_out) {
        finished_ = true;
        finished_cv_.notify_all();
    }
}

void LiveServer::Impl::RunLoop() {
    const std::int64_t chunk_ns = MsToNs(cfg_.chunk_ms);
    std::int64_t deadline = MonoNs();
    std::vector<pollfd> fds;
    fds.reserve(8 + kMaxHttpConns + static_cast<std::size_t>(cfg_.max_m8_clients));
    while (!stop_) {
        fds.clear();
        fds.push_back({wake_fd_, POLLIN, 0});
        fds.push_back({m8_listen_, POLLIN, 0});  // fd −1 is ignored by poll
        fds.push_back({http_listen_, POLLIN, 0});
        fds.push_back({pty_sim_.master_fd, POLLIN, 0});
        fds.push_back({pty_hatchd_.master_fd, POLLIN, 0});
        const std::size_t first_client = fds.size();
        for (const M8Client& c : clients_) {
            fds.push_back({c.fd, static_cast<short>(POLLIN | (c.pending() > 0 ? POLLOUT : 0)), 0});
        }
        const std::size_t first_http = fds.size();
        for (const HttpConn& h : http_) {
            fds.push_back({h.fd, static_cast<short>(h.out.empty() ? POLLIN : POLLOUT), 0});
        }
        // Once finished, only the sockets are served until Stop(): wake now and then.
        const std::int64_t wait =
            finished_ ? 100'000'000 : std::max<std::int64_t>(0, deadline - MonoNs());
        timespec ts{static_cast<time_t>(wait / 1'000'000'000),
                    static_cast<long>(wait % 1'000'000'000)};
        const int n = ::ppoll(fds.data(), fds.size(), &ts, nullptr);
        const std::int64_t now = MonoNs();

        std::lock_guard<std::mutex> lock(mu_);
        if (n > 0) {
            if ((fds[0].revents & POLLIN) != 0) {
                std::uint64_t v = 0;
                (void)::read(wake_fd_, &v, sizeof v);
            }
            if ((fds[1].revents & POLLIN) != 0) {
                AcceptM8();
            }
            if ((fds[2].revents & POLLIN) != 0) {
                AcceptHttp(now);
            }
            if ((fds[3].revents & POLLIN) != 0) {
                RelayPty(pty_sim_, pty_hatchd_);
            }
            if ((fds[4].revents & POLLIN) != 0) {
                RelayPty(pty_hatchd_, pty_sim_);
            }
            for (std::size_t i = first_client; i < first_http; ++i) {
                M8Client& c = clients_[i - first_client];
                if ((fds[i].revents & (POLLIN | POLLHUP | POLLERR)) != 0) {
                    ReadClient(c);
                }
                if (c.fd >= 0 && (fds[i].revents & POLLOUT) != 0) {
                    Flush(c);
                }
            }
            for (std::size_t i = first_http; i < fds.size(); ++i) {
                if (fds[i].revents != 0) {
                    ServeHttp(http_[i - first_http], fds[i].revents);
                }
            }
        }
        for (std::size_t i = clients_.size(); i-- > 0;) {
            if (clients_[i].fd < 0) {
                ++stats_.clients_closed;
                DropClient(i);
            }
        }
        for (std::size_t i = http_.size(); i-- > 0;) {
            if (http_[i].fd >= 0 && now > http_[i].deadline_ns) {
                CloseFd(http_[i].fd);
            }
            if (http_[i].fd < 0) {
                http_.erase(http_.begin() + static_cast<std::ptrdiff_t>(i));
            }
        }
        while (!commands_.empty()) {
            ApplyFault(commands_.front(), now);
            commands_.pop_front();
        }
        if (now < deadline || finished_) {
            continue;
        }
        // Never fall behind silently: every chunk's lateness is recorded; a chunk that woke a
        // whole period late is counted, and the schedule restarts from now (the firings of the
        // missed time are still generated, in this chunk).
        const std::int64_t late = now - deadline;
        chunk_hist_.Add(late);
        ++stats_.chunks;
        if (late > chunk_ns) {
            ++stats_.late_chunks;
        }
        Chunk(now);
        deadline += chunk_ns;
        if (deadline <= now) {
            deadline = now + chunk_ns;
        }
    }
}

void LiveServer::Impl::Run() {
    try {
        RunLoop();
    } catch (const std::exception& e) {
        // Only allocation can throw here; end the run rather than the process, and say why.
        std::lock_guard<std::mutex> lock(mu_);
        error_ = e.what();
        finished_ = true;
        finished_cv_.notify_all();
    }
}

// ------------------------------------------------------------------------------- LiveServer

LiveServer::LiveServer(Scene scene, LiveConfig config)
    : impl_(std::make_unique<Impl>(std::move(scene), std::move(config))) {}

LiveServer::~LiveServer() {
    Stop();
}

void LiveServer::Start() {
    if (impl_->thread_.joinable()) {
        return;
    }
    impl_->pt_->Start();
    impl_->thread_ = std::thread([this] { impl_->Run(); });
}

void LiveServer::Stop() {
    impl_->stop_ = true;
    impl_->Wake();
    if (impl_->thread_.joinable()) {
        impl_->thread_.join();
    }
    impl_->pt_->Stop();
    std::lock_guard<std::mutex> lock(impl_->mu_);
    for (M8Client& c : impl_->clients_) {
        CloseFd(c.fd);
    }
    impl_->clients_.clear();
}

bool LiveServer::finished() const {
    std::lock_guard<std::mutex> lock(impl_->mu_);
    return impl_->finished_;
}

bool LiveServer::WaitFinished(std::int64_t timeout_ms) const {
    std::unique_lock<std::mutex> lock(impl_->mu_);
    return impl_->finished_cv_.wait_for(lock, std::chrono::milliseconds(timeout_ms),
                                        [&] { return impl_->finished_; });
}

int LiveServer::m8_port() const {
    return impl_->m8_port_;
}
int LiveServer::device_info_port() const {
    return impl_->http_port_;
}
int LiveServer::pt_port() const {
    return impl_->cfg_.pt_rtu_pty ? 0 : impl_->pt_->port();
}
std::string LiveServer::pt_rtu_path() const {
    return impl_->pty_hatchd_.slave_path;
}

std::string LiveServer::ReadyLine() const {
    const LiveConfig& c = impl_->cfg_;
    std::ostringstream o;
    o << "READY";
    if (c.m8_udp) {
        o << " m8_udp=" << c.m8_udp_host << ':' << c.m8_udp_port;
    } else {
        o << " m8_tcp=" << m8_port();
    }
    if (c.device_info_port >= 0) {
        o << " device_info=" << device_info_port();
    }
    if (c.pt_rtu_pty) {
        o << " pt_rtu=" << pt_rtu_path();
    } else {
        o << " pt_tcp=" << pt_port();
    }
    return o.str();
}

std::string LiveServer::SummaryLine() const {
    const LiveStats s = Stats();
    std::ostringstream o;
    o.setf(std::ios::fixed);
    o.precision(3);
    const double run_s = static_cast<double>(MonoNs() - impl_->start_mono_) * 1e-9;
    o << "SUMMARY run_s=" << run_s << " firings=" << s.firings << " packets=" << s.packets
      << " packets_sent=" << s.packets_sent << " packets_unsent=" << s.packets_unsent
      << " bytes_sent=" << s.bytes_sent << " clients=" << s.clients
      << " clients_slow=" << s.clients_slow << " clients_refused=" << s.clients_refused
      << " udp_errors=" << s.udp_errors << " udp_lost=" << s.udp_lost
      << " device_info_requests=" << s.device_info_requests << " chunks=" << s.chunks
      << " late_chunks=" << s.late_chunks
      << " chunk_late_p50_ms=" << static_cast<double>(s.chunk_lateness.p50_ns) * 1e-6
      << " chunk_late_p99_ms=" << static_cast<double>(s.chunk_lateness.p99_ns) * 1e-6
      << " chunk_late_max_ms=" << static_cast<double>(s.chunk_lateness.max_ns) * 1e-6
      << " packet_age_p99_ms=" << static_cast<double>(s.packet_age.p99_ns) * 1e-6
      << " pt_requests=" << s.pt.requests << " pt_writes=" << s.pt.writes
      << " pt_connections=" << s.pt.connections << " faults=" << s.faults;
    std::lock_guard<std::mutex> lock(impl_->mu_);
    if (!impl_->error_.empty()) {
        o << " error=\"" << impl_->error_ << '"';
    }
    return o.str();
}

const pt::RegisterMapConfig& LiveServer::pt_map() const {
    return impl_->pt_map_;
}

void LiveServer::SetPlatform(double x_m, double y_m, double z_m) {
    impl_->pt_->SetPlatform(x_m, y_m, z_m);
}

LiveCommandResult LiveServer::Command(std::string_view line) {
    live::FaultCommand c;
    std::string error;
    if (!live::ParseFaultCommand(line, c, error)) {
        return {false, "ERR " + error};
    }
    pt::PtSimServer& p = *impl_->pt_;
    switch (c.kind) {
        case live::FaultKind::kDrop:
            if (impl_->cfg_.m8_udp) {
                return {false, "ERR drop: no connection to drop in UDP mode"};
            }
            [[fallthrough]];
        case live::FaultKind::kGarbage:
        case live::FaultKind::kStall:
        case live::FaultKind::kReboot: {
            std::lock_guard<std::mutex> lock(impl_->mu_);
            impl_->commands_.push_back(c);
            impl_->Wake();
            return {true, "OK " + c.text};
        }
        case live::FaultKind::kPtDrop:
            p.DropConnection();
            break;
        case live::FaultKind::kPtFreeze:
            p.SetFrozen(c.flag);
            break;
        case live::FaultKind::kPtExceptions:
            p.InjectExceptions(c.count, static_cast<int>(c.value));
            break;
        case live::FaultKind::kPtLate:
            p.InjectLateReplies(c.count, MsToNs(c.value));
            break;
        case live::FaultKind::kPtWrong:
            p.InjectWrongValues(c.count, c.value);
            break;
    }
    std::lock_guard<std::mutex> lock(impl_->mu_);
    ++impl_->stats_.faults;
    return {true, "OK " + c.text};
}

LiveStats LiveServer::Stats() const {
    LiveStats s;
    {
        std::lock_guard<std::mutex> lock(impl_->mu_);
        s = impl_->stats_;
        s.chunk_lateness = impl_->chunk_hist_.Summary();
        s.packet_age = impl_->age_hist_.Summary();
    }
    s.pt = impl_->pt_->Stats();
    return s;
}

std::string LiveServer::HatchdYaml() const {
    const LiveConfig& c = impl_->cfg_;
    HatchdYamlOptions o;
    o.m8_udp = c.m8_udp;
    if (c.m8_udp) {
        o.udp_bind = c.m8_udp_host;
        o.lidar_port = c.m8_udp_port;
        o.lidar_host = c.m8_udp_host;
    } else {
        o.lidar_host = "127.0.0.1";
        o.lidar_port = m8_port();
    }
    o.pt_rtu = c.pt_rtu_pty;
    o.rtu_device = pt_rtu_path();
    o.rtu_baud = c.pt_rtu_baud;
    o.pt_host = "127.0.0.1";
    o.pt_port = pt_port();
    // The simulated PT reports the pose of the moment a request arrives; the poller stamps a
    // sample at the request/response midpoint, so the latency is half the reply delay (a
    // loopback TCP round trip is tens of µs: 0). The scene's pt.latency_s is not emulated live.
    o.pt_latency_ms = static_cast<double>(impl_->rtu_reply_delay_ns_) * 0.5e-6;
    o.live_scan = true;
    // The original scene: its crane period sets scan.pause_s, its motion the geofence margin.
    return HatchdConfigYaml(impl_->scene_orig_, o);
}

nlohmann::json LiveServer::TruthJson() const {
    const Simulator& sim = *impl_->sim_;
    const bool motion = impl_->cfg_.live_motion_period_s > 0.0;
    std::vector<CycleTruth> cycles = sim.truth();
    if (!motion) {
        cycles.resize(1);
    }
    nlohmann::json j = TruthToJson(impl_->scene_, cycles);
    for (std::size_t i = 0; i < j["cycles"].size(); ++i) {
        nlohmann::json& c = j["cycles"][i];
        c.erase("scan");
        // Cycle i's pose holds from the end of slot i − 1 (Simulator::CycleAt).
        const std::int64_t from = i == 0 ? sim.start_ns() : cycles[i - 1].scan_end_ns;
        c["effective_from_unix_s"] = static_cast<double>(from) * 1e-9;
    }
    j["live"] = {
        {"motion", motion},
        {"motion_period_s", impl_->cfg_.live_motion_period_s},
        {"start_unix_s", static_cast<double>(sim.start_ns()) * 1e-9},
        {"end_unix_s", static_cast<double>(sim.end_ns()) * 1e-9},
        {"unix_minus_monotonic_ns", impl_->offset_ns_},
        {"note",
         "host UNIX ns = CLOCK_MONOTONIC ns + unix_minus_monotonic_ns; the PT moves as "
         "commanded, so there are no scripted scan times"},
    };
    return j;
}

const Scene& LiveServer::scene() const {
    return impl_->scene_;
}
std::int64_t LiveServer::unix_minus_monotonic_ns() const {
    return impl_->offset_ns_;
}
pt::AxisState LiveServer::PanAt(std::int64_t monotonic_ns) const {
    return impl_->pt_->PanAt(monotonic_ns);
}
pt::AxisState LiveServer::TiltAt(std::int64_t monotonic_ns) const {
    return impl_->pt_->TiltAt(monotonic_ns);
}

}  // namespace hatch::sim
