// PT simulator: a libmodbus server (TCP on loopback, or RTU on a serial device or pty) whose two
// axes move toward their written targets with speed and acceleration limits on CLOCK_MONOTONIC,
// answering with the register map, with fault injection.
#pragma once

#include <atomic>
#include <cstdint>
#include <memory>
#include <string>
#include <thread>

#include "hatch/pt/motion.hpp"
#include "hatch/pt/poller.hpp"
#include "hatch/pt/register_map.hpp"

namespace hatch::pt {

struct PtSimConfig {
    RegisterMapConfig map = DefaultRegisterMapConfig();
    AxisLimits pan_limits{30.0, 60.0};  ///< deg/s, deg/s²
    AxisLimits tilt_limits{30.0, 60.0};
    double pan0_deg = 0.0;
    double tilt0_deg = 0.0;
    double default_speed_deg_s = 8.0;  ///< until a speed register is written
    LinkKind link = LinkKind::kTcp;
    std::string tcp_host = "127.0.0.1";
    int tcp_port = 0;  ///< 0: an ephemeral port (see PtSimServer::port())
    RtuLinkConfig rtu;
    int unit_id = 1;
    std::int64_t reply_delay_ns = 0;  ///< emulated wire time + turnaround (a pty has none)
    double in_position_tolerance_deg = 0.02;
};

struct PtSimStats {
    std::uint64_t requests = 0;
    std::uint64_t replies = 0;
    std::uint64_t exceptions_sent = 0;
    std::uint64_t late_replies = 0;
    std::uint64_t wrong_values = 0;
    std::uint64_t writes = 0;
    std::uint64_t connections = 0;
};

class PtSimServer {
  public:
    /// Binds (TCP) or opens (RTU) at once. @throw std::runtime_error naming the endpoint.
    explicit PtSimServer(PtSimConfig config);
    ~PtSimServer();
    PtSimServer(const PtSimServer&) = delete;
    PtSimServer& operator=(const PtSimServer&) = delete;

    void Start();
    void Stop();
    int port() const;  ///< the bound TCP port

    /// Commands the axes directly (as a register write would), at the current time.
    void Command(double pan_target_deg,
                 double tilt_target_deg,
                 double pan_speed_deg_s,
                 double tilt_speed_deg_s);
    /// Truth: the pose at a CLOCK_MONOTONIC time, in degrees (pan unwrapped).
    AxisState PanAt(std::int64_t t_ns) const;
    AxisState TiltAt(std::int64_t t_ns) const;

    /// The platform position the platform_x/y/z registers report from now on (metres; only
    /// where the map has them). Thread-safe.
    void SetPlatform(double x_m, double y_m, double z_m);

    // Fault injection, thread-safe: the next `count` replies are affected.
    void InjectLateReplies(int count, std::int64_t delay_ns);
    void InjectExceptions(int count, int code);
    void InjectWrongValues(int count, double pan_offset_deg);
    void SetFrozen(bool frozen);
    void DropConnection();
    void SetReplyDelay(std::int64_t delay_ns);

    PtSimStats Stats() const;

  private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
    std::thread thread_;
};

}  // namespace hatch::pt
