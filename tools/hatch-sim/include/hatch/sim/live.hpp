// hatch-sim --live: the scene served on loopback in real
// time, so hatchd runs against it as against the crane: a simulated M8 (TCP server on 4141 or
// UDP datagrams, docs/m8-wire.md), its deviceInfo HTTP endpoint and the PT simulator (Modbus/TCP
// or RTU on a pty, drivers/pt/README.md) that moves only as written to its target and speed
// registers. Every beam is cast with the pose the PT simulator really had at that firing.
//
// Real time only, on purpose: hatchd stamps firings on its own clock and maps sensor time to host
// time with a drift fit clamped at ±500 ppm, so a stream k× faster than the wall clock can never
// be consistent with it. Soaks go faster with faster sweeps and short crane periods in the scene.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <string_view>

#include <nlohmann/json_fwd.hpp>

#include "hatch/pt/pt_sim.hpp"
#include "hatch/sim/scene.hpp"

namespace hatch::sim {

struct LiveConfig {
    // M8 (docs/m8-wire.md "Transport"). Everything binds to loopback only.
    int m8_port = 4141;   ///< TCP server port; 0: ephemeral (see LiveServer::m8_port)
    bool m8_udp = false;  ///< send datagrams to m8_udp_host:m8_udp_port instead
    std::string m8_udp_host = "127.0.0.1";  ///< must be a loopback address
    int m8_udp_port = 4141;
    int max_m8_clients = 8;  ///< further connections are accepted and closed at once
    /// Unsent bytes kept per client before it is dropped as too slow: the sensor is said to
    /// buffer about 300 kB for a client (docs/m8-wire.md "Transport").
    std::size_t client_buffer_bytes = 300 * 1024;
    // deviceInfo (docs/m8-wire.md "deviceInfo": GET /PSIA/System/deviceInfo on 7780).
    int device_info_port = 7780;  ///< 0: ephemeral; -1: not served
    // PT (drivers/pt/README.md "Register map"; tools/pt-sim/README.md).
    int pt_port = 1502;       ///< Modbus/TCP port; 0: ephemeral (unused with pt_rtu_pty)
    bool pt_rtu_pty = false;  ///< Modbus RTU on a pty instead; see LiveServer::pt_rtu_path
    int pt_rtu_baud = 115200;
    // Pacing.
    double chunk_ms = 5.0;    ///< generate and send every this often (1..50)
    double duration_s = 0.0;  ///< stop by itself after this long; 0: until Stop()
    /// 0: the hatch stays at cycle 0's pose. > 0: step through the scene's cycles' poses, one
    /// every this many seconds (after the first sweep's duration), then stay at the last.
    double live_motion_period_s = 0.0;
    double reboot_uptime_s = 20.0;  ///< the sensor's uptime at its first packet after `reboot`
    /// Also serve the platform position (world.platform.source modbus): platform_x/y/z in
    /// holding 20..25, int32 in mm (LiveServer::pt_map has the map; SetPlatform the value).
    bool pt_platform_registers = false;
};

/// Lateness histogram summary, nanoseconds.
struct LatenessStats {
    std::uint64_t count = 0;
    std::int64_t p50_ns = 0;
    std::int64_t p99_ns = 0;
    std::int64_t max_ns = 0;
};

struct LiveStats {
    std::uint64_t firings = 0;          ///< generated (cast)
    std::uint64_t packets = 0;          ///< encoded M8 packets
    std::uint64_t packets_sent = 0;     ///< packets handed to at least one client (or UDP)
    std::uint64_t packets_unsent = 0;   ///< no client connected, or a stall/reboot in force
    std::uint64_t bytes_sent = 0;       ///< M8 bytes written to sockets, all clients
    std::uint64_t clients = 0;          ///< M8 TCP connections accepted and served
    std::uint64_t clients_refused = 0;  ///< over max_m8_clients, or during a reboot
    std::uint64_t clients_slow = 0;     ///< dropped: more than client_buffer_bytes unsent
    std::uint64_t clients_closed = 0;   ///< gone by the peer (EOF, reset)
    std::uint64_t udp_errors = 0;       ///< sendto failures (no receiver yet, buffer full)
    std::uint64_t udp_lost = 0;         ///< not sent: capture.udp_datagram_loss_probability
    std::uint64_t device_info_requests = 0;
    std::uint64_t chunks = 0;
    std::uint64_t late_chunks = 0;  ///< woke more than one chunk period after their deadline
    LatenessStats chunk_lateness;   ///< wake-up time − the chunk's deadline
    LatenessStats packet_age;       ///< send time − the packet's last firing's time
    std::uint64_t pty_bytes = 0;    ///< relayed between the two pty pairs
    std::uint64_t faults = 0;       ///< fault commands applied
    pt::PtSimStats pt;
};

/// One command of the fault-injection language (one line on stdin), parsed and checked.
struct LiveCommandResult {
    bool ok = false;
    std::string reply;  ///< "OK drop" or "ERR <why>"
};

class LiveServer {
  public:
    /// Validates the config (std::invalid_argument naming the field), builds the simulator with
    /// the scene made endless (see live.cpp), binds every socket and opens the ptys
    /// (std::runtime_error naming the endpoint). Serving begins with Start().
    LiveServer(Scene scene, LiveConfig config);
    ~LiveServer();
    LiveServer(const LiveServer&) = delete;
    LiveServer& operator=(const LiveServer&) = delete;

