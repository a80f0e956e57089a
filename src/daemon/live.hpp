// `hatchd run` (README.md "Commands"): the live graph on one Asio io_context. The M8 TCP client
// (or UDP receiver) hands framed packets to the ScanEngine; the PT poller thread posts its
// samples into the loop; a tick timer finishes scans whose data stopped and drives the scan
// controller; every cycle goes to the JSON server, the log and (with `record`) the capture.
//
// Time: every engine time is CLOCK_MONOTONIC plus one offset to UNIX time taken at start, so
// the cycle object's scan times are UNIX seconds, a clock step (NTP) never bends a scan, and a
// recording replays with the very numbers live saw.
#pragma once

// Boost 1.74 asio uses std::exchange without including <utility> under C++20.
#include <utility>

#include "config.hpp"
#include "json_server.hpp"

#include <boost/asio.hpp>
#include <nlohmann/json.hpp>

#include <cstdint>
#include <functional>
#include <memory>
#include <string>

namespace hatch::daemon {

struct LiveOptions {
    /// `record`: write what replay needs into this pcapng file (record.hpp). Empty: none.
    std::string record_path;
    /// Every cycle object, after the server has it (tests; main logs it anyway).
    std::function<void(const nlohmann::json& cycle)> on_cycle;
    /// A short health line after every cycle and on link changes (systemd STATUS=).
    std::function<void(const std::string& status)> on_status;
    /// Called on every tick from the loop (systemd WATCHDOG=1: the loop is alive).
    std::function<void()> on_tick;
    int tick_ms = 50;
};

class LiveDaemon {
  public:
    /// Builds every part; opens the JSON socket and (UDP) the M8 socket. @throw ConfigError /
    /// std::invalid_argument naming the key, std::runtime_error when a socket or file cannot be
    /// opened: nothing has started then.
    LiveDaemon(boost::asio::io_context& io, const DaemonConfig& config, LiveOptions options = {});
    ~LiveDaemon();
    LiveDaemon(const LiveDaemon&) = delete;
    LiveDaemon& operator=(const LiveDaemon&) = delete;

    /// Connects, starts the poller thread and the timers. Call on (or before running) the loop.
    void Start();
    /// Stops every source and the server, flushes the recording; the io_context then runs out.
    /// Prompt (at most one PT response timeout). Idempotent. Call on the loop thread.
    void Stop();

    /// The `status` reply (tools/hatchctl/README.md, docs/json-schema/) (without the server's
    /// "clients" part).
    nlohmann::json Status() const;
    /// The bound JSON port (useful with server.port 0); 0 when the server is disabled.
    uint16_t json_port() const;
    /// The bound M8 UDP port (useful with lidar.udp.port 0); 0 for TCP.
    uint16_t m8_udp_port() const;
    /// The bound Modbus/TCP port of plc.modbus; 0 when it is disabled.
    uint16_t plc_port() const;
    /// The bound port of the page (http); 0 when it is disabled.
    uint16_t http_port() const;
    /// This start's run id (in every cycle object, `status` and the PLC's registers).
    uint32_t run_id() const;

    struct Impl;

  private:
    std::shared_ptr<Impl> impl_;
};

}  // namespace hatch::daemon
