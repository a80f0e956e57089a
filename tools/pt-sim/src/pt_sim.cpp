// PT simulator (tools/pt-sim/README.md; the map: drivers/pt/README.md "Register map").
#include "hatch/pt/pt_sim.hpp"

#include <modbus.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <mutex>
#include <stdexcept>

namespace hatch::pt {
namespace {

constexpr int kPollIntervalMs = 20;  // how often the loop looks at the stop flag

double Seconds(std::int64_t t_ns) {
    return static_cast<double>(t_ns) * 1e-9;
}

void SleepNs(std::int64_t ns, const std::atomic<bool>& stop) {
    const std::int64_t end = MonotonicNowNs() + ns;
    while (!stop) {
        const std::int64_t left = end - MonotonicNowNs();
        if (left <= 0)
            return;
        const std::int64_t slice = std::min<std::int64_t>(left, 20'000'000);
        timespec ts{0, static_cast<long>(slice)};
        nanosleep(&ts, nullptr);
    }
}

}  // namespace

struct PtSimServer::Impl {
    explicit Impl(PtSimConfig c)
        : cfg(std::move(c)),
          map(cfg.map),
          kin(cfg.pan_limits, cfg.tilt_limits, cfg.pan0_deg, cfg.tilt0_deg) {}

    ~Impl() {
        if (client_fd >= 0)
            close(client_fd);
        if (listen_fd >= 0)
            close(listen_fd);
        if (mapping != nullptr)
            modbus_mapping_free(mapping);
        if (ctx != nullptr) {
            if (cfg.link == LinkKind::kRtu)
                modbus_close(ctx);
            modbus_free(ctx);
        }
    }

    void Open();
    void Run();
    void RunTcp();
    void RunRtu();
    void Serve(const std::uint8_t* req, int len);
    void UpdateRegisters(std::int64_t now_ns);
    void ApplyWrites(std::int64_t now_ns);
    std::uint16_t* Registers(Table t) {
        return t == Table::kHolding ? mapping->tab_registers : mapping->tab_input_registers;
    }
    std::uint8_t* Bits(Table t) {
        return t == Table::kCoil ? mapping->tab_bits : mapping->tab_input_bits;
    }
    void Put(Signal s, double value) {
        const SignalSpec& spec = map.spec(s);
        if (!spec.enabled)
            return;
        std::array<std::uint16_t, 2> w{};
        const std::size_t n = map.EncodeValue(s, value, w);
        for (std::size_t i = 0; i < n; ++i)
            Registers(spec.table)[spec.address + i] = w[i];
    }
    void PutBit(Signal s, bool on) {
        const SignalSpec& spec = map.spec(s);
        if (!spec.enabled)
            return;
        const bool level = spec.active_high ? on : !on;
        if (spec.table == Table::kCoil || spec.table == Table::kDiscrete) {
            Bits(spec.table)[spec.address] = level ? 1 : 0;
            return;
        }
        std::uint16_t& reg = Registers(spec.table)[spec.address];
        auto host = SwapBytesIf(reg, spec.byte_order);
        const auto mask = static_cast<std::uint16_t>(1u << static_cast<unsigned>(spec.bit));
        host = static_cast<std::uint16_t>(level ? (host | mask) : (host & ~mask));
        reg = SwapBytesIf(host, spec.byte_order);
    }
    double Get(Signal s) {
        const SignalSpec& spec = map.spec(s);
        const std::array<std::uint16_t, 2> w = {Registers(spec.table)[spec.address],
                                                RegisterMap::Width(spec) > 1
                                                    ? Registers(spec.table)[spec.address + 1]
                                                    : std::uint16_t{0}};
        return map.DecodeValue(s, std::span(w).first(RegisterMap::Width(spec)));
    }

    PtSimConfig cfg;
    RegisterMap map;
    modbus_t* ctx = nullptr;
    modbus_mapping_t* mapping = nullptr;
    int listen_fd = -1;
    int client_fd = -1;
    int bound_port = 0;
    std::atomic<bool> stop{false};
    std::atomic<bool> drop{false};

