// How a recording lays out its flows, and the one writer that puts them in a capture: the M8
// packets as the TCP stream (or UDP datagrams) they arrived in, at their receive times, and the PT
// reads as Modbus/TCP exchanges with the poller's own request and response times (TCP PT) or as
// pt_record custom blocks (serial PT). `hatchd record` (record.hpp) and the recording ring
// (record_ring.hpp) both write through it, so their files can never differ.
#pragma once

#include "hatch/capture/capture_writer.hpp"
#include "hatch/pt/register_map.hpp"

#include <cstdint>
#include <memory>
#include <span>

namespace hatch::daemon::web {

/// The flows' labels: addresses only label them inside the file; replay selects them by port.
struct RecordFlows {
    bool m8_udp = false;
    uint32_t sensor_addr = capture::Ipv4(192, 0, 2, 2);
    uint16_t sensor_port = 4141;  ///< TCP: lidar.tcp.port; UDP: the sensor's source port
    uint16_t m8_udp_port = 0;     ///< UDP: lidar.udp.port (the host's)
    bool pt_tcp = true;           ///< false: serial PT, reads as pt_record custom blocks
    uint32_t pt_addr = capture::Ipv4(192, 0, 2, 3);
    uint16_t pt_port = 502;
    uint8_t unit_id = 1;
};

/// Writes the flows of one recording into `out`, which must outlive it. A TCP M8 stream opens
/// with its first packet, from a client port of its own (40000 on), and closes on a disconnect:
/// the next packet opens a new stream, which is how replay sees a reconnect.
class RecordFlowWriter {
  public:
    RecordFlowWriter(capture::CaptureFileWriter& out, const RecordFlows& flows);
    ~RecordFlowWriter();
    RecordFlowWriter(const RecordFlowWriter&) = delete;
    RecordFlowWriter& operator=(const RecordFlowWriter&) = delete;

    /// Replay reads holding (FC03) and input (FC04) registers; coils and discrete inputs are
    /// not recorded.
    static bool Records(pt::Table table) {
        return table == pt::Table::kHolding || table == pt::Table::kInput;
    }

    void M8Packet(int64_t t_ns, std::span<const uint8_t> packet);
    /// Closes the open M8 TCP stream (FIN at t_ns); false when none was open.
    bool M8Disconnected(int64_t t_ns);
    /// One PT read as the poller saw it; a table Records() refuses is skipped. False when the
    /// serial record block could not be written (a classic pcap writer has no custom blocks).
    /// Throws what the capture writer throws.
    bool PtRead(pt::Table table,
                uint16_t start,
                std::span<const uint16_t> words,
                int64_t request_ns,
                int64_t response_ns);
    /// Closes the open streams at t_ns (the file stays open).
    void Close(int64_t t_ns);

    uint64_t m8_streams() const { return m8_streams_; }  ///< TCP streams opened so far

  private:
    capture::CaptureFileWriter& out_;
    RecordFlows flows_;
    capture::Endpoint host_m8_, sensor_, host_pt_, pt_server_;
    std::unique_ptr<capture::TcpStreamWriter> m8_tcp_, pt_tcp_;
    std::unique_ptr<capture::ModbusTcpWriter> modbus_;
    uint16_t ip_id_ = 1;
    uint16_t next_client_port_ = 40000;
    uint64_t m8_streams_ = 0;
};

}  // namespace hatch::daemon::web
