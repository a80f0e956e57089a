#include "hatch/sim/capture_sink.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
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
      map_(pt::DefaultRegisterMapConfig()),
      loss_rng_(DeriveSeed(scene.seed, 1)),
      delay_rng_(DeriveSeed(scene.seed, 2)) {
    capture::TcpWriterConfig tc;
    tc.mss = config_.mss;
    m8_tcp_ = std::make_unique<capture::TcpStreamWriter>(writer_, kHostM8, kSensor,
                                                         capture::LinkFraming{}, tc);
    const double p_segment = scene.capture.tcp_segment_loss_probability;
    if (p_segment > 0.0) {
        m8_tcp_->SetServerSegmentLoss(
            [this, p_segment](uint32_t, std::size_t) { return loss_rng_.Uniform() < p_segment; });
    }
    capture::TcpWriterConfig pc;
    pc.client_isn = 7000;
    pc.server_isn = 9000;
    pt_tcp_ = std::make_unique<capture::TcpStreamWriter>(writer_, kHostPt, kPtServer,
                                                         capture::LinkFraming{}, pc);
    modbus_ = std::make_unique<capture::ModbusTcpWriter>(*pt_tcp_);
    spec_.type = static_cast<uint8_t>(scene.sensor.packet_type);
    spec_.body_version = static_cast<uint16_t>(scene.sensor.body_version);
    spec_.return_id = static_cast<uint8_t>(scene.sensor.return_id);
    hold_ns_ = std::llround(scene.pt.reply_delay_ms.y() * 1e6);
}

CaptureSink::~CaptureSink() = default;

CaptureLossStats CaptureSink::loss() const {
    CaptureLossStats s = loss_;
    s.tcp_segments_lost = m8_tcp_->server_segments_lost();
    return s;
}

void CaptureSink::Queue(Pending p) {
    p.order = next_order_++;
    pending_.push(std::move(p));
}

void CaptureSink::WriteUntil(int64_t before_ns) {
    while (!pending_.empty() && pending_.top().time_ns < before_ns) {
        Write(pending_.top());
        pending_.pop();
    }
}

void CaptureSink::Write(const Pending& p) {
    last_written_ns_ = std::max(last_written_ns_, p.time_ns);
    switch (p.kind) {
        case Pending::Kind::kM8:
            if (config_.m8_udp) {
                WriteM8Udp(p.time_ns, p.m8);
            } else {
                m8_tcp_->Send(p.time_ns, p.m8);
                loss_.tcp_segments += (p.m8.size() + config_.mss - 1) / config_.mss;
            }
            break;
        case Pending::Kind::kRequest:
            last_tid_ = modbus_->ReadRequest(p.time_ns, config_.pt_unit_id, 3, 0,
                                             static_cast<uint16_t>(p.regs.size()));
            break;
        case Pending::Kind::kResponse:
            modbus_->ReadResponse(p.time_ns, last_tid_, config_.pt_unit_id, 3, p.regs);
            break;
    }
}

void CaptureSink::WriteM8Udp(int64_t time_ns, const std::vector<uint8_t>& packet) {
    const uint16_t id = ip_id_++;  // the sensor used the id whether or not the capture has it
    ++loss_.udp_datagrams;
    const CaptureLossConfig& c = scene_.capture;
    if (c.udp_datagram_loss_probability > 0.0 &&
        loss_rng_.Uniform() < c.udp_datagram_loss_probability) {
        ++loss_.udp_datagrams_lost;
        return;
    }
    const auto ips = capture::BuildUdpIpv4(kSensor, kHostM8, packet, id, config_.mtu);
    bool whole = true;
    for (const std::vector<uint8_t>& ip : ips) {
        if (ips.size() > 1) {
            ++loss_.ip_fragments;
            if (c.ip_fragment_loss_probability > 0.0 &&
                loss_rng_.Uniform() < c.ip_fragment_loss_probability) {
                ++loss_.ip_fragments_lost;
                whole = false;
                continue;
            }
        }
        writer_.WriteFrame(
            time_ns, capture::BuildFrame(capture::LinkFraming{}, kSensor.mac, kHostM8.mac, ip));
    }
    loss_.datagrams_lost_by_fragment += whole ? 0U : 1U;
}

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
    WriteUntil(f.host_time_ns - hold_ns_);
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
    Pending p;
    p.kind = Pending::Kind::kM8;
    p.time_ns = f.host_time_ns + config_.m8_delay_ns;
    p.m8.assign(buf.begin(), buf.begin() + static_cast<std::ptrdiff_t>(n));
    Queue(std::move(p));
    ++packets_;
    m8_bytes_ += n;
}

