#include "hatch/sim/capture_sink.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>

namespace hatch::sim {

namespace {
// The flows' addresses only label them inside the capture file; nothing is ever sent.
const capture::Endpoint kHostM8{capture::Ipv4(127, 0, 0, 1), 40001, {}};
const capture::Endpoint kSensor{capture::Ipv4(127, 0, 0, 2), 4141, {}};
const capture::Endpoint kHostPt{capture::Ipv4(127, 0, 0, 1), 40002, {}};
const capture::Endpoint kPtServer{capture::Ipv4(127, 0, 0, 3), 502, {}};

capture::CaptureWriterConfig WriterConfig(const CaptureSinkConfig& c) {
    capture::CaptureWriterConfig w;
    w.format = c.pcapng ? capture::FileFormat::kPcapng : capture::FileFormat::kPcapNano;
    return w;
}
}  // namespace

CaptureSink::CaptureSink(const Scene& scene,
                         const std::filesystem::path& path,
                         const CaptureSinkConfig& config)
    : scene_(scene),
      config_(config),
      writer_(capture::CaptureFileWriter::Create(path.string(), WriterConfig(config))),
      map_(pt::DefaultRegisterMapConfig()) {
    capture::TcpWriterConfig tc;
    tc.mss = config_.mss;
    m8_tcp_ = std::make_unique<capture::TcpStreamWriter>(writer_, kHostM8, kSensor,
                                                         capture::LinkFraming{}, tc);
    capture::TcpWriterConfig pc;
    pc.client_isn = 7000;
    pc.server_isn = 9000;
    pt_tcp_ = std::make_unique<capture::TcpStreamWriter>(writer_, kHostPt, kPtServer,
                                                         capture::LinkFraming{}, pc);
    modbus_ = std::make_unique<capture::ModbusTcpWriter>(*pt_tcp_);
    spec_.type = static_cast<uint8_t>(scene.sensor.packet_type);
    spec_.body_version = static_cast<uint16_t>(scene.sensor.body_version);
    spec_.return_id = static_cast<uint8_t>(scene.sensor.return_id);
}

CaptureSink::~CaptureSink() = default;

void CaptureSink::OnFiring(const SimFiring& f) {
    if (!opened_) {
        // The connections open just before the first data, as when hatchd connects.
        const int64_t t = f.host_time_ns - 2'000'000;
        if (!config_.m8_udp) {
            m8_tcp_->Open(t);
        }
        pt_tcp_->Open(t);
        opened_ = true;
    }
    // §2.2: 10 µm from body version 5 (and always for type 0x04), 10 mm below.
    const bool fine = spec_.type != m8::kTypeM8Full || spec_.body_version >= 5;
    const double unit = fine ? 1e-5 : 1e-2;
    m8::FiringSpec& fs = spec_.firings[in_packet_];
    fs.position = f.position;
    for (std::size_t r = 0; r < m8::kReturns; ++r) {
        for (std::size_t l = 0; l < m8::kLasers; ++l) {
            const double d = static_cast<double>(f.distance_m[r][l]);
            fs.distance_raw[r][l] = d > 0.0 ? static_cast<uint32_t>(std::lround(d / unit)) : 0U;
            fs.intensity[r][l] = f.intensity[r][l];
        }
    }
    if (++in_packet_ < m8::kFiringsPerPacket) {
        return;
    }
    in_packet_ = 0;
    // §5: the packet stamp is its last firing's time, identical in header and body.
    const int64_t s = f.sensor_stamp_ns;
    spec_.stamp_seconds = static_cast<uint32_t>(s / 1'000'000'000);
    spec_.stamp_nanoseconds = static_cast<uint32_t>(s % 1'000'000'000);
    std::array<uint8_t, m8::kMaxPacketBytes> buf{};
    const std::size_t n = m8::EncodePacket(spec_, buf);
    const std::span<const uint8_t> bytes(buf.data(), n);
    const int64_t t = f.host_time_ns + config_.m8_delay_ns;
    if (config_.m8_udp) {
        capture::WriteUdp(writer_, t, kSensor, kHostM8, bytes, ip_id_++, config_.mtu);
    } else {
        m8_tcp_->Send(t, bytes);
    }
    ++packets_;
    m8_bytes_ += n;
}

void CaptureSink::OnPtSample(const PtSample& s) {
    if (!opened_) {
        return;  // the connections open with the first firing
    }
    std::vector<uint16_t> regs(5, 0);
    std::array<uint16_t, 2> w{};
    map_.EncodeValue(pt::Signal::kPanPos, s.pan_deg, w);
    regs[0] = w[0];
    regs[1] = w[1];
    map_.EncodeValue(pt::Signal::kTiltPos, s.tilt_deg, w);
    regs[2] = w[0];
    regs[3] = w[1];
    const bool moving = have_last_ && (std::abs(s.tilt_deg - last_tilt_deg_) > 1e-6 ||
                                       std::abs(s.pan_deg - last_pan_deg_) > 1e-6);
    regs[4] = static_cast<uint16_t>(moving ? 0x1 : 0x2);  // bit 0 moving, bit 1 in position
    last_tilt_deg_ = s.tilt_deg;
    last_pan_deg_ = s.pan_deg;
    have_last_ = true;
    const int64_t half = config_.modbus_rtt_ns / 2;
    modbus_->Read(s.host_time_ns - half, s.host_time_ns + half, config_.pt_unit_id, 3, 0, regs);
    ++samples_;
}

void CaptureSink::Finish(int64_t end_ns) {
    if (opened_) {
        if (!config_.m8_udp) {
            m8_tcp_->Close(end_ns);
        }
        pt_tcp_->Close(end_ns);
    }
    writer_.Flush();
}

std::string HatchdConfigYaml(const Scene& s, bool m8_udp) {
    HatchdYamlOptions options;
    options.m8_udp = m8_udp;
    return HatchdConfigYaml(s, options);
}

std::string HatchdConfigYaml(const Scene& s, const HatchdYamlOptions& opt) {
    // A geofence around every position the hatch can take, with room for motion and yaw; the
    // depth range from a little above the coaming top to the deepest wall point that matters.
    const HatchConfig& h = s.hatch;
    const MotionConfig& mo = s.cycles.motion;
    const double travel =
        std::abs(mo.step_xy_m.x()) + std::abs(mo.step_xy_m.y()) +
        (std::abs(mo.drift_xy_m_per_cycle.x()) + std::abs(mo.drift_xy_m_per_cycle.y())) *
            s.cycles.count;
    const double margin = 2.0 + travel + h.wall_thickness_m;
    const double hx = h.length_m / 2 + margin, hy = h.width_m / 2 + margin;
    const double z0 = std::min(h.depth_m, s.surround.depth_m) - 1.5;
    const double z1 = std::min(h.depth_m + 14.0, z0 + 16.0);
    std::ostringstream o;
    o.precision(10);
    o << "# hatchd config for scene '" << s.name << "', written by hatch-sim.\n"
      << "lidar:\n"
      << "  transport: " << (opt.m8_udp ? "udp" : "tcp") << "\n"
      << "  host: " << opt.lidar_host << "\n  port: " << opt.lidar_port << "\n";
    if (opt.m8_udp && !opt.udp_bind.empty()) {
        o << "  udp: {bind: " << opt.udp_bind << ", port: " << opt.lidar_port << "}\n";
    }
    o << "  returns: \""
      << (s.sensor.packet_type == 0x04 ? std::to_string(s.sensor.return_id) : "0") << "\"\n"
      << "  mount:\n    xyz_m: [" << s.pt.mount_xyz_m.x() << ", " << s.pt.mount_xyz_m.y() << ", "
      << s.pt.mount_xyz_m.z() << "]\n    rpy_deg: [" << s.pt.mount_rpy_deg.x() << ", "
      << s.pt.mount_rpy_deg.y() << ", " << s.pt.mount_rpy_deg.z() << "]\n"
      << "pt:\n";
    if (opt.pt_rtu) {
        // A pty has no wire: the live PT simulator emulates the wire time of each exchange in
        // its reply delay, so the poller's stale-reply check (rtu_min_rtt_fraction) holds.
        o << "  link: rtu\n  rtu: {device: " << opt.rtu_device << ", baud: " << opt.rtu_baud
          << ", parity: N, data_bits: 8, stop_bits: 1, rs485: false}\n";
    } else {
        o << "  link: tcp\n  tcp: {host: " << opt.pt_host << ", port: " << opt.pt_port << "}\n";
    }
    o << "  unit_id: 1\n"
      << "  poll_rate_hz: " << s.pt.poll_rate_hz << "\n"
      << "  latency_ms: " << (opt.pt_latency_ms >= 0.0 ? opt.pt_latency_ms : s.pt.latency_s * 1e3)
      << "\n";
    if (opt.live_scan) {
        o << "  travel_speed_deg_s: " << std::min(30.0, s.pt.return_speed_deg_s) << "\n";
    }
    o << "  tilt_axis_offset_m: [" << s.pt.tilt_axis_offset_m.x() << ", "
      << s.pt.tilt_axis_offset_m.y() << ", " << s.pt.tilt_axis_offset_m.z() << "]\n"
      << "scan:\n  mode: " << (s.pt.pattern == ScanPattern::kSwipe ? "swipe" : "circular") << "\n"
      << "  trigger: auto\n"
      << "  from_deg: " << s.pt.sweep_from_deg << "\n  to_deg: " << s.pt.sweep_to_deg << "\n"
      << "  speed_deg_s: " << s.pt.speed_deg_s << "\n"
      << "  min_sweep_deg: "
      << std::max(5.0, 0.5 * std::abs(s.pt.sweep_to_deg - s.pt.sweep_from_deg)) << "\n";
    if (opt.live_scan) {
        const double pause_s = s.cycles.period_s - SweepDurationS(s.pt) - ReturnDurationS(s.pt);
        o << "  hold_deg: " << s.pt.fixed_deg << "\n"
          << "  pause_s: " << std::max(0.0, pause_s) << "\n";
        if (s.pt.bidirectional) {
            o << "  bidirectional: true\n";  // every other sweep runs back, no return leg
        }
    }
    o << "geofence:\n"
      << "  x_m: [" << h.centre_xy_m.x() - hx << ", " << h.centre_xy_m.x() + hx << "]\n"
      << "  y_m: [" << h.centre_xy_m.y() - hy << ", " << h.centre_xy_m.y() + hy << "]\n"
      << "  z_m: [" << z0 << ", " << z1 << "]\n"
      << "hatch:\n"
      // The paper's 5 m where the hatch allows it; shorter for a rail car's 2.9 m ends.
      << "  min_edge_length_x_m: " << std::min(5.0, 0.6 * h.length_m) << "\n"
      << "  min_edge_length_y_m: " << std::min(5.0, 0.6 * h.width_m) << "\n"
      << "  max_length_x_m: " << h.length_m + 2.0 << "\n"
      << "  max_width_y_m: " << h.width_m + 2.0 << "\n";
    return o.str();
}

}  // namespace hatch::sim
