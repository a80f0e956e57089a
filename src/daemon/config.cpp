#include "config.hpp"

#include "hatch/m8/net.hpp"
#include "hatch/pt/poller.hpp"
#include "yaml_reader.hpp"

#include <boost/asio/io_context.hpp>

#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <sstream>

namespace hatch::daemon {

namespace {

constexpr double kDegToRad = std::numbers::pi / 180.0;
// Upper bounds of what costs memory (every count that sizes a buffer or a table has one).
constexpr int kMaxSocketBufferBytes = 256 << 20;
constexpr double kMaxMemoryBudgetMib = 4096.0;  // the unit's MemoryMax is 512M

// Where the keys that set the grids' size are, for the memory-budget message.
struct GridKeys {
    std::string x, y, z, cell, budget;
};
// Where the poses the scan controller commands are ("scan.to_deg (line 12)").
struct ScanKeys {
    std::string from, to, park;
};

void ReadLidar(YamlSection s, LidarSection& c) {
    s.GetEnum("transport", c.transport, kLidarTransportNames);
    s.GetHost("host", c.tcp.host);
    s.Get("port", c.tcp.port);
    c.udp.port = c.tcp.port;
    s.Get("connect_timeout_ms", c.tcp.connect_timeout_ms);
    s.Get("silence_timeout_ms", c.tcp.silence_timeout_ms);
    s.Get("backoff_initial_ms", c.tcp.backoff_initial_ms);
    s.Get("backoff_max_ms", c.tcp.backoff_max_ms);
    s.GetBounded("receive_buffer_bytes", c.tcp.receive_buffer_bytes, 0, kMaxSocketBufferBytes);
    YamlSection udp = s.Child("udp");
    udp.GetAddress("bind", c.udp.bind_address);
    udp.Get("port", c.udp.port);
    udp.GetBounded("receive_buffer_bytes", c.udp.receive_buffer_bytes, 0, kMaxSocketBufferBytes);
    udp.Finish();
    m8::ReturnSelection sel = m8::ReturnSelection::kReturn0;
    s.GetEnum("returns", sel, m8::kReturnSelectionNames);
    c.decoder.return_selection = sel;
    c.points.return_selection = sel;
    s.Get("min_range_m", c.points.min_range_m);
    s.Get("max_range_m", c.points.max_range_m);
    std::array<double, m8::kLasers> deg{};
    for (std::size_t i = 0; i < deg.size(); ++i) {
        deg[i] = c.points.vertical_angles_rad[i] / kDegToRad;
    }
    s.Get("vertical_angles_deg", deg);  // the unit's own calibration, packet order
    for (std::size_t i = 0; i < deg.size(); ++i) {
        c.points.vertical_angles_rad[i] = deg[i] * kDegToRad;
    }
    YamlSection mount = s.Child("mount");
    mount.Get("xyz_m", c.mount_xyz_m);
    mount.Get("rpy_deg", c.mount_rpy_deg);
    mount.Get("sigma_deg", c.mount_sigma_deg);
    if (!(c.mount_sigma_deg >= 0.0 && c.mount_sigma_deg <= 5.0)) {
        mount.Invalid("sigma_deg", "must be in [0, 5] degrees");
    }
    mount.Finish();
    s.Finish();
}

void ReadSignal(YamlSection s, pt::Signal signal, pt::SignalSpec& spec) {
    spec.enabled = true;
    s.GetEnum("table", spec.table, pt::kTableNames);
    s.Get("address", spec.address);
    s.GetEnum("type", spec.type, pt::kValueTypeNames);
    s.GetEnum("word_order", spec.word_order, pt::kOrderNames);
    s.GetEnum("byte_order", spec.byte_order, pt::kOrderNames);
    s.Get("scale", spec.scale);
    s.Get("invert", spec.invert);
    if (pt::IsPlatformSignal(signal)) {
        // Metres: an offset in metres, no wrap, no limits (an unknown key if given).
        s.Get("offset_m", spec.offset);
    } else {
        s.Get("offset_deg", spec.offset);
        spec.wrap = s.Has("wrap_deg");
        s.GetRange("wrap_deg", spec.wrap_min_deg, spec.wrap_max_deg);
        spec.has_limits = s.Has("limits_deg");
        s.GetRange("limits_deg", spec.min_deg, spec.max_deg);
    }
    s.Get("bit", spec.bit);
    s.Get("active_high", spec.active_high);
    s.Finish();
}

void ReadPt(YamlSection s, PtSection& c) {
    s.GetEnum("link", c.poller.link, pt::kLinkKindNames);
    YamlSection tcp = s.Child("tcp");
    tcp.GetHost("host", c.poller.tcp.host);
    tcp.Get("port", c.poller.tcp.port);
    tcp.Finish();
    YamlSection rtu = s.Child("rtu");
    rtu.Get("device", c.poller.rtu.device);
    rtu.Get("baud", c.poller.rtu.baud);
    rtu.Get("parity", c.poller.rtu.parity);
    rtu.Get("data_bits", c.poller.rtu.data_bits);
    rtu.Get("stop_bits", c.poller.rtu.stop_bits);
    rtu.Get("rs485", c.poller.rtu.rs485);
    rtu.Finish();
    s.Get("unit_id", c.poller.unit_id);
    s.Get("poll_rate_hz", c.poller.poll_rate_hz);
    s.GetMillis("response_timeout_ms", c.poller.response_timeout_ns);
    s.Get("max_consecutive_timeouts", c.poller.max_consecutive_timeouts);
    s.GetMillis("reconnect_min_ms", c.poller.reconnect_min_ns);
    s.GetMillis("reconnect_max_ms", c.poller.reconnect_max_ns);
    s.GetMillis("stale_after_ms", c.poller.stale_after_ns);
    c.track.stale_after_ns = c.poller.stale_after_ns;
    s.Get("frozen_polls", c.poller.frozen_polls);
    s.GetMillis("latency_ms", c.track.latency_ns);
    s.Get("latency_sigma_ms", c.latency_sigma_ms);
    if (!(c.latency_sigma_ms >= 0.0 && c.latency_sigma_ms <= 1000.0)) {
        s.Invalid("latency_sigma_ms", "must be in [0, 1000] ms");
    }
    s.GetMillis("max_gap_ms", c.track.max_gap_ns);
    s.GetMillis("max_extrapolation_ms", c.track.max_extrapolation_ns);
    double pan_speed = c.track.pan_max_speed_rad_s / kDegToRad;
    double tilt_speed = c.track.tilt_max_speed_rad_s / kDegToRad;
    s.Get("pan_max_speed_deg_s", pan_speed);
    s.Get("tilt_max_speed_deg_s", tilt_speed);
    c.track.pan_max_speed_rad_s = pan_speed * kDegToRad;
    c.track.tilt_max_speed_rad_s = tilt_speed * kDegToRad;
    double tilt_lo = c.track.tilt_min_rad / kDegToRad, tilt_hi = c.track.tilt_max_rad / kDegToRad;
    s.GetRange("tilt_range_deg", tilt_lo, tilt_hi);
    c.track.tilt_min_rad = tilt_lo * kDegToRad;
    c.track.tilt_max_rad = tilt_hi * kDegToRad;
    s.Get("tilt_axis_offset_m", c.tilt_axis_offset_m);
    s.Get("position_tolerance_deg", c.commander.position_tolerance_deg);
    s.Get("travel_speed_deg_s", c.commander.travel_speed_deg_s);
    s.Get("use_in_position_bit", c.commander.use_in_position_bit);

    YamlSection regs = s.Child("registers");
    regs.Get("max_read_registers", c.registers.max_read_registers);
    regs.Get("max_gap_registers", c.registers.max_gap_registers);
    YamlSection sig = regs.Child("signals");
    if (regs.Has("signals")) {
        // A map given in the config replaces the default one as a whole.
        for (auto& spec : c.registers.signals) {
            spec = pt::SignalSpec{};
        }
        for (std::size_t i = 0; i < pt::kSignalCount; ++i) {
            const auto signal = static_cast<pt::Signal>(i);
            const std::string name(pt::SignalName(signal));
            YamlSection one = sig.Child(name.c_str());
            if (sig.Has(name.c_str())) {
                ReadSignal(std::move(one), signal, c.registers[signal]);
            }
        }
        sig.Finish();
    }
    regs.Finish();
    // The pan wrap of the track follows the map's pan signal.
    const pt::SignalSpec& pan = c.registers[pt::Signal::kPanPos];
    c.track.pan_wrap = pan.wrap;
    if (pan.wrap) {
        c.track.pan_wrap_min_rad = pan.wrap_min_deg * kDegToRad;
        c.track.pan_wrap_period_rad = (pan.wrap_max_deg - pan.wrap_min_deg) * kDegToRad;
    }
    s.Finish();
}

void ReadScan(YamlSection s, ScanSection& c, ScanKeys& where) {
    s.GetEnum("mode", c.mode, kScanModeNames);
    s.GetEnum("trigger", c.trigger, kScanTriggerNames);
    s.Get("from_deg", c.from_deg);
    s.Get("to_deg", c.to_deg);
    s.Get("speed_deg_s", c.speed_deg_s);
    s.Get("hold_deg", c.hold_pan_deg);
    s.Get("pause_s", c.pause_s);
    s.Get("bidirectional", c.bidirectional);
    s.Get("min_sweep_deg", c.segmenter.min_sweep_deg);
    s.Get("start_speed_deg_s", c.segmenter.start_speed_deg_s);
    s.Get("stop_speed_deg_s", c.segmenter.stop_speed_deg_s);
    s.Get("confirm_samples", c.segmenter.confirm_samples);
    s.Get("max_scan_s", c.segmenter.max_scan_s);
    s.Get("max_sample_gap_s", c.segmenter.max_sample_gap_s);
    s.Get("speed_tolerance", c.segmenter.speed_tolerance);
    s.Get("max_lost_fraction", c.loss.max_lost_fraction);
    s.Get("max_hole_deg", c.loss.max_hole_deg);
    c.has_park = s.Has("park_deg");
    std::array<double, 2> park{c.park_pan_deg, c.park_tilt_deg};
    s.Get("park_deg", park);
    c.park_pan_deg = park[0];
    c.park_tilt_deg = park[1];
    where.from = s.Where("from_deg");
    where.to = s.Where("to_deg");
    where.park = s.Where("park_deg");
    c.segmenter.axis = c.mode == ScanMode::kSwipe ? ScanAxis::kTilt : ScanAxis::kPan;
    // Only sweeps near the scan speed are scans; the return to the start is travel.
    c.segmenter.expected_speed_deg_s = c.speed_deg_s;
    if (!(c.speed_deg_s > 0.0)) {
        s.Invalid("speed_deg_s", "must be > 0");
    }
    if (c.from_deg == c.to_deg) {
        s.Invalid("to_deg", "must differ from from_deg");
    }
    s.Finish();
}

void ReadGeofence(YamlSection s, Geofence& g, GridKeys& where) {
    // The geofence is the one thing no default can know: where this site's hatches can be.
    for (const char* k : {"x_m", "y_m", "z_m"}) {
        if (!s.Has(k)) {
            s.Invalid(k, "required key missing ([min, max] in metres, P frame)");
        }
    }
    s.GetRange("x_m", g.x_min_m, g.x_max_m);
    s.GetRange("y_m", g.y_min_m, g.y_max_m);
    s.GetRange("z_m", g.z_min_m, g.z_max_m);
    where.x = s.Where("x_m");
    where.y = s.Where("y_m");
    where.z = s.Where("z_m");
    s.Finish();
}

void ReadAcceptance(YamlSection s, AcceptanceConfig& c) {
    s.Get("enabled", c.enabled);
    s.Get("min_expected_fraction", c.min_expected_fraction);
    s.Get("min_segment_m", c.min_segment_m);
    s.Get("min_confidence", c.min_confidence);
    s.Get("gate_sigmas", c.gate_sigmas);
    s.Get("gate_floor_m", c.gate_floor_m);
    double floor_deg = c.gate_floor_theta_rad / kDegToRad;
    s.Get("gate_floor_theta_deg", floor_deg);
    c.gate_floor_theta_rad = floor_deg * kDegToRad;
    s.Get("check_tops", c.check_tops);
    s.Get("top_tolerance_m", c.top_tolerance_m);
    s.Get("last_wall_fraction", c.last_wall_fraction);
    s.Finish();
}

void ReadResult(YamlSection s, ResultConfig& c) {
    s.Get("max_corner_sigma_m", c.max_corner_sigma_m);
    s.Get("max_carried_cycles", c.max_carried_cycles);
    s.Get("max_size_jump_m", c.max_size_jump_m);
    s.Get("allow_inferred", c.allow_inferred);
    s.Finish();
}

void ReadHatch(YamlSection s, PipelineConfig& c, EstimatorConfig& e, GridKeys& where) {
    s.Get("track_cycles", e.track_cycles);
    ReadAcceptance(s.Child("acceptance"), e.acceptance);
    s.Get("rectangle_fit", c.rectangle_fit);
    s.Get("wall_straightness_m", c.wall_straightness_m);
    s.Get("min_length_x_m", c.min_length_x_m);
    s.Get("min_width_y_m", c.min_width_y_m);
    s.Get("cell_size_m", c.cell_size_m);
    s.Get("blur_cells", c.blur_cells);
    s.Get("gap_cells", c.gap_cells);
    s.Get("wall_depth_m", c.wall_depth_m);
    s.Get("shallow_wall_depth_m", c.shallow_wall_depth_m);
    s.Get("hough_half_range_deg", c.hough_half_range_deg);
    s.Get("theta_step_rad", c.theta_step_rad);
    s.Get("min_edge_length_x_m", c.min_edge_length_x_m);
    s.Get("min_edge_length_y_m", c.min_edge_length_y_m);
    s.Get("max_edge_gap_m", c.max_edge_gap_m);
    s.Get("max_length_x_m", c.max_length_x_m);
    s.Get("max_width_y_m", c.max_width_y_m);
    s.Get("hough_min_fill", c.hough_min_fill);
    s.Get("nms_theta_bins", c.nms_theta_bins);
    s.Get("nms_rho_cells", c.nms_rho_cells);
    s.GetBounded("max_candidates", c.max_candidates, 1, 4096);
    s.Get("suppress_duplicate_lines", c.suppress_duplicate_lines);
    s.GetEnum("edge_method", c.edge_method, kEdgeMethodNames);
    s.Get("refine_band_cells", c.refine_band_cells);
    s.Get("safety_margin_m", c.safety_margin_m);
    s.Get("margin_sigma_factor", c.margin_sigma_factor);
    s.Get("track_window", c.track_window.enabled);
    s.Get("known_length_x_m", c.known_length_x_m);
    s.Get("known_width_y_m", c.known_width_y_m);
    s.Get("full_hatch_every_cycle", c.full_hatch_every_cycle);
    double budget_mib = static_cast<double>(c.memory_budget_bytes) / (1 << 20);
    s.Get("memory_budget_mib", budget_mib);
    if (!(budget_mib > 0.0 && budget_mib <= kMaxMemoryBudgetMib)) {
        s.Invalid("memory_budget_mib", "must be in (0, 4096]");
    }
    c.memory_budget_bytes = static_cast<std::size_t>(budget_mib * (1 << 20));
    where.cell = s.Where("cell_size_m");
    where.budget = s.Where("memory_budget_mib");
    s.Finish();
}

void ReadWorld(YamlSection s, WorldSection& c) {
    s.Get("yaw_deg", c.yaw_deg);
    YamlSection p = s.Child("platform");
    p.GetEnum("source", c.platform_source, kPlatformSourceNames);
    p.Get("xyz_m", c.platform_xyz_m);
    // The Modbus source's checks (pt.registers platform_x/y/z; platform_track.hpp).
    PlatformTrackConfig& t = c.platform_track;
    p.GetSeconds("max_age_s", t.max_age_ns);
    if (t.max_age_ns <= 0) {
        p.Invalid("max_age_s", "must be > 0");
    }
    p.Get("max_motion_m", t.max_motion_m);
    if (!(t.max_motion_m > 0.0 && t.max_motion_m < 1e3)) {
        p.Invalid("max_motion_m", "must be in (0, 1000)");
    }
    p.Get("max_speed_m_s", t.max_speed_m_s);
    if (!(t.max_speed_m_s > 0.0 && t.max_speed_m_s < 1e3)) {
        p.Invalid("max_speed_m_s", "must be in (0, 1000)");
    }
    p.Finish();
    s.Finish();
}

void ReadServer(YamlSection s, ServerSection& c) {
    s.Get("enabled", c.enabled);
    s.GetAddress("bind", c.bind);
    s.Get("port", c.port);
    s.GetBounded("max_clients", c.max_clients, 1, 1024);
    s.GetBounded("max_control_clients", c.max_control_clients, 1, 16);
    s.GetBounded("max_line_bytes", c.max_line_bytes, 256, std::size_t{16} << 20);
    s.GetBounded("client_queue_lines", c.client_queue_lines, 1, kMaxClientQueueLines);
    s.GetBounded("history_cycles", c.history_cycles, 1, kMaxHistoryCycles);
    s.Get("control_token", c.control_token);
    s.GetBounded("max_requests_per_s", c.max_requests_per_s, 0.1, 10000.0);
    s.GetBounded("first_request_timeout_s", c.first_request_timeout_s, 0.05, 3600.0);
    s.GetBounded("idle_timeout_s", c.idle_timeout_s, 0.05, 86400.0);
    s.GetBounded("tcp_keepalive_s", c.tcp_keepalive_s, 0.0, 7200.0);
    if (c.tcp_keepalive_s > 0.0 && c.tcp_keepalive_s < 1.0) {
        s.Invalid("tcp_keepalive_s", "0 (off) or at least 1 s (the kernel counts whole seconds)");
    }
    s.GetBounded("auth_log_interval_s", c.auth_log_interval_s, 0.0, 86400.0);
    if (c.control_token.find_first_of("\r\n") != std::string::npos) {
        s.Invalid("control_token", "must not contain a line break");
    }
    s.Finish();
}

void ReadPlc(YamlSection s, PlcSection& c) {
    YamlSection m = s.Child("modbus");
    PlcModbusConfig& p = c.modbus;
    m.Get("enabled", p.enabled);
    m.GetAddress("bind", p.bind);
    m.Get("port", p.port);
    m.Get("unit_id", p.unit_id);
    if (p.unit_id < 1 || p.unit_id > 255) {
        m.Invalid("unit_id", "must be in [1, 255]");
    }
    m.GetEnum("word_order", p.word_order, plc::kWordOrderNames);
    m.Get("allow_control", p.allow_control);
    m.GetBounded("max_clients", p.max_clients, 1, 64);
    m.GetBounded("idle_timeout_s", p.idle_timeout_s, 0.05, 86400.0);
    m.GetBounded("frame_timeout_s", p.frame_timeout_s, 0.05, 60.0);
    m.Finish();
    s.Finish();
}

// The page's folder when http.static_dir is not set: where the package installs it beside the
// binary (<prefix>/bin/hatchd → <prefix>/share/hatchd/web), so any install prefix works; else,
// for a daemon run from its build tree, the page in the source tree it was built from.
std::string DefaultStaticDir() {
    std::error_code ec;
    const std::filesystem::path exe = std::filesystem::read_symlink("/proc/self/exe", ec);
    if (!ec) {
        const std::filesystem::path installed =
            exe.parent_path().parent_path() / "share" / "hatchd" / "web";
        if (std::filesystem::is_regular_file(installed / "index.html", ec)) {
            return installed.string();
        }
    }
#ifdef HATCH_WEB_SOURCE_DIR
    if (std::filesystem::is_regular_file(std::filesystem::path(HATCH_WEB_SOURCE_DIR) / "index.html",
                                         ec)) {
        return HATCH_WEB_SOURCE_DIR;
    }
#endif
    return {};
}

void ReadHttp(YamlSection s,
              web::HttpConfig& c,
              web::ScanViewConfig& v,
              const std::string& server_token) {
    s.Get("enabled", c.enabled);
    s.GetAddress("bind", c.bind);
    s.Get("port", c.port);
    s.Get("static_dir", c.static_dir);
    s.Get("control_token", c.control_token);
    // One token for the site: the PLC gateway's unless the page is given its own (an empty
    // value, as the documented file has it, is no token of its own).
    if (c.enabled && c.control_token.empty() && !server_token.empty()) {
        if (server_token.size() < 8) {
            s.Invalid("control_token",
                      "not set, and server.control_token, which the page takes then, is shorter "
                      "than the page's 8 characters: set a longer token");
        }
        c.control_token = server_token;
    }
    if (c.control_token.find_first_of("\r\n") != std::string::npos) {
        s.Invalid("control_token", "must not contain a line break");
    }
    s.GetHostNames("allowed_host_names", c.allowed_host_names, 64);
    s.GetBounded("max_connections", c.max_connections, 1, 4096);
    s.GetBounded("max_event_clients", c.max_event_clients, 1, 4096);
    s.GetBounded("max_header_bytes", c.max_header_bytes, 512, std::size_t{1} << 20);
    s.GetBounded("max_body_bytes", c.max_body_bytes, 0, std::size_t{1} << 20);
    s.GetBounded("request_timeout_s", c.request_timeout_s, 0.001, 3600.0);
    s.GetBounded("write_timeout_s", c.write_timeout_s, 0.001, 3600.0);
    s.GetBounded("event_queue_bytes", c.event_queue_bytes, 4096, std::size_t{256} << 20);
    s.GetBounded("event_keepalive_s", c.event_keepalive_s, 0.001, 3600.0);
    s.GetBounded("max_static_bytes", c.max_static_bytes, 1, std::size_t{64} << 20);
    YamlSection view = s.Child("view");
    view.GetBounded("max_top_pixels", v.max_top_pixels, 100, std::size_t{4} << 20);
    view.GetBounded("max_side_pixels", v.max_side_pixels, 100, std::size_t{4} << 20);
    view.GetBounded("max_image_pixels", v.max_image_pixels, 100, std::size_t{16} << 20);
    view.GetBounded("max_bytes", v.max_bytes, 16384, std::size_t{16} << 20);
    view.Finish();
    if (c.static_dir.empty()) {
        c.static_dir = DefaultStaticDir();
    }
    if (c.enabled && c.static_dir.empty()) {
        s.Invalid(
            "static_dir",
            "not set, and the page is not installed beside hatchd (<prefix>/share/hatchd/web)");
    }
    s.Finish();
}

void ReadRecord(YamlSection s, RecordSection& c) {
    YamlSection r = s.Child("ring");
    web::RecordRingConfig& g = c.ring;
    r.Get("enabled", g.enabled);
    r.Get("dir", g.dir);
    // Upper bounds: a day of minutes, a TiB of disk.
    r.GetBounded("max_minutes", g.max_minutes, 0.01, 1440.0);
    r.GetBounded("max_mib", g.max_mib, 2.0, 1048576.0);
    r.GetBounded("segment_mib", g.segment_mib, 1.0, 1024.0);
    r.GetBounded("saved_max_mib", g.saved_max_mib, 0.0, 1048576.0);
    r.Get("save_on_not_found", g.save_on_not_found);
    r.Get("save_on_fault", g.save_on_fault);
    r.GetBounded("trigger_after_s", g.trigger_after_s, 0.0, 600.0);
    r.GetBounded("trigger_min_interval_s", g.trigger_min_interval_s, 0.0, 86400.0);
    if (g.enabled && g.dir.empty()) {
        r.Invalid("dir", "required when record.ring.enabled is true");
    }
    r.Finish();
    s.Finish();
}

void ReadLog(YamlSection s, LogSection& c) {
    s.GetEnum("level", c.level,
              {{"trace", std::string("trace")},
               {"debug", std::string("debug")},
               {"info", std::string("info")},
               {"warn", std::string("warn")},
               {"error", std::string("error")}});
    s.GetEnum("sink", c.sink, kLogSinkNames);
    s.Get("warn_interval_s", c.warn_interval_s);
    s.Get("debug_images", c.debug_images);
    s.Get("debug_dir", c.debug_dir);
    if (c.debug_images && c.debug_dir.empty()) {
        s.Invalid("debug_dir", "required when debug_images is true");
    }
    if (!(c.warn_interval_s >= 0.0)) {
        s.Invalid("warn_interval_s", "must be >= 0");
    }
    s.Finish();
}

// The grids' memory against hatch.memory_budget_mib, naming every key that sets it.
void CheckMemoryBudget(const DaemonConfig& c, const GridKeys& where) {
    const PipelineConfig& h = c.hatch;
    const Geofence& g = h.geofence;
    if (!(h.cell_size_m > 0.0)) {
        return;  // Validate names cell_size_m itself
    }
    const double cells = (g.x_max_m - g.x_min_m) / h.cell_size_m * (g.y_max_m - g.y_min_m) /
                         h.cell_size_m * (g.z_max_m - g.z_min_m) / h.cell_size_m;
    if (!(cells <= 4.0e9)) {
        return;  // Validate's own message: more cells than the grids can index
    }
    const std::size_t bytes = HatchPipeline::MemoryFor(h);
    if (bytes <= h.memory_budget_bytes) {
        return;
    }
    std::ostringstream os;
    os.precision(4);
    os << c.source << ": " << where.budget << ": the grids need "
       << static_cast<double>(bytes) / (1 << 20) << " MiB for the geofence ("
       << (where.x.empty() ? "geofence.x_m" : where.x) << ", "
       << (where.y.empty() ? "geofence.y_m" : where.y) << ", "
       << (where.z.empty() ? "geofence.z_m" : where.z) << ") at "
       << (where.cell.empty() ? "hatch.cell_size_m" : where.cell) << " = " << h.cell_size_m
       << " m, over the budget of " << static_cast<double>(h.memory_budget_bytes) / (1 << 20)
       << " MiB: raise hatch.memory_budget_mib, enlarge hatch.cell_size_m or shrink the geofence";
    throw ConfigError(os.str());
}

// The line of `path` ("hatch.acceptance.gate_sigmas") in the file, or -1 when it is not there
// (a default was refused).
int LineOf(const YAML::Node& node, const std::string& path) {
    // Recursion, not `n = n[key]`: assigning a YAML::Node writes into the node it refers to.
    const std::size_t dot = path.find('.');
    const std::string key = path.substr(0, dot);
    if (!node.IsMap() || !node[key].IsDefined()) {
        return -1;
    }
    const YAML::Node child = node[key];
    if (dot == std::string::npos) {
        return child.Mark().line >= 0 ? child.Mark().line + 1 : -1;
    }
    return LineOf(child, path.substr(dot + 1));
}

// A module's own message names its key ("hatch.cell_size_m: ..." or "lidar: ... min_range_m"):
// the key's line is added, so every config error says where to look.
std::string WithLine(const YAML::Node& root, const std::string& section, const std::string& what) {
    std::size_t end = 0;
    while (end < what.size() && (std::isalnum(static_cast<unsigned char>(what[end])) != 0 ||
                                 what[end] == '_' || what[end] == '.')) {
        ++end;
    }
    const std::string lead = what.substr(0, end);
    const std::string path = lead.rfind(section + ".", 0) == 0 ? lead : section + "." + lead;
    if (const int line = LineOf(root, path); line > 0 && lead != section) {
        return path + " (line " + std::to_string(line) + ")" + what.substr(end);
    }
    // Else the first key of the section the message names.
    const YAML::Node sec = root.IsMap() ? root[section] : YAML::Node();
    std::size_t best = std::string::npos;
    std::string best_key;
    int best_line = -1;
    if (sec.IsMap()) {
        for (const auto& kv : sec) {
            const std::string k = kv.first.Scalar();
            const std::size_t at = what.find(k);
            if (at != std::string::npos && at < best) {
                best = at;
                best_key = k;
                best_line = kv.first.Mark().line + 1;
            }
        }
    }
    const std::string head =
        lead == section || lead.rfind(section + ".", 0) == 0 ? "" : section + ": ";
    if (best_line > 0) {
        return head + what + " (" + section + "." + best_key + ", line " +
               std::to_string(best_line) + ")";
    }
    return head + what;
}

// Every key the file sets, with its line: mappings are walked, anything else is a value.
void CollectLines(const YAML::Node& node,
                  const std::string& path,
                  std::map<std::string, int>& out) {
    if (!node.IsMap()) {
        return;
    }
    for (const auto& kv : node) {
        if (!kv.first.IsScalar()) {
            continue;
        }
        const std::string key = path.empty() ? kv.first.Scalar() : path + "." + kv.first.Scalar();
        out[key] = kv.first.Mark().line + 1;
        CollectLines(kv.second, key, out);
    }
}

// Constructs what validates itself, so a bad value fails at start-up, not in the data path.
void Validate(const DaemonConfig& c, const YAML::Node& root, const ScanKeys& scan_keys) {
    auto wrap = [&](const char* section, auto&& fn) {
        try {
            fn();
        } catch (const ConfigError&) {
            throw;
        } catch (const std::exception& e) {
            throw ConfigError(c.source + ": " + WithLine(root, section, e.what()));
        }
    };
    wrap("hatch", [&] { c.hatch.Validate(); });
    wrap("scan", [&] { c.scan.segmenter.Validate(); });
    wrap("scan", [&] { c.scan.loss.Validate(); });
    wrap("hatch", [&] { c.estimator.acceptance.Validate(); });
    wrap("result", [&] { c.estimator.result.Validate(); });
    wrap("plc", [&] { c.plc.modbus.Validate(); });
    wrap("http", [&] { c.http.Validate(); });
    wrap("http", [&] { c.http_view.Validate(); });
    wrap("record", [&] { c.record.ring.Validate(); });
    wrap("lidar", [&] { m8::PacketDecoder d(c.lidar.decoder); });
    wrap("lidar", [&] { m8::PointProjector p(c.lidar.points); });
    wrap("lidar", [&] {
        boost::asio::io_context io;
        if (c.lidar.transport == LidarTransport::kTcp) {
            (void)m8::TcpClient::Create(io, c.lidar.tcp, [](auto, auto) {});
        } else {
            (void)m8::UdpReceiver::Create(io, c.lidar.udp, [](auto, auto) {});
        }
    });
    if (c.world.platform_source == PlatformSource::kModbus &&
        !(c.pt.registers[pt::Signal::kPlatformX].enabled &&
          c.pt.registers[pt::Signal::kPlatformY].enabled)) {
        throw ConfigError(c.source +
                          ": world.platform.source: 'modbus' reads the platform position with the "
                          "PT's polls, which needs platform_x and platform_y (platform_z "
                          "optional) in pt.registers.signals");
    }
    wrap("pt", [&] {
        pt::RegisterMap map(c.pt.registers);
        pt::AngleTrack track(c.pt.track);
        pt::Poller poller(map, c.pt.poller, [](const pt::PtSample&, const pt::PtReading&) {});
        const bool can_command =
            map.spec(pt::Signal::kPanTarget).enabled && map.spec(pt::Signal::kTiltTarget).enabled;
        if (c.scan.trigger == ScanTrigger::kAuto && !can_command) {
            throw ConfigError(c.source +
                              ": scan.trigger: 'auto' drives the PT, which needs pan_target and "
                              "tilt_target in pt.registers.signals");
        }
        if (can_command) {
            // The sweep's ends and the park pose, as the scan controller will command them:
            // a pose the PT's limits refuse is a config error now, not a refused sweep later.
            pt::Commander commander(map, c.pt.commander);
            const ScanSection& sc = c.scan;
            const auto pose = [&sc](double axis_deg) {
                return sc.mode == ScanMode::kSwipe ? pt::Pose{sc.hold_pan_deg, axis_deg}
                                                   : pt::Pose{axis_deg, sc.hold_pan_deg};
            };
            const auto check = [&](const pt::Pose& p, const std::string& key,
                                   const std::string& where) {
                const pt::CommandOutcome o =
                    commander.MoveTo(p, c.pt.commander.travel_speed_deg_s, 0);
                if (!o.accepted) {
                    throw ConfigError(c.source + ": " + (where.empty() ? key : where) +
                                      ": the PT's limits refuse it: " + o.reason);
                }
            };
            check(pose(sc.from_deg), "scan.from_deg", scan_keys.from);
            check(pose(sc.to_deg), "scan.to_deg", scan_keys.to);
            check(sc.has_park ? pt::Pose{sc.park_pan_deg, sc.park_tilt_deg} : pose(sc.from_deg),
                  "scan.park_deg", scan_keys.park);
        }
    });
}

}  // namespace

PtMount DaemonConfig::Mount() const {
    return PtMount::FromXyzRpy(lidar.mount_xyz_m, lidar.mount_rpy_deg, pt.tilt_axis_offset_m);
}

TransformWP DaemonConfig::PlatformTransform() const {
    TransformWP t;
    t.yaw_rad = world.yaw_deg * kDegToRad;
    t.t_WP_m = world.platform_xyz_m;
    return t;
}

DaemonConfig ParseConfig(const std::string& yaml_text, const std::string& source_name) {
    YAML::Node root;
    try {
        root = YAML::Load(yaml_text);
    } catch (const YAML::Exception& e) {
        throw ConfigError(source_name + ": not valid YAML: " + e.what());
    }
    RejectDuplicateKeys(root, source_name);
    DaemonConfig c;
    c.source = source_name;
    GridKeys grid;
    ScanKeys scan_keys;
    YamlSection top(root, "", source_name);
    ReadLidar(top.Child("lidar"), c.lidar);
    ReadPt(top.Child("pt"), c.pt);
    ReadScan(top.Child("scan"), c.scan, scan_keys);
    ReadGeofence(top.Child("geofence"), c.hatch.geofence, grid);
    ReadHatch(top.Child("hatch"), c.hatch, c.estimator, grid);
    ReadResult(top.Child("result"), c.estimator.result);
    ReadWorld(top.Child("world"), c.world);
    ReadServer(top.Child("server"), c.server);
    ReadPlc(top.Child("plc"), c.plc);
    ReadHttp(top.Child("http"), c.http, c.http_view, c.server.control_token);
    ReadRecord(top.Child("record"), c.record);
    ReadLog(top.Child("log"), c.log);
    top.Finish();
    CollectLines(root, "", c.source_lines);
    CheckMemoryBudget(c, grid);
    Validate(c, root, scan_keys);
    return c;
}

namespace {

YAML::Node Seq(std::initializer_list<double> v) {
    YAML::Node n(YAML::NodeType::Sequence);
    for (double d : v) {
        n.push_back(d);
    }
    n.SetStyle(YAML::EmitterStyle::Flow);
    return n;
}
YAML::Node Seq(const Eigen::Vector3d& v) {
    return Seq({v.x(), v.y(), v.z()});
}
double Ms(int64_t ns) {
    return static_cast<double>(ns) * 1e-6;
}

}  // namespace

std::string DescribeConfig(const DaemonConfig& c) {
    YAML::Node r;
    YAML::Node l = r["lidar"];
    l["transport"] = LidarTransportName(c.lidar.transport);
    l["host"] = c.lidar.tcp.host;
    l["port"] = c.lidar.tcp.port;
    l["connect_timeout_ms"] = c.lidar.tcp.connect_timeout_ms;
    l["silence_timeout_ms"] = c.lidar.tcp.silence_timeout_ms;
    l["backoff_initial_ms"] = c.lidar.tcp.backoff_initial_ms;
    l["backoff_max_ms"] = c.lidar.tcp.backoff_max_ms;
    l["receive_buffer_bytes"] = c.lidar.tcp.receive_buffer_bytes;
    l["udp"]["bind"] = c.lidar.udp.bind_address;
    l["udp"]["port"] = c.lidar.udp.port;
    l["udp"]["receive_buffer_bytes"] = c.lidar.udp.receive_buffer_bytes;
    l["returns"] = NameOf(m8::kReturnSelectionNames, c.lidar.points.return_selection);
    l["min_range_m"] = c.lidar.points.min_range_m;
    l["max_range_m"] = c.lidar.points.max_range_m;
    YAML::Node va(YAML::NodeType::Sequence);
    for (double v : c.lidar.points.vertical_angles_rad) {
        va.push_back(v / kDegToRad);
    }
    va.SetStyle(YAML::EmitterStyle::Flow);
    l["vertical_angles_deg"] = va;
    l["mount"]["xyz_m"] = Seq(c.lidar.mount_xyz_m);
    l["mount"]["rpy_deg"] = Seq(c.lidar.mount_rpy_deg);
    l["mount"]["sigma_deg"] = c.lidar.mount_sigma_deg;

    YAML::Node p = r["pt"];
    p["link"] = NameOf(pt::kLinkKindNames, c.pt.poller.link);
    p["tcp"]["host"] = c.pt.poller.tcp.host;
    p["tcp"]["port"] = c.pt.poller.tcp.port;
    p["rtu"]["device"] = c.pt.poller.rtu.device;
    p["rtu"]["baud"] = c.pt.poller.rtu.baud;
    p["rtu"]["parity"] = std::string(1, c.pt.poller.rtu.parity);
    p["rtu"]["data_bits"] = c.pt.poller.rtu.data_bits;
    p["rtu"]["stop_bits"] = c.pt.poller.rtu.stop_bits;
    p["rtu"]["rs485"] = c.pt.poller.rtu.rs485;
    p["unit_id"] = c.pt.poller.unit_id;
    p["poll_rate_hz"] = c.pt.poller.poll_rate_hz;
    p["response_timeout_ms"] = Ms(c.pt.poller.response_timeout_ns);
    p["max_consecutive_timeouts"] = c.pt.poller.max_consecutive_timeouts;
    p["reconnect_min_ms"] = Ms(c.pt.poller.reconnect_min_ns);
    p["reconnect_max_ms"] = Ms(c.pt.poller.reconnect_max_ns);
    p["stale_after_ms"] = Ms(c.pt.poller.stale_after_ns);
    p["frozen_polls"] = c.pt.poller.frozen_polls;
    p["latency_ms"] = Ms(c.pt.track.latency_ns);
    p["latency_sigma_ms"] = c.pt.latency_sigma_ms;
    p["max_gap_ms"] = Ms(c.pt.track.max_gap_ns);
    p["max_extrapolation_ms"] = Ms(c.pt.track.max_extrapolation_ns);
    p["pan_max_speed_deg_s"] = c.pt.track.pan_max_speed_rad_s / kDegToRad;
    p["tilt_max_speed_deg_s"] = c.pt.track.tilt_max_speed_rad_s / kDegToRad;
    p["tilt_range_deg"] =
        Seq({c.pt.track.tilt_min_rad / kDegToRad, c.pt.track.tilt_max_rad / kDegToRad});
    p["tilt_axis_offset_m"] = Seq(c.pt.tilt_axis_offset_m);
    p["position_tolerance_deg"] = c.pt.commander.position_tolerance_deg;
    p["travel_speed_deg_s"] = c.pt.commander.travel_speed_deg_s;
    p["use_in_position_bit"] = c.pt.commander.use_in_position_bit;
    p["registers"]["max_read_registers"] = c.pt.registers.max_read_registers;
    p["registers"]["max_gap_registers"] = c.pt.registers.max_gap_registers;
    for (std::size_t i = 0; i < pt::kSignalCount; ++i) {
        const auto sig = static_cast<pt::Signal>(i);
        const pt::SignalSpec& sp = c.pt.registers[sig];
        if (!sp.enabled) {
            continue;
        }
        YAML::Node n = p["registers"]["signals"][std::string(pt::SignalName(sig))];
        n["table"] = NameOf(pt::kTableNames, sp.table);
        n["address"] = sp.address;
        if (pt::IsBitSignal(sig)) {
            n["bit"] = sp.bit;
            n["active_high"] = sp.active_high;
        }
        n["type"] = NameOf(pt::kValueTypeNames, sp.type);
        n["word_order"] = NameOf(pt::kOrderNames, sp.word_order);
        n["byte_order"] = NameOf(pt::kOrderNames, sp.byte_order);
        n["scale"] = sp.scale;
        n[pt::IsPlatformSignal(sig) ? "offset_m" : "offset_deg"] = sp.offset;
        n["invert"] = sp.invert;
        if (sp.wrap) {
            n["wrap_deg"] = Seq({sp.wrap_min_deg, sp.wrap_max_deg});
        }
        if (sp.has_limits) {
            n["limits_deg"] = Seq({sp.min_deg, sp.max_deg});
        }
    }

    YAML::Node s = r["scan"];
    s["mode"] = NameOf(kScanModeNames, c.scan.mode);
    s["trigger"] = NameOf(kScanTriggerNames, c.scan.trigger);
    s["from_deg"] = c.scan.from_deg;
    s["to_deg"] = c.scan.to_deg;
    s["speed_deg_s"] = c.scan.speed_deg_s;
    s["hold_deg"] = c.scan.hold_pan_deg;
    s["pause_s"] = c.scan.pause_s;
    s["bidirectional"] = c.scan.bidirectional;
    s["min_sweep_deg"] = c.scan.segmenter.min_sweep_deg;
    s["start_speed_deg_s"] = c.scan.segmenter.start_speed_deg_s;
    s["stop_speed_deg_s"] = c.scan.segmenter.stop_speed_deg_s;
    s["confirm_samples"] = c.scan.segmenter.confirm_samples;
    s["max_scan_s"] = c.scan.segmenter.max_scan_s;
    s["max_sample_gap_s"] = c.scan.segmenter.max_sample_gap_s;
    s["speed_tolerance"] = c.scan.segmenter.speed_tolerance;
    s["max_lost_fraction"] = c.scan.loss.max_lost_fraction;
    s["max_hole_deg"] = c.scan.loss.max_hole_deg;
    // Unset, the park pose is the sweep's start: printed as resolved, so it loads back the same.
    const bool swipe = c.scan.mode == ScanMode::kSwipe;
    s["park_deg"] = c.scan.has_park ? Seq({c.scan.park_pan_deg, c.scan.park_tilt_deg})
                                    : Seq({swipe ? c.scan.hold_pan_deg : c.scan.from_deg,
                                           swipe ? c.scan.from_deg : c.scan.hold_pan_deg});

    const Geofence& g = c.hatch.geofence;
    r["geofence"]["x_m"] = Seq({g.x_min_m, g.x_max_m});
    r["geofence"]["y_m"] = Seq({g.y_min_m, g.y_max_m});
    r["geofence"]["z_m"] = Seq({g.z_min_m, g.z_max_m});

    YAML::Node h = r["hatch"];
    const PipelineConfig& hc = c.hatch;
    h["cell_size_m"] = hc.cell_size_m;
    h["blur_cells"] = hc.blur_cells;
    h["gap_cells"] = hc.gap_cells;
    h["wall_depth_m"] = hc.wall_depth_m;
    h["shallow_wall_depth_m"] = hc.shallow_wall_depth_m;
    h["hough_half_range_deg"] = hc.hough_half_range_deg;
    h["theta_step_rad"] = hc.theta_step_rad;
    h["min_edge_length_x_m"] = hc.min_edge_length_x_m;
    h["min_edge_length_y_m"] = hc.min_edge_length_y_m;
    h["max_edge_gap_m"] = hc.max_edge_gap_m;
    h["max_length_x_m"] = hc.max_length_x_m;
    h["max_width_y_m"] = hc.max_width_y_m;
    h["min_length_x_m"] = hc.min_length_x_m;
    h["min_width_y_m"] = hc.min_width_y_m;
    h["hough_min_fill"] = hc.hough_min_fill;
    h["nms_theta_bins"] = hc.nms_theta_bins;
    h["nms_rho_cells"] = hc.nms_rho_cells;
    h["max_candidates"] = hc.max_candidates;
    h["suppress_duplicate_lines"] = hc.suppress_duplicate_lines;
    h["edge_method"] = EdgeMethodName(hc.edge_method);
    h["refine_band_cells"] = hc.refine_band_cells;
    h["safety_margin_m"] = hc.safety_margin_m;
    h["margin_sigma_factor"] = hc.margin_sigma_factor;
    h["track_window"] = hc.track_window.enabled;
    h["known_length_x_m"] = hc.known_length_x_m;
    h["known_width_y_m"] = hc.known_width_y_m;
    h["full_hatch_every_cycle"] = hc.full_hatch_every_cycle;
    h["rectangle_fit"] = hc.rectangle_fit;
    h["wall_straightness_m"] = hc.wall_straightness_m;
    const EstimatorConfig& ec = c.estimator;
    h["track_cycles"] = ec.track_cycles;
    YAML::Node ha = h["acceptance"];
    ha["enabled"] = ec.acceptance.enabled;
    ha["min_expected_fraction"] = ec.acceptance.min_expected_fraction;
    ha["min_segment_m"] = ec.acceptance.min_segment_m;
    ha["min_confidence"] = ec.acceptance.min_confidence;
    ha["gate_sigmas"] = ec.acceptance.gate_sigmas;
    ha["gate_floor_m"] = ec.acceptance.gate_floor_m;
    ha["gate_floor_theta_deg"] = ec.acceptance.gate_floor_theta_rad / kDegToRad;
    ha["check_tops"] = ec.acceptance.check_tops;
    ha["top_tolerance_m"] = ec.acceptance.top_tolerance_m;
    ha["last_wall_fraction"] = ec.acceptance.last_wall_fraction;
    YAML::Node rs = r["result"];
    rs["max_corner_sigma_m"] = ec.result.max_corner_sigma_m;
    rs["max_carried_cycles"] = ec.result.max_carried_cycles;
    rs["max_size_jump_m"] = ec.result.max_size_jump_m;
    rs["allow_inferred"] = ec.result.allow_inferred;
    h["memory_budget_mib"] = static_cast<double>(hc.memory_budget_bytes) / (1 << 20);

    r["world"]["yaw_deg"] = c.world.yaw_deg;
    r["world"]["platform"]["source"] = PlatformSourceName(c.world.platform_source);
    r["world"]["platform"]["xyz_m"] = Seq(c.world.platform_xyz_m);
    r["world"]["platform"]["max_age_s"] =
        static_cast<double>(c.world.platform_track.max_age_ns) * 1e-9;
    r["world"]["platform"]["max_motion_m"] = c.world.platform_track.max_motion_m;
    r["world"]["platform"]["max_speed_m_s"] = c.world.platform_track.max_speed_m_s;

    YAML::Node sv = r["server"];
    sv["enabled"] = c.server.enabled;
    sv["bind"] = c.server.bind;
    sv["port"] = c.server.port;
    sv["max_clients"] = c.server.max_clients;
    sv["max_line_bytes"] = c.server.max_line_bytes;
    sv["client_queue_lines"] = c.server.client_queue_lines;
    sv["history_cycles"] = c.server.history_cycles;
    sv["control_token"] = c.server.control_token.empty() ? "" : "(set)";
    sv["max_requests_per_s"] = c.server.max_requests_per_s;
    sv["max_control_clients"] = c.server.max_control_clients;
    sv["first_request_timeout_s"] = c.server.first_request_timeout_s;
    sv["idle_timeout_s"] = c.server.idle_timeout_s;
    sv["tcp_keepalive_s"] = c.server.tcp_keepalive_s;
    sv["auth_log_interval_s"] = c.server.auth_log_interval_s;

    YAML::Node mb = r["plc"]["modbus"];
    const PlcModbusConfig& pm = c.plc.modbus;
    mb["enabled"] = pm.enabled;
    mb["bind"] = pm.bind;
    mb["port"] = pm.port;
    mb["unit_id"] = pm.unit_id;
    mb["word_order"] = NameOf(plc::kWordOrderNames, pm.word_order);
    mb["allow_control"] = pm.allow_control;
    mb["max_clients"] = pm.max_clients;
    mb["idle_timeout_s"] = pm.idle_timeout_s;
    mb["frame_timeout_s"] = pm.frame_timeout_s;

    YAML::Node hp = r["http"];
    hp["enabled"] = c.http.enabled;
    hp["bind"] = c.http.bind;
    hp["port"] = c.http.port;
    hp["static_dir"] = c.http.static_dir;
    hp["control_token"] = c.http.control_token.empty() ? "" : "(set)";
    YAML::Node hosts(YAML::NodeType::Sequence);
    for (const std::string& name : c.http.allowed_host_names) {
        hosts.push_back(name);
    }
    hosts.SetStyle(YAML::EmitterStyle::Flow);
    hp["allowed_host_names"] = hosts;
    hp["max_connections"] = c.http.max_connections;
    hp["max_event_clients"] = c.http.max_event_clients;
    hp["max_header_bytes"] = c.http.max_header_bytes;
    hp["max_body_bytes"] = c.http.max_body_bytes;
    hp["request_timeout_s"] = c.http.request_timeout_s;
    hp["write_timeout_s"] = c.http.write_timeout_s;
    hp["event_queue_bytes"] = c.http.event_queue_bytes;
    hp["event_keepalive_s"] = c.http.event_keepalive_s;
    hp["max_static_bytes"] = c.http.max_static_bytes;
    hp["view"]["max_top_pixels"] = c.http_view.max_top_pixels;
    hp["view"]["max_side_pixels"] = c.http_view.max_side_pixels;
    hp["view"]["max_image_pixels"] = c.http_view.max_image_pixels;
    hp["view"]["max_bytes"] = c.http_view.max_bytes;

    YAML::Node rg = r["record"]["ring"];
    const web::RecordRingConfig& ring = c.record.ring;
    rg["enabled"] = ring.enabled;
    rg["dir"] = ring.dir;
    rg["max_minutes"] = ring.max_minutes;
    rg["max_mib"] = ring.max_mib;
    rg["segment_mib"] = ring.segment_mib;
    rg["saved_max_mib"] = ring.saved_max_mib;
    rg["save_on_not_found"] = ring.save_on_not_found;
    rg["save_on_fault"] = ring.save_on_fault;
    rg["trigger_after_s"] = ring.trigger_after_s;
    rg["trigger_min_interval_s"] = ring.trigger_min_interval_s;

    r["log"]["level"] = c.log.level;
    r["log"]["sink"] = NameOf(kLogSinkNames, c.log.sink);
    r["log"]["warn_interval_s"] = c.log.warn_interval_s;
    r["log"]["debug_images"] = c.log.debug_images;
    r["log"]["debug_dir"] = c.log.debug_dir;

    YAML::Emitter out;
    out << r;
    std::ostringstream os;
    os.precision(4);
    os << out.c_str() << "\n# the pipeline needs "
       << static_cast<double>(HatchPipeline::MemoryFor(hc)) / (1 << 20)
       << " MiB for this geofence and cell size\n";
    return os.str();
}

DaemonConfig LoadConfig(const std::string& path) {
    std::error_code ec;
    if (std::filesystem::is_directory(path, ec)) {
        // An ifstream opens a directory and then reads nothing: say what is wrong instead of
        // reporting the empty text's missing geofence.
        throw ConfigError(path + ": is a directory; --config takes the YAML file itself (e.g. " +
                          (std::filesystem::path(path) / "hatchd.yaml").string() + ")");
    }
    std::ifstream in(path);
    if (!in) {
        throw ConfigError(path + ": cannot open the config file: " + std::strerror(errno));
    }
    std::stringstream ss;
    ss << in.rdbuf();
    if (in.bad()) {
        throw ConfigError(path + ": cannot read the config file");
    }
    return ParseConfig(ss.str(), path);
}

}  // namespace hatch::daemon
