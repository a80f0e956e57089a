// From a capture file to the M8 byte stream, M8 datagrams and PT exchanges
// (what replay reads: README.md "Commands", `hatchd replay`). Single-threaded, no I/O of its own
// beyond the reader; every frame is decoded within its bounds and every rejection is counted by
// reason in CaptureStats.
#pragma once

#include <cstdint>
#include <memory>
#include <span>
#include <string>

#include "hatch/capture/file_reader.hpp"
#include "hatch/capture/handoff.hpp"
#include "hatch/capture/ipv4_defrag.hpp"
#include "hatch/capture/modbus_tcp.hpp"
#include "hatch/capture/tcp_reassembly.hpp"

namespace hatch::capture {

/// Which flows are M8 and which are Modbus. Addresses in host order, 0 = any.
struct FlowSelectionConfig {
    uint16_t m8_tcp_port = 4141;           ///< M8 server port: the stream from this source port
    uint32_t m8_address = 0;               ///< the sensor's address
    bool m8_auto_detect = true;            ///< also take a TCP flow whose payload holds 75 BD 7E 97
    uint32_t m8_auto_detect_segments = 8;  ///< payload segments inspected per unknown flow
    uint16_t m8_udp_port = 4141;           ///< UDP datagrams from or to this port are M8 datagrams
    uint16_t modbus_port = 502;            ///< Modbus/TCP server port
    uint32_t modbus_address = 0;           ///< the PT's address
};

struct CaptureReplayConfig {
    FlowSelectionConfig select;
    Ipv4DefragConfig defrag;
    TcpReassemblyConfig tcp;
    ModbusMatchConfig modbus;
    uint32_t max_flows = 256;                       ///< TCP directions tracked at once
    int64_t flow_idle_timeout_ns = 60'000'000'000;  ///< an idle flow is then closed and forgotten
    int64_t housekeeping_period_ns = 100'000'000;   ///< timeouts are checked this often
    bool verify_transport_checksums = true;         ///< count (never drop) TCP/UDP checksum errors
};

/// Everything the replayer saw and dropped, by reason.
struct CaptureStats {
    FileReaderStats file;
    uint64_t frames = 0;
    uint64_t frames_truncated = 0;  ///< caplen < original length: dropped whole, never read past
    uint64_t foreign = 0;           ///< ARP, LLDP, LLC, other ethertypes
    uint64_t ipv6 = 0;              ///< IPv6 is skipped (neither the M8 nor the PT uses it)
    uint64_t unsupported_link = 0;
    uint64_t link_truncated = 0;  ///< shorter than the link or IP header / IP total length
    uint64_t ip_malformed = 0;
    uint64_t ip_bad_checksum = 0;    ///< IPv4 header checksum wrong: dropped
    uint64_t ip_length_zero = 0;     ///< TSO/GRO frames with IP total length 0: accepted
    uint64_t ip_other_protocol = 0;  ///< ICMP, IGMP, ...
    uint64_t tcp_malformed = 0;
    uint64_t udp_malformed = 0;
    uint64_t tcp_bad_checksum = 0;  ///< counted, kept (TX checksum offload on the capturing host)
    uint64_t udp_bad_checksum = 0;  ///< counted, kept
    uint64_t udp_other = 0;         ///< UDP not on the M8 port
    uint64_t tcp_other = 0;         ///< TCP segments of flows that are neither M8 nor Modbus
    uint64_t flows_evicted = 0;     ///< flow table full: the least recently seen flow dropped
    uint64_t flows_idle_closed = 0;
    uint64_t m8_streams = 0;       ///< TCP directions carrying M8 data
    uint64_t m8_streams_auto = 0;  ///< of which found by the signature, not the port
    uint64_t m8_datagrams = 0;
    uint64_t modbus_connections = 0;
    uint64_t pt_records = 0;      ///< serial PT samples from custom blocks
    uint64_t pt_records_bad = 0;  ///< our PEN and magic, but not a valid record
    uint64_t custom_other = 0;    ///< custom blocks of other writers
    Ipv4DefragStats defrag;
    TcpReassemblyStats m8_tcp;
    TcpReassemblyStats modbus_tcp;
    ModbusStats modbus;
};

enum class ReplayEnd : uint8_t { kEnd, kTruncated, kCorrupt, kIoError };

/// How a capture file ended, from how its reader stopped (kRecord: not yet; read as kEnd).
ReplayEnd EndOf(ReadStatus status);
/// The words for it in a log line ("capture read to its end", ...).
std::string EndText(ReplayEnd end);

struct ReplaySummary {
    ReplayEnd end = ReplayEnd::kEnd;
    bool has_m8 = false;      ///< any M8 stream byte or datagram was handed over (after Finish)
    bool has_modbus = false;  ///< any PT exchange (Modbus/TCP or serial record) was handed over
    int64_t first_time_ns = 0;
    int64_t last_time_ns = 0;
    /// One line for a log: how the file ended and, when there was no M8 traffic, why not.
    std::string Describe(const FlowSelectionConfig& select) const;
    /// "" when there was M8 traffic; else why none was found (the ports and signature looked for).
    std::string DescribeTraffic(const FlowSelectionConfig& select) const;
};

class CaptureReplayer {
  public:
    /// Throws std::invalid_argument naming the field for a config that cannot work
    /// (max_flows 0, non-positive timeouts).
    CaptureReplayer(const CaptureReplayConfig& config, CaptureSinks sinks);
    ~CaptureReplayer();
    CaptureReplayer(const CaptureReplayer&) = delete;
    CaptureReplayer& operator=(const CaptureReplayer&) = delete;

    /// Reads and processes one record; false when the file has ended (then call Finish). A
    /// paced replay calls this in a loop and sleeps on the record times it sees in the sinks.
    bool Step(CaptureFileReader& reader);
    /// One captured frame (also the entry point for frames from elsewhere).
    void ProcessFrame(int64_t time_ns,
                      uint32_t link_type,
                      std::span<const uint8_t> frame,
                      uint32_t original_length);
    /// End of input: delivers held bytes with their holes, closes streams, counts unanswered
    /// requests. Idempotent.
    ReplaySummary Finish();
    /// Step() to the end, then Finish().
    ReplaySummary Run(CaptureFileReader& reader);

    const CaptureStats& stats() const;

  private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
};

}  // namespace hatch::capture
