// The simulator's traffic as tcpdump on the crane PC would record it (issue 10 "Outputs"): the
// M8 stream as TCP from port 4141 (after a handshake, in segments of at most 1448 bytes) or as
// UDP datagrams fragmented at MTU 1500, and the PT polled over Modbus/TCP with request and
// response frames; plus the hatchd.yaml that matches the scene.
#pragma once

#include "hatch/capture/capture_writer.hpp"
#include "hatch/m8/encoder.hpp"
#include "hatch/pt/register_map.hpp"
#include "hatch/sim/simulator.hpp"

#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>

namespace hatch::sim {

struct CaptureSinkConfig {
    bool pcapng = true;             ///< classic pcap (ns) otherwise
    bool m8_udp = false;            ///< M8 as UDP datagrams instead of the TCP stream
    uint32_t mss = 1448;            ///< TCP payload per segment
    uint32_t mtu = 1500;            ///< IPv4 fragmentation of UDP datagrams
    int64_t m8_delay_ns = 500'000;  ///< a packet leaves the sensor this long after its last firing
    int64_t modbus_rtt_ns = 400'000;  ///< request to response, centred on the sample time
    uint8_t pt_unit_id = 1;
};

/// Encodes firings into M8 packets (50 a packet, stamped with the last firing's sensor time,
/// m8-protocol.md §5) and PT samples into Modbus/TCP exchanges of the default register map.
class CaptureSink : public SimSink {
  public:
    /// Throws std::runtime_error naming the path when the file cannot be created.
    CaptureSink(const Scene& scene,
                const std::filesystem::path& path,
                const CaptureSinkConfig& config);
    ~CaptureSink() override;

    void OnFiring(const SimFiring& firing) override;
    void OnPtSample(const PtSample& sample) override;
    /// Closes the connections and flushes the file; call once after the run.
    void Finish(int64_t end_ns);

    uint64_t packets() const { return packets_; }
    uint64_t samples() const { return samples_; }
    uint64_t m8_bytes() const { return m8_bytes_; }

  private:
    const Scene& scene_;
    CaptureSinkConfig config_;
    capture::CaptureFileWriter writer_;
    std::unique_ptr<capture::TcpStreamWriter> m8_tcp_;
    std::unique_ptr<capture::TcpStreamWriter> pt_tcp_;
    std::unique_ptr<capture::ModbusTcpWriter> modbus_;
    pt::RegisterMap map_;
    m8::PacketSpec spec_;
    std::size_t in_packet_ = 0;
    bool opened_ = false;
    uint16_t ip_id_ = 1;
    double last_tilt_deg_ = 0.0, last_pan_deg_ = 0.0;
    bool have_last_ = false;
    uint64_t packets_ = 0, samples_ = 0, m8_bytes_ = 0;
};

/// Where hatchd finds the sensor and the PT, and what the scan section says. The defaults give
/// the replay config of a capture (the flows' addresses inside it); --live fills in its sockets.
struct HatchdYamlOptions {
    bool m8_udp = false;
    std::string lidar_host = "127.0.0.2";  ///< TCP: the sensor's address
    int lidar_port = 4141;                 ///< TCP: its port; UDP: the port hatchd binds
    std::string udp_bind;                  ///< UDP: the address hatchd binds (empty: its default)
    bool pt_rtu = false;
    std::string pt_host = "127.0.0.3";
    int pt_port = 502;
    std::string rtu_device;  ///< pt_rtu: the serial device (a pty slave in live mode)
    int rtu_baud = 19200;
    /// pt.latency_ms; negative: the scene's pt.latency_s (what a capture's samples carry).
    double pt_latency_ms = -1.0;
    /// Live runs: hatchd drives the PT, so also write scan.hold_deg, scan.pause_s (the crane
    /// period less the sweep and the return), scan.bidirectional when the scene sweeps both
    /// ways, and pt.travel_speed_deg_s (the return speed).
    bool live_scan = false;
};

/// hatchd.yaml for the scene: mount, PT latency, a geofence around the hatch's possible
/// positions, minimum edge lengths and size bounds from the hatch size, sweep and transport.
std::string HatchdConfigYaml(const Scene& scene, const HatchdYamlOptions& options);
/// The replay config of a capture: HatchdConfigYaml with the default options (and m8_udp).
std::string HatchdConfigYaml(const Scene& scene, bool m8_udp);

}  // namespace hatch::sim
