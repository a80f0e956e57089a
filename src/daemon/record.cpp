#include "record.hpp"

#include <boost/asio/ip/address.hpp>

#include <exception>
#include <stdexcept>

namespace hatch::daemon {
namespace {

// An IPv4 literal as written in the config, or a documentation address (RFC 5737) when the
// config names a host or an IPv6 address: replay selects flows by port, not by address.
uint32_t AddressOr(const std::string& host, uint32_t fallback) {
    boost::system::error_code ec;
    const auto a = boost::asio::ip::make_address(host, ec);
    if (ec || !a.is_v4() || a.to_v4().is_unspecified()) {
        return fallback;
    }
    return a.to_v4().to_uint();
}

}  // namespace

web::RecordFlows RecordFlowsFrom(const DaemonConfig& c) {
    web::RecordFlows f;
    f.m8_udp = c.lidar.transport == LidarTransport::kUdp;
    f.m8_udp_port = c.lidar.udp.port;
    f.sensor_addr = AddressOr(c.lidar.tcp.host, capture::Ipv4(192, 0, 2, 2));
    // UDP: the M8's own source port; TCP: the port hatchd connects to.
    f.sensor_port = f.m8_udp ? uint16_t{4141} : c.lidar.tcp.port;
    f.pt_tcp = c.pt.poller.link == pt::LinkKind::kTcp;
    f.pt_addr = AddressOr(c.pt.poller.tcp.host, capture::Ipv4(192, 0, 2, 3));
    f.pt_port = static_cast<uint16_t>(c.pt.poller.tcp.port);
    f.unit_id = static_cast<uint8_t>(c.pt.poller.unit_id);
    return f;
}

Recorder::Recorder(const DaemonConfig& c, const std::string& path)
    : path_(path),
      writer_(capture::CaptureFileWriter::Create(path)),
      flows_(writer_, RecordFlowsFrom(c)) {}

Recorder::~Recorder() {
    try {
        Flush();
    } catch (...) {  // a destructor must not throw; the error was counted when it happened
    }
}

template <typename Fn>
void Recorder::Guard(Fn&& fn) {
    if (stats_.failed || closed_) {
        return;
    }
    try {
        fn();
    } catch (const std::exception& e) {
        // The writer's own error names the path, the errno text and the bytes lost; anything
        // else gets the path put in front.
        stats_.failed = true;
        stats_.error = writer_.error().empty() ? path_ + ": " + e.what() : writer_.error();
    }
}

void Recorder::M8Packet(int64_t t_ns, std::span<const uint8_t> packet) {
    Guard([&] {
        ++stats_.m8_packets;
        flows_.M8Packet(t_ns, packet);
        stats_.m8_streams = flows_.m8_streams();
    });
    stats_.frames = writer_.frames_written();
}

void Recorder::M8Disconnected(int64_t t_ns) {
    Guard([&] { flows_.M8Disconnected(t_ns); });
}

void Recorder::PtRead(pt::Table table,
                      uint16_t start,
                      std::span<const uint16_t> words,
                      int64_t request_ns,
                      int64_t response_ns) {
    if (!web::RecordFlowWriter::Records(table)) {
        return;
    }
    Guard([&] {
        ++stats_.pt_reads;
        if (!flows_.PtRead(table, start, words, request_ns, response_ns)) {
            throw std::runtime_error("cannot write a PT record block");
        }
    });
}

void Recorder::Flush() {
    Guard([&] { writer_.Flush(); });
}

void Recorder::Close(int64_t t_ns) {
    Guard([&] {
        flows_.Close(t_ns);
        writer_.Close();  // close(2) too can report what a flush did not
    });
    stats_.frames = writer_.frames_written();
    closed_ = true;
}

}  // namespace hatch::daemon