    mutable std::mutex mu;  // guards everything below
    PtKinematics kin;
    double pan_speed = 0.0;
    double tilt_speed = 0.0;
    int late_count = 0;
    std::int64_t late_delay_ns = 0;
    int exc_count = 0;
    int exc_code = 0;
    int wrong_count = 0;
    double wrong_offset_deg = 0.0;
    bool frozen = false;
    std::array<double, 3> platform_m{};  // served when the map has platform_x/y/z
    std::int64_t reply_delay_ns = 0;
    std::uint64_t heartbeat = 0;
    PtSimStats stats;
};

void PtSimServer::Impl::Open() {
    pan_speed = cfg.default_speed_deg_s;
    tilt_speed = cfg.default_speed_deg_s;
    reply_delay_ns = cfg.reply_delay_ns;
    std::array<int, 4> size{1, 1, 1, 1};  // bits, input bits, holding, input registers
    for (std::size_t i = 0; i < kSignalCount; ++i) {
        const SignalSpec& s = cfg.map.signals[i];
        if (!s.enabled)
            continue;
        const int end = s.address + RegisterMap::Width(s);
        const std::size_t k = s.table == Table::kCoil       ? 0
                              : s.table == Table::kDiscrete ? 1
                              : s.table == Table::kHolding  ? 2
                                                            : 3;
        size[k] = std::max(size[k], end);
    }
    mapping = modbus_mapping_new(size[0], size[1], size[2], size[3]);
    if (mapping == nullptr)
        throw std::runtime_error("pt-sim: modbus_mapping_new failed");
    // Targets and speeds start at the initial pose, so writing only a target moves the axis.
    Put(Signal::kPanTarget, cfg.pan0_deg);
    Put(Signal::kTiltTarget, cfg.tilt0_deg);
    Put(Signal::kPanSpeed, cfg.default_speed_deg_s);
    Put(Signal::kTiltSpeed, cfg.default_speed_deg_s);
    UpdateRegisters(MonotonicNowNs());

    if (cfg.link == LinkKind::kTcp) {
        ctx = modbus_new_tcp(cfg.tcp_host.c_str(), cfg.tcp_port);
        if (ctx == nullptr)
            throw std::runtime_error("pt-sim: bad tcp host " + cfg.tcp_host);
        listen_fd = modbus_tcp_listen(ctx, 4);
        if (listen_fd < 0) {
            throw std::runtime_error("pt-sim: cannot listen on " + cfg.tcp_host + ":" +
                                     std::to_string(cfg.tcp_port) + ": " + std::strerror(errno));
        }
        sockaddr_in addr{};
        socklen_t len = sizeof addr;
        if (getsockname(listen_fd, reinterpret_cast<sockaddr*>(&addr), &len) == 0) {
            bound_port = ntohs(addr.sin_port);
        }
    } else {
        const RtuLinkConfig& r = cfg.rtu;
        ctx = modbus_new_rtu(r.device.c_str(), r.baud, r.parity, r.data_bits, r.stop_bits);
        if (ctx == nullptr)
            throw std::runtime_error("pt-sim: bad rtu settings for " + r.device);
        modbus_set_slave(ctx, cfg.unit_id);
        if (modbus_connect(ctx) != 0) {
            throw std::runtime_error("pt-sim: cannot open " + r.device + ": " +
                                     std::strerror(errno));
        }
        modbus_flush(ctx);
    }
    modbus_set_indication_timeout(ctx, 1, 0);
}

void PtSimServer::Impl::UpdateRegisters(std::int64_t now_ns) {
    const double t = Seconds(now_ns);
    const AxisState p = kin.Pan(t);
    const AxisState q = kin.Tilt(t);
    if (!frozen) {
        double pan = p.pos;
        if (wrong_count > 0) {
            pan += wrong_offset_deg;
            --wrong_count;
            ++stats.wrong_values;
        }
        Put(Signal::kPanPos, pan);
        Put(Signal::kTiltPos, q.pos);
        Put(Signal::kPanVel, p.vel);
        Put(Signal::kTiltVel, q.vel);
        const SignalSpec& hb = map.spec(Signal::kHeartbeat);
        Put(Signal::kHeartbeat, hb.scale * static_cast<double>(heartbeat++ % 65536u) + hb.offset);
    }
    Put(Signal::kPlatformX, platform_m[0]);
    Put(Signal::kPlatformY, platform_m[1]);
    Put(Signal::kPlatformZ, platform_m[2]);
    const bool done = p.done && q.done;
    const bool in_pos = done &&
                        std::fabs(p.pos - kin.Pan(1e18).pos) <= cfg.in_position_tolerance_deg &&
                        std::fabs(q.pos - kin.Tilt(1e18).pos) <= cfg.in_position_tolerance_deg;
    PutBit(Signal::kMoving, !done);
    PutBit(Signal::kInPosition, in_pos);
    PutBit(Signal::kFault, false);
}

void PtSimServer::Impl::ApplyWrites(std::int64_t now_ns) {
    const double pan_t =
        map.spec(Signal::kPanTarget).enabled ? Get(Signal::kPanTarget) : kin.Pan(1e18).pos;
    const double tilt_t =
        map.spec(Signal::kTiltTarget).enabled ? Get(Signal::kTiltTarget) : kin.Tilt(1e18).pos;
    if (map.spec(Signal::kPanSpeed).enabled)
        pan_speed = Get(Signal::kPanSpeed);
    if (map.spec(Signal::kTiltSpeed).enabled)
        tilt_speed = Get(Signal::kTiltSpeed);
    if (!std::isfinite(pan_t) || !std::isfinite(tilt_t))
        return;
    // Pan targets are angles in the wrap range: go the short way round from the current pose.
    double pan_goal = pan_t;
    const SignalSpec& pan_spec = map.spec(Signal::kPanPos);
    if (pan_spec.wrap) {
        const double period = pan_spec.wrap_max_deg - pan_spec.wrap_min_deg;
        const double cur = kin.Pan(Seconds(now_ns)).pos;
        pan_goal = cur + std::remainder(pan_t - cur, period);
    }
    kin.Command(Seconds(now_ns), pan_goal, tilt_t, pan_speed, tilt_speed);
    ++stats.writes;
}

void PtSimServer::Impl::Serve(const std::uint8_t* req, int len) {
    const int header = modbus_get_header_length(ctx);
    if (len <= header)
        return;
    const std::uint8_t function = req[header];
    std::int64_t delay = 0;
    int exception = 0;
    {
        std::lock_guard<std::mutex> lock(mu);
        ++stats.requests;
        // Values are taken at request time: a late reply carries old data, as a real one would.
        UpdateRegisters(MonotonicNowNs());
        if (exc_count > 0) {
            --exc_count;
            exception = exc_code;
            ++stats.exceptions_sent;
        }
        delay = reply_delay_ns;
        if (late_count > 0) {
            --late_count;
            delay += late_delay_ns;
            ++stats.late_replies;
        }
    }
    if (delay > 0)
        SleepNs(delay, stop);
    if (exception != 0) {
        modbus_reply_exception(ctx, req, static_cast<unsigned>(exception));
        return;
    }
    std::lock_guard<std::mutex> lock(mu);
    if (modbus_reply(ctx, req, len, mapping) >= 0)
        ++stats.replies;
    if (function == MODBUS_FC_WRITE_SINGLE_REGISTER ||
        function == MODBUS_FC_WRITE_MULTIPLE_REGISTERS ||
        function == MODBUS_FC_WRITE_AND_READ_REGISTERS) {
        ApplyWrites(MonotonicNowNs());
    }
}

void PtSimServer::Impl::RunTcp() {
    std::array<std::uint8_t, MODBUS_TCP_MAX_ADU_LENGTH> buf{};
    while (!stop) {
        if (drop.exchange(false) && client_fd >= 0) {
            close(client_fd);
            client_fd = -1;
            modbus_set_socket(ctx, -1);
        }
        std::array<pollfd, 2> fds{};
        fds[0] = {listen_fd, POLLIN, 0};
        fds[1] = {client_fd, POLLIN, 0};
        const nfds_t n = client_fd >= 0 ? 2 : 1;
        if (poll(fds.data(), n, kPollIntervalMs) <= 0)
            continue;
        if ((fds[0].revents & POLLIN) != 0) {
            const int fd = accept4(listen_fd, nullptr, nullptr, SOCK_CLOEXEC);
            if (fd >= 0) {
                // One client at a time: a reconnecting poller replaces its old socket.
                if (client_fd >= 0)
                    close(client_fd);
                client_fd = fd;
                modbus_set_socket(ctx, fd);
                std::lock_guard<std::mutex> lock(mu);
                ++stats.connections;
            }
            continue;
        }
        if (n == 2 && (fds[1].revents & (POLLIN | POLLHUP | POLLERR)) != 0) {
            const int rc = modbus_receive(ctx, buf.data());
            if (rc > 0) {
                Serve(buf.data(), rc);
            } else if (rc < 0) {
                close(client_fd);
                client_fd = -1;
                modbus_set_socket(ctx, -1);
            }
        }
    }
}

void PtSimServer::Impl::RunRtu() {
    std::array<std::uint8_t, MODBUS_RTU_MAX_ADU_LENGTH> buf{};
    const int fd = modbus_get_socket(ctx);
    while (!stop) {
        pollfd p{fd, POLLIN, 0};
        if (poll(&p, 1, kPollIntervalMs) <= 0)
            continue;
        const int rc = modbus_receive(ctx, buf.data());
        if (rc > 0) {
            Serve(buf.data(), rc);
        } else if (rc < 0) {
            modbus_flush(ctx);  // bad CRC or a partial frame: resynchronise on silence
        }
    }
}

void PtSimServer::Impl::Run() {
    if (cfg.link == LinkKind::kTcp) {
        RunTcp();
    } else {
        RunRtu();
    }
}

PtSimServer::PtSimServer(PtSimConfig config) : impl_(std::make_unique<Impl>(std::move(config))) {
    impl_->Open();
}

PtSimServer::~PtSimServer() {
    Stop();
}

void PtSimServer::Start() {
    if (thread_.joinable())
        return;
    impl_->stop = false;
    thread_ = std::thread([this] { impl_->Run(); });
}

void PtSimServer::Stop() {
    if (!thread_.joinable())
        return;
    impl_->stop = true;
    thread_.join();
}

int PtSimServer::port() const {
    return impl_->bound_port;
}

void PtSimServer::Command(double pan_target_deg,
                          double tilt_target_deg,
                          double pan_speed_deg_s,
                          double tilt_speed_deg_s) {
    std::lock_guard<std::mutex> lock(impl_->mu);
    impl_->pan_speed = pan_speed_deg_s;
    impl_->tilt_speed = tilt_speed_deg_s;
    impl_->kin.Command(Seconds(MonotonicNowNs()), pan_target_deg, tilt_target_deg, pan_speed_deg_s,
                       tilt_speed_deg_s);
}

AxisState PtSimServer::PanAt(std::int64_t t_ns) const {
    std::lock_guard<std::mutex> lock(impl_->mu);
    return impl_->kin.Pan(Seconds(t_ns));
}

AxisState PtSimServer::TiltAt(std::int64_t t_ns) const {
    std::lock_guard<std::mutex> lock(impl_->mu);
    return impl_->kin.Tilt(Seconds(t_ns));
}

void PtSimServer::SetPlatform(double x_m, double y_m, double z_m) {
    std::lock_guard<std::mutex> lock(impl_->mu);
    impl_->platform_m = {x_m, y_m, z_m};
}

void PtSimServer::InjectLateReplies(int count, std::int64_t delay_ns) {
    std::lock_guard<std::mutex> lock(impl_->mu);
    impl_->late_count = count;
    impl_->late_delay_ns = delay_ns;
}

void PtSimServer::InjectExceptions(int count, int code) {
    std::lock_guard<std::mutex> lock(impl_->mu);
    impl_->exc_count = count;
    impl_->exc_code = code;
}

void PtSimServer::InjectWrongValues(int count, double pan_offset_deg) {
    std::lock_guard<std::mutex> lock(impl_->mu);
    impl_->wrong_count = count;
    impl_->wrong_offset_deg = pan_offset_deg;
}

void PtSimServer::SetFrozen(bool frozen) {
    std::lock_guard<std::mutex> lock(impl_->mu);
    impl_->frozen = frozen;
}

void PtSimServer::SetReplyDelay(std::int64_t delay_ns) {
    std::lock_guard<std::mutex> lock(impl_->mu);
    impl_->reply_delay_ns = delay_ns;
}

void PtSimServer::DropConnection() {
    impl_->drop = true;
}

PtSimStats PtSimServer::Stats() const {
    std::lock_guard<std::mutex> lock(impl_->mu);
    return impl_->stats;
}

}  // namespace hatch::pt
