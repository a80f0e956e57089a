#include "hatch/sim/capture_sink.hpp"

#include "config_schema.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>
#include <stdexcept>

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
    // docs/m8-wire.md "Type 0x00": 10 µm from body version 5 (always for 0x04), 10 mm below.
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
    // docs/m8-wire.md "Timing": the packet stamp is its last firing's time, in header and body.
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
    // hatchd's own config, keys named by their fields: hatchd's key table (config_schema.hpp)
    // gives their names, order and formatting.
    daemon::DaemonConfig c;
    daemon::ConfigYamlWriter w(c);
    daemon::LidarSection& l = c.lidar;
    l.transport = opt.m8_udp ? daemon::LidarTransport::kUdp : daemon::LidarTransport::kTcp;
    l.tcp.host = opt.lidar_host;
    l.tcp.port = static_cast<uint16_t>(opt.lidar_port);
    w.Add(l.transport).Add(l.tcp.host).Add(l.tcp.port);
    if (opt.m8_udp && !opt.udp_bind.empty()) {
        l.udp.bind_address = opt.udp_bind;
        l.udp.port = l.tcp.port;
        w.Add(l.udp.bind_address).Add(l.udp.port);
    }
    const std::string returns =
        s.sensor.packet_type == 0x04 ? std::to_string(s.sensor.return_id) : "0";
    const std::optional<m8::ReturnSelection> sel = ValueOf(m8::kReturnSelectionNames, returns);
    if (!sel) {
        throw std::invalid_argument("hatch-sim: return_id " + returns + " is no M8 return");
    }
    l.decoder.return_selection = *sel;
    l.points.return_selection = *sel;
    // The scene's config_error: what the commissioning measured wrong (the physics has the
    // truth).
    l.mount_xyz_m = s.pt.mount_xyz_m;
    l.mount_rpy_deg = s.pt.mount_rpy_deg + s.config_error.mount_rpy_deg;
    w.Add(l.decoder.return_selection).Add(l.mount_xyz_m).Add(l.mount_rpy_deg);

    daemon::PtSection& p = c.pt;
    if (opt.pt_rtu) {
        // A pty has no wire: the live PT simulator emulates the wire time of each exchange in
        // its reply delay, so the poller's stale-reply check (rtu_min_rtt_fraction) holds.
        p.poller.link = pt::LinkKind::kRtu;
        p.poller.rtu.device = opt.rtu_device;
        p.poller.rtu.baud = opt.rtu_baud;
        p.poller.rtu.parity = 'N';
        p.poller.rtu.data_bits = 8;
        p.poller.rtu.stop_bits = 1;
        p.poller.rtu.rs485 = false;
        w.Add(p.poller.rtu.device).Add(p.poller.rtu.baud).Add(p.poller.rtu.parity);
        w.Add(p.poller.rtu.data_bits).Add(p.poller.rtu.stop_bits).Add(p.poller.rtu.rs485);
    } else {
        p.poller.link = pt::LinkKind::kTcp;
        p.poller.tcp.host = opt.pt_host;
        p.poller.tcp.port = opt.pt_port;
        w.Add(p.poller.tcp.host).Add(p.poller.tcp.port);
    }
    p.poller.unit_id = 1;
    p.poller.poll_rate_hz = s.pt.poll_rate_hz;
    const double latency_ms =
        (opt.pt_latency_ms >= 0.0 ? opt.pt_latency_ms : s.pt.latency_s * 1e3) +
        s.config_error.pt_latency_ms;
    p.track.latency_ns = std::llround(latency_ms * 1e6);
    p.tilt_axis_offset_m = s.pt.tilt_axis_offset_m;
    w.Add(p.poller.link).Add(p.poller.unit_id).Add(p.poller.poll_rate_hz).Add(p.track.latency_ns);
    w.Add(p.tilt_axis_offset_m);
    if (opt.live_scan) {
        p.commander.travel_speed_deg_s = std::min(30.0, s.pt.return_speed_deg_s);
        w.Add(p.commander.travel_speed_deg_s);
    }

    daemon::ScanSection& sc = c.scan;
    const std::optional<daemon::ScanMode> mode =
        ValueOf(daemon::kScanModeNames, NameOf(kScanPatternNames, s.pt.pattern));
    if (!mode) {
        throw std::invalid_argument("hatch-sim: hatchd has no scan mode for this pattern");
    }
    sc.mode = *mode;
    sc.trigger = daemon::ScanTrigger::kAuto;
    sc.from_deg = s.pt.sweep_from_deg;
    sc.to_deg = s.pt.sweep_to_deg;
    sc.speed_deg_s = s.pt.speed_deg_s;
    sc.segmenter.min_sweep_deg =
        std::max(5.0, 0.5 * std::abs(s.pt.sweep_to_deg - s.pt.sweep_from_deg));
    w.Add(sc.mode).Add(sc.trigger).Add(sc.from_deg).Add(sc.to_deg).Add(sc.speed_deg_s);
    w.Add(sc.segmenter.min_sweep_deg);
    if (opt.live_scan) {
        sc.hold_pan_deg = s.pt.fixed_deg;
        sc.pause_s =
            std::max(0.0, s.cycles.period_s - SweepDurationS(s.pt) - ReturnDurationS(s.pt));
        w.Add(sc.hold_pan_deg).Add(sc.pause_s);
        if (s.pt.bidirectional) {
            sc.bidirectional = true;  // every other sweep runs back, no return leg
            w.Add(sc.bidirectional);
        }
    }

    Geofence& g = c.hatch.geofence;
    g.x_min_m = h.centre_xy_m.x() - hx;
    g.x_max_m = h.centre_xy_m.x() + hx;
    g.y_min_m = h.centre_xy_m.y() - hy;
    g.y_max_m = h.centre_xy_m.y() + hy;
    g.z_min_m = z0;
    g.z_max_m = z1;
    w.Add(g.x_min_m).Add(g.y_min_m).Add(g.z_min_m);

    PipelineConfig& hc = c.hatch;
    // The paper's 5 m where the hatch allows it; shorter for a rail car's 2.9 m ends.
    hc.min_edge_length_x_m = std::min(5.0, 0.6 * h.length_m);
    hc.min_edge_length_y_m = std::min(5.0, 0.6 * h.width_m);
    hc.max_length_x_m = h.length_m + 2.0;
    hc.max_width_y_m = h.width_m + 2.0;
    w.Add(hc.min_edge_length_x_m).Add(hc.min_edge_length_y_m).Add(hc.max_length_x_m);
    w.Add(hc.max_width_y_m);
    // δ must leave room around the yaw (the window is open); the default 5° does up to 3°.
    if (std::abs(h.yaw_deg) > 3.0) {
        hc.hough_half_range_deg = std::ceil(std::abs(h.yaw_deg)) + 2.0;
        w.Add(hc.hough_half_range_deg);
    }
    return "# hatchd config for scene '" + s.name + "', written by hatch-sim.\n" + w.Yaml(10);
}

}  // namespace hatch::sim