    void Start();
    /// Prompt: closes every connection. Idempotent.
    void Stop();
    /// True once the run ended by itself (duration reached, end of the timeline).
    bool finished() const;
    /// Waits until finished() or the timeout; returns finished().
    bool WaitFinished(std::int64_t timeout_ms) const;

    int m8_port() const;           ///< bound TCP port (0 in UDP mode)
    int device_info_port() const;  ///< bound HTTP port (0 when not served)
    int pt_port() const;           ///< bound Modbus/TCP port (0 in RTU mode)
    /// The PT simulator's register map (hatchd's pt.registers must match it).
    const pt::RegisterMapConfig& pt_map() const;
    /// The platform position the PT server reports (with pt_platform_registers). Thread-safe.
    void SetPlatform(double x_m, double y_m, double z_m);
    std::string pt_rtu_path() const;  ///< the pty slave hatchd opens (empty in TCP mode)

    /// `READY m8_tcp=… device_info=… pt_tcp=…` (or m8_udp=HOST:PORT, pt_rtu=PATH).
    std::string ReadyLine() const;
    /// One line: firings, packets sent, clients, late chunks, PT requests/writes.
    std::string SummaryLine() const;
    /// Thread-safe. drop | garbage N | stall MS | reboot [MS] | pt-drop | pt-freeze on|off |
    /// pt-exceptions N CODE | pt-late N MS | pt-wrong N DEG. M8 faults take effect at the next
    /// packet; PT faults at once.
    LiveCommandResult Command(std::string_view line);
    LiveStats Stats() const;

    /// The hatchd.yaml for this run (transport, ports, pty settings, scan section).
    std::string HatchdYaml() const;
    /// Truth of the hatch as served: cycle 0 (static), or every cycle's pose with the host UNIX
    /// time it took effect (live motion). TruthToJson's layout, with `effective_from_unix_s`
    /// instead of the scan times.
    nlohmann::json TruthJson() const;

    /// The scene as served (cycles rewritten for the endless timeline).
    const Scene& scene() const;
    /// The clock map, taken once at construction: host UNIX ns = CLOCK_MONOTONIC ns + offset.
    std::int64_t unix_minus_monotonic_ns() const;
    /// Truth of the PT (degrees, pan unwrapped) at a CLOCK_MONOTONIC time.
    pt::AxisState PanAt(std::int64_t monotonic_ns) const;
    pt::AxisState TiltAt(std::int64_t monotonic_ns) const;

  private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
};

/// Parses `HOST:PORT` for --m8-udp; throws std::invalid_argument unless HOST is loopback
/// (127.0.0.0/8, localhost) and PORT in 1..65535.
void ParseLoopbackEndpoint(std::string_view text, std::string& host, int& port);

}  // namespace hatch::sim
