// The simulator's traffic as tcpdump on the crane PC would record it: the
// M8 stream as TCP from port 4141 (after a handshake, in segments of at most 1448 bytes) or as
// UDP datagrams fragmented at MTU 1500, and the PT polled over Modbus/TCP with request and
// response frames; plus the hatchd.yaml that matches the scene. Frames are written in time order,
// as a capture has them, and the capture loses what the scene's `capture` section says.
#pragma once

#include "hatch/capture/capture_writer.hpp"
#include "hatch/m8/encoder.hpp"
#include "hatch/pt/register_map.hpp"
#include "hatch/sim/rng.hpp"
#include "hatch/sim/simulator.hpp"

#include <array>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <queue>
#include <string>
#include <vector>

namespace hatch::sim {

/// The transport around the scene. The Modbus timing (pt.reply_delay_ms, pt.sample_point) and
/// the capture's losses (capture.*) are the scene's.
struct CaptureSinkConfig {
    bool pcapng = true;             ///< classic pcap (ns) otherwise
    bool m8_udp = false;            ///< M8 as UDP datagrams instead of the TCP stream
    uint32_t mss = 1448;            ///< TCP payload per segment
    uint32_t mtu = 1500;            ///< IPv4 fragmentation of UDP datagrams
    int64_t m8_delay_ns = 500'000;  ///< a packet leaves the sensor this long after its last firing
    uint8_t pt_unit_id = 1;
};

/// What the capture lost (scene `capture`), against what the sensor sent.
struct CaptureLossStats {
    uint64_t tcp_segments = 0, tcp_segments_lost = 0;    ///< M8 data segments
    uint64_t udp_datagrams = 0, udp_datagrams_lost = 0;  ///< lost whole (not by a fragment)
    uint64_t ip_fragments = 0, ip_fragments_lost = 0;    ///< of fragmented M8 datagrams
    uint64_t datagrams_lost_by_fragment = 0;  ///< datagrams missing one or more fragments
};

/// Encodes firings into M8 packets (50 a packet, stamped with the last firing's sensor time,
/// docs/m8-wire.md "Timing") and PT samples into Modbus/TCP exchanges of the default register map.
class CaptureSink : public SimSink {
  public:
    /// Throws std::runtime_error naming the path when the file cannot be created.
    CaptureSink(const Scene& scene,
                const std::filesystem::path& path,
                const CaptureSinkConfig& config);
    ~CaptureSink() override;

    void OnFiring(const SimFiring& firing) override;
    void OnPtSample(const PtSample& sample) override;
    /// Writes what is still held, closes the connections and closes the file; call once after
    /// the run. A write error throws std::runtime_error naming the file, here or from the sink
    /// call whose write failed.
    void Finish(int64_t end_ns);

    uint64_t packets() const { return packets_; }
    uint64_t samples() const { return samples_; }
    uint64_t m8_bytes() const { return m8_bytes_; }
    CaptureLossStats loss() const;

  private:
    /// A frame (or an M8 packet's frames) held until nothing earlier can still come: a Modbus
    /// request may lie up to the longest reply delay before the sample that makes it.
    struct Pending {
        enum class Kind : uint8_t { kM8, kRequest, kResponse };
        int64_t time_ns = 0;
        uint64_t order = 0;  ///< ties keep the order of creation
        Kind kind = Kind::kM8;
        std::vector<uint8_t> m8;         ///< kM8: the packet
        std::array<uint16_t, 5> regs{};  ///< kResponse: the registers read
        bool operator>(const Pending& o) const {
            return time_ns != o.time_ns ? time_ns > o.time_ns : order > o.order;
        }
    };
    void Queue(Pending p);
    void WriteUntil(int64_t before_ns);  ///< writes every held item older than before_ns
    void Write(const Pending& p);
    void WriteM8Udp(int64_t time_ns, const std::vector<uint8_t>& packet);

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
    std::priority_queue<Pending, std::vector<Pending>, std::greater<>> pending_;
    uint64_t next_order_ = 0;
    int64_t hold_ns_ = 0;  ///< the longest reply delay: how long items are held
    int64_t last_written_ns_ = 0;
    uint16_t last_tid_ = 0;     ///< exchanges never overlap (reply delay < poll period)
    Rng loss_rng_, delay_rng_;  ///< own streams: the physics' numbers stay as they were
    CaptureLossStats loss_;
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

/// hatchd.yaml for the scene: mount and PT latency (each with the scene's config_error added), a
/// geofence around the hatch's possible positions, minimum edge lengths and size bounds from the
/// hatch size, a Hough window wide enough for the yaw, sweep and transport. The keys, their
/// order and their formatting are hatchd's own (its key table, src/daemon/config_schema.hpp);
/// numbers with 10 significant digits.
std::string HatchdConfigYaml(const Scene& scene, const HatchdYamlOptions& options);
/// The replay config of a capture: HatchdConfigYaml with the default options (and m8_udp).
std::string HatchdConfigYaml(const Scene& scene, bool m8_udp);

}  // namespace hatch::sim