void CaptureSink::OnPtSample(const PtSample& s) {
    if (!opened_) {
        return;  // the connections open with the first firing
    }
    WriteUntil(s.host_time_ns - hold_ns_);
    Pending response;
    response.kind = Pending::Kind::kResponse;
    std::array<uint16_t, 2> w{};
    map_.EncodeValue(pt::Signal::kPanPos, s.pan_deg, w);
    response.regs[0] = w[0];
    response.regs[1] = w[1];
    map_.EncodeValue(pt::Signal::kTiltPos, s.tilt_deg, w);
    response.regs[2] = w[0];
    response.regs[3] = w[1];
    const bool moving = have_last_ && (std::abs(s.tilt_deg - last_tilt_deg_) > 1e-6 ||
                                       std::abs(s.pan_deg - last_pan_deg_) > 1e-6);
    response.regs[4] = static_cast<uint16_t>(moving ? 0x1 : 0x2);  // bit 0 moving, 1 in position
    last_tilt_deg_ = s.tilt_deg;
    last_pan_deg_ = s.pan_deg;
    have_last_ = true;
    // The sample's time is the instant the PT read its angle; where that instant lies within
    // the exchange is the scene's (pt.sample_point), the reply delay is drawn per exchange.
    const Eigen::Vector2d& d_ms = scene_.pt.reply_delay_ms;
    const double delay_ms =
        d_ms.y() > d_ms.x() ? d_ms.x() + (d_ms.y() - d_ms.x()) * delay_rng_.Uniform() : d_ms.x();
    const int64_t delay_ns = std::llround(delay_ms * 1e6);
    int64_t request_ns = s.host_time_ns - delay_ns / 2;
    if (scene_.pt.sample_point == SamplePoint::kRequest) {
        request_ns = s.host_time_ns;
    } else if (scene_.pt.sample_point == SamplePoint::kReply) {
        request_ns = s.host_time_ns - delay_ns;
    }
    Pending request;
    request.kind = Pending::Kind::kRequest;
    request.time_ns = request_ns;
    response.time_ns = request_ns + delay_ns;
    Queue(std::move(request));
    Queue(std::move(response));
    ++samples_;
}

void CaptureSink::Finish(int64_t end_ns) {
    WriteUntil(std::numeric_limits<int64_t>::max());
    if (opened_) {
        // After the last data: a FIN stamped before a held packet would close the stream early.
        const int64_t t = std::max(end_ns, last_written_ns_);
        if (!config_.m8_udp) {
            m8_tcp_->Close(t);
        }
        pt_tcp_->Close(t);
    }
    writer_.Close();  // throws naming the file if any of it could not be written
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
    // The scene's config_error: what the commissioning measured wrong (the physics has the
    // truth).
    const Eigen::Vector3d rpy = s.pt.mount_rpy_deg + s.config_error.mount_rpy_deg;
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
      << s.pt.mount_xyz_m.z() << "]\n    rpy_deg: [" << rpy.x() << ", " << rpy.y() << ", "
      << rpy.z() << "]\n"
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
      << "  latency_ms: "
      << (opt.pt_latency_ms >= 0.0 ? opt.pt_latency_ms : s.pt.latency_s * 1e3) +
             s.config_error.pt_latency_ms
      << "\n";
    if (opt.live_scan) {
        o << "  travel_speed_deg_s: " << std::min(30.0, s.pt.return_speed_deg_s) << "\n";
    }
    o << "  tilt_axis_offset_m: [" << s.pt.tilt_axis_offset_m.x() << ", "
      << s.pt.tilt_axis_offset_m.y() << ", " << s.pt.tilt_axis_offset_m.z() << "]\n"
      << "scan:\n  mode: " << NameOf(kScanPatternNames, s.pt.pattern) << "\n"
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
    // δ must leave room around the yaw (the window is open); the default 5° does up to 3°.
    if (std::abs(h.yaw_deg) > 3.0) {
        o << "  hough_half_range_deg: " << std::ceil(std::abs(h.yaw_deg)) + 2.0 << "\n";
    }
    return o.str();
}

}  // namespace hatch::sim
