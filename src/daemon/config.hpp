// hatchd's configuration: one struct per section of the YAML file (config/hatchd.yaml), each
// made of the modules' own config structs, so every module gets only its fields.
#pragma once

#include "hatch/enum_table.hpp"
#include "hatch/estimator.hpp"
#include "hatch/m8/codec.hpp"
#include "hatch/m8/net.hpp"
#include "hatch/m8/points.hpp"
#include "hatch/pipeline.hpp"
#include "hatch/pt/angle_track.hpp"
#include "hatch/pt/commander.hpp"
#include "hatch/pt/poller.hpp"
#include "hatch/pt/register_map.hpp"
#include "hatch/transform.hpp"
#include "platform_track.hpp"
#include "plc_modbus.hpp"
#include "scan_engine.hpp"
#include "sweep_segmenter.hpp"
#include "web/http_server.hpp"
#include "web/record_ring.hpp"
#include "web/scan_view.hpp"

#include <Eigen/Core>

#include <cstdint>
#include <map>
#include <string>

namespace hatch::daemon {

enum class LidarTransport : uint8_t { kTcp, kUdp };
inline constexpr auto kLidarTransportNames = std::to_array<EnumName<LidarTransport>>(
    {{LidarTransport::kTcp, "tcp"}, {LidarTransport::kUdp, "udp"}});
constexpr const char* LidarTransportName(LidarTransport t) {
    return NameOf(kLidarTransportNames, t);
}

struct LidarSection {
    LidarTransport transport = LidarTransport::kTcp;
    m8::TcpClientConfig tcp;    ///< host, port (4141), timeouts, backoff
    m8::UdpReceiverConfig udp;  ///< bind, port, SO_RCVBUF
    m8::DecoderConfig decoder;
    m8::PointConfig points;  ///< return selection, range limits, vertical angles
    Eigen::Vector3d mount_xyz_m = Eigen::Vector3d::Zero();            ///< t_TL
    Eigen::Vector3d mount_rpy_deg = Eigen::Vector3d(0.0, 90.0, 0.0);  ///< R_TL: swipe mount
    /// σ of each mount angle as commissioned (ResultConfig::mount_sigma_rad); 0: exact.
    double mount_sigma_deg = 0.0;
};

struct PtSection {
    pt::PollerConfig poller;  ///< link tcp|rtu, unit id, poll rate, timeouts
    pt::RegisterMapConfig registers = pt::DefaultRegisterMapConfig();
    pt::AngleTrackConfig track;  ///< latency, gaps, extrapolation, staleness
    /// σ of latency_ms as measured (hatchd calibrate's ±); 0: exact.
    double latency_sigma_ms = 0.0;
    pt::CommanderConfig commander;
    Eigen::Vector3d tilt_axis_offset_m = Eigen::Vector3d::Zero();  ///< t_BT
};

enum class ScanMode : uint8_t { kSwipe, kCircular };
inline constexpr auto kScanModeNames = std::to_array<EnumName<ScanMode>>(
    {{ScanMode::kSwipe, "swipe"}, {ScanMode::kCircular, "circular"}});
enum class ScanTrigger : uint8_t { kAuto, kCommand };
inline constexpr auto kScanTriggerNames = std::to_array<EnumName<ScanTrigger>>(
    {{ScanTrigger::kAuto, "auto"}, {ScanTrigger::kCommand, "command"}});

struct ScanSection {
    ScanMode mode = ScanMode::kSwipe;
    ScanTrigger trigger = ScanTrigger::kAuto;
    double from_deg = -5.0;  ///< sweep start on the scan axis (tilt for swipe, pan for circular)
    double to_deg = 40.0;
    double speed_deg_s = 8.0;   ///< the paper's tilt rate (§6.1.2)
    double hold_pan_deg = 0.0;  ///< the other axis during a swipe (tilt during circular)
    double pause_s = 0.0;       ///< between sweeps in auto mode
    /// Sweep from→to, then to→from (no return leg): every other scan runs backwards, which
    /// also exposes a wrong PT latency. false: travel back to `from` between scans.
    bool bidirectional = false;
    SweepSegmenterConfig segmenter;
    /// Lost M8 data: when a scan is still evaluated (max_lost_fraction, max_hole_deg).
    LossPolicyConfig loss;
    /// Where `stop` (JSON, or the PLC's stop-and-park bit) sends the PT: pan, tilt in degrees.
    /// Unset: the sweep's start (scan.from_deg, with hold_deg on the other axis).
    bool has_park = false;
    double park_pan_deg = 0.0;
    double park_tilt_deg = 0.0;
};

struct WorldSection {
    double yaw_deg = 0.0;  ///< ψ_W
    PlatformSource platform_source = PlatformSource::kStatic;
    /// static: the position; json: until the first set_platform; modbus: z when the map has no
    /// platform_z (x and y come from the registers).
    Eigen::Vector3d platform_xyz_m = Eigen::Vector3d::Zero();
    /// modbus: staleness, motion-during-scan and speed bounds of the readings.
    PlatformTrackConfig platform_track;
};

/// Upper bounds of what the JSON server's history and queues may cost (the loader and the
/// server both enforce them): a cycle line is ~20 KiB, so the history holds at most ~40 MiB.
inline constexpr std::size_t kMaxHistoryCycles = 2000;
inline constexpr std::size_t kMaxClientQueueLines = 4096;

struct ServerSection {
    bool enabled = true;
    std::string bind = "127.0.0.1";  ///< loopback by default; expose deliberately (README)
    uint16_t port = 4242;
    int max_clients = 16;  ///< anonymous clients (no token presented)
    /// Slots only a client that has presented the control token can hold, so anonymous
    /// clients can never lock the PLC gateway out (json_server.hpp "Capacity").
    int max_control_clients = 2;
    std::size_t max_line_bytes = 64 * 1024;
    std::size_t client_queue_lines = 256;  ///< a subscriber further behind is dropped
    std::size_t history_cycles = 100;
    std::string control_token;         ///< empty: scan / set_platform need no token
    double max_requests_per_s = 50.0;  ///< per client
    /// A connection that has sent no complete request line by then is closed.
    double first_request_timeout_s = 10.0;
    /// A connection that has sent nothing (a blank line counts) and, subscribed, been sent no
    /// cycle for this long is closed.
    double idle_timeout_s = 300.0;
    /// TCP keepalive: probes after this much silence (then every third of it, 3 probes), so a
    /// peer that vanished without a FIN is noticed. 0: off.
    double tcp_keepalive_s = 30.0;
    /// Refused tokens are logged at most once per interval (with how many were held back).
    double auth_log_interval_s = 10.0;
};

/// The PLC side besides the JSON socket (docs/plc.md).
struct PlcSection {
    PlcModbusConfig modbus;
};

enum class LogSink : uint8_t { kStderr, kJournal };
inline constexpr auto kLogSinkNames = std::to_array<EnumName<LogSink>>(
    {{LogSink::kStderr, "stderr"}, {LogSink::kJournal, "journal"}});

struct LogSection {
    std::string level = "info";
    LogSink sink = LogSink::kStderr;
    double warn_interval_s = 10.0;  ///< the same warning at most once per interval
    /// Debug images (PM^x, PM^y, Hough, the cloud of G) for every cycle into debug_dir. The JSON
    /// command `debug_images` writes the last cycle's on request when debug_dir is set.
    bool debug_images = false;
    std::string debug_dir;  ///< empty: no debug images at all
};

/// The black-box recording inside the service (src/daemon/web/README.md).
struct RecordSection {
    web::RecordRingConfig ring;
};

struct DaemonConfig {
    std::string source;  ///< file name, for messages
    /// Every key the file sets ("lidar.port") with its line, for the page's resolved config
    /// (a key missing here kept its default).
    std::map<std::string, int> source_lines;
    LidarSection lidar;
    PtSection pt;
    ScanSection scan;
    PipelineConfig hatch;  ///< with the geofence section folded in
    /// What happens at a scan's end: hatch.track_cycles, hatch.acceptance, and the `result`
    /// section (when the answer is valid).
    EstimatorConfig estimator;
    WorldSection world;
    ServerSection server;
    PlcSection plc;
    /// The commissioning page, /metrics and the JSON views (off by default; loopback).
    web::HttpConfig http;
    web::ScanViewConfig http_view;  ///< what one live update of the page may carry
    RecordSection record;
    LogSection log;

    PtMount Mount() const;
    TransformWP PlatformTransform() const;
};

/// Parses and validates. @throw ConfigError naming the key and its line.
DaemonConfig ParseConfig(const std::string& yaml_text, const std::string& source_name);
/// @throw ConfigError also when the file cannot be read or `path` is a directory.
DaemonConfig LoadConfig(const std::string& path);

/// The resolved configuration as YAML (check-config prints it; the log records it).
std::string DescribeConfig(const DaemonConfig& config);

}  // namespace hatch::daemon
