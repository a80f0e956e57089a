// Capture writing for the simulator and `record`: pcapng (default) or
// classic pcap files, frames built from Ethernet (or another link type), IPv4, TCP and UDP
// headers with correct checksums, a TCP connection model, UDP with IPv4 fragmentation, Modbus/TCP
// exchanges, and PT sample custom blocks (README.md).
#pragma once

#include <array>
#include <cstdint>
#include <functional>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "hatch/capture/file_reader.hpp"
#include "hatch/capture/handoff.hpp"

namespace hatch::capture {

struct CaptureWriterConfig {
    FileFormat format = FileFormat::kPcapng;
    LinkType link_type = LinkType::kEthernet;  ///< of interface 0
    uint32_t snaplen = 262144;
    bool big_endian = false;          ///< file byte order (readers must handle both; tests use it)
    uint32_t flush_bytes = 1u << 20;  ///< buffered output before a write(2)
};

/// Writes records to a file, or to memory. pcapng timestamps are in ns (if_tsresol 9).
///
/// Write errors (a full disk, EIO, a write cut short) throw std::runtime_error once, from the
/// call whose write failed (Flush(), Close(), or a write that fills the buffer), naming the
/// path, the errno text and the bytes lost. The file is cut back to its last whole flush, so it
/// stays a capture that reads to a clean end. The error stays (error()): later writes are
/// dropped and counted (bytes_lost()) without a further write(2) or exception, so a caller that
/// carries on after the throw costs nothing and loses nothing silently.
class CaptureFileWriter {
  public:
    /// Creates (truncates) a file; throws std::runtime_error naming the path on failure.
    static CaptureFileWriter Create(const std::string& path,
                                    const CaptureWriterConfig& config = {});
    /// Keeps the file image in memory: bytes().
    static CaptureFileWriter InMemory(const CaptureWriterConfig& config = {});

    CaptureFileWriter(CaptureFileWriter&&) noexcept;
    CaptureFileWriter& operator=(CaptureFileWriter&&) noexcept;
    /// Flushes and closes, but cannot report a failure: call Close() to know.
    ~CaptureFileWriter();

    /// A further pcapng interface with its own link type; returns its id. Throws
    /// std::invalid_argument for classic pcap, which has one link type per file.
    uint32_t AddInterface(LinkType link_type);
    /// One frame; original_length 0 means the frame's size (pass more to write a truncated one).
    void WriteFrame(int64_t time_ns,
                    std::span<const uint8_t> frame,
                    uint32_t original_length = 0,
                    uint32_t interface_id = 0);
    /// A pcapng custom block (copyable, type 0x00000BAD); false for classic pcap.
    bool WriteCustom(uint32_t pen, std::span<const uint8_t> payload);
    /// A serial PT sample as a custom block (pt_record.hpp); false for classic pcap.
    bool WritePtRecord(const ModbusExchange& exchange);
    /// Writes what is buffered. @throw std::runtime_error on the first write error.
    void Flush();
    /// Flushes and closes the file (nothing for in-memory writers); idempotent. A write after
    /// it throws std::logic_error. @throw std::runtime_error on the first write or close error.
    void Close();

    const std::vector<uint8_t>& bytes() const;  ///< in-memory writers: everything written so far
    /// Frames handed to the writer (buffered or in the file) before any write error.
    uint64_t frames_written() const;
    /// The first write or close error, as thrown; empty while there is none.
    const std::string& error() const;
    /// Bytes handed to the writer that are not in the file: the failed write's and every later.
    uint64_t bytes_lost() const;

  private:
    struct Impl;
    explicit CaptureFileWriter(std::unique_ptr<Impl> impl);
    std::unique_ptr<Impl> impl_;
};

using MacAddress = std::array<uint8_t, 6>;

/// One side of a flow. Address in host order.
struct Endpoint {
    uint32_t addr = 0;
    uint16_t port = 0;
    MacAddress mac{};
};

/// How frames are wrapped below IP.
struct LinkFraming {
    LinkType link_type = LinkType::kEthernet;
    std::vector<uint16_t> vlan_ids;  ///< Ethernet only: outermost first; outer of two is 802.1ad
};

/// An IPv4 address from its four parts: Ipv4(192, 168, 0, 1).
constexpr uint32_t Ipv4(uint8_t a, uint8_t b, uint8_t c, uint8_t d) {
    return (static_cast<uint32_t>(a) << 24) | (static_cast<uint32_t>(b) << 16) |
           (static_cast<uint32_t>(c) << 8) | d;
}

/// An IPv4 packet: 20-byte header (checksum filled in) + payload. flags_fragment is the 16-bit
/// flags/fragment-offset field (0x4000 = DF).
std::vector<uint8_t> BuildIpv4(uint32_t src,
                               uint32_t dst,
                               uint8_t protocol,
                               uint16_t id,
                               uint16_t flags_fragment,
                               std::span<const uint8_t> payload,
                               uint8_t ttl = 64);
/// A TCP header (20 bytes, no options) + payload with its checksum over the pseudo-header.
std::vector<uint8_t> BuildTcp(const Endpoint& src,
                              const Endpoint& dst,
                              uint32_t seq,
                              uint32_t ack,
                              uint8_t flags,
                              uint16_t window,
                              std::span<const uint8_t> payload);
/// A UDP header + payload with its checksum.
std::vector<uint8_t> BuildUdp(const Endpoint& src,
                              const Endpoint& dst,
                              std::span<const uint8_t> payload);
/// The link header (Ethernet with tags, SLL, SLL2, null, loop, raw) around an IPv4 packet.
std::vector<uint8_t> BuildFrame(const LinkFraming& link,
                                const MacAddress& src_mac,
                                const MacAddress& dst_mac,
                                std::span<const uint8_t> ip_packet);

struct TcpWriterConfig {
    uint32_t mss = 1448;  ///< payload bytes per segment
    uint32_t client_isn = 1000;
    uint32_t server_isn = 5000;
    uint16_t window = 65535;
    uint32_t ack_every_segments = 2;  ///< the client ACKs every n server segments (delayed ACK)
};

/// A TCP connection model: handshake, sequence numbers, segmentation, ACKs, close. The server
/// (the M8 on 4141, or the PT on 502) sends with Send(); the client with SendToServer().
class TcpStreamWriter {
  public:
    TcpStreamWriter(CaptureFileWriter& out,
                    const Endpoint& client,
                    const Endpoint& server,
                    const LinkFraming& link = {},
                    const TcpWriterConfig& config = {});

    void Open(int64_t time_ns);                                  ///< SYN, SYN-ACK, ACK
    void Send(int64_t time_ns, std::span<const uint8_t> bytes);  ///< server to client
    void SendToServer(int64_t time_ns, std::span<const uint8_t> bytes);
    void Close(int64_t time_ns);  ///< FIN from the server, FIN-ACK from the client, last ACK

    /// One raw segment at an explicit sequence number (retransmissions, reordering, holes in
    /// tests); does not move the model's sequence numbers.
    void WriteSegment(int64_t time_ns,
                      bool from_server,
                      uint32_t seq,
                      uint8_t flags,
                      std::span<const uint8_t> payload);
    /// Moves the server's sequence number on without writing (bytes the capture lost).
    void SkipServerBytes(uint32_t count) { server_next_ += count; }
    /// Decides, for each data segment Send() makes, whether the capture loses it: tcpdump's
    /// "dropped by kernel". The segment is absent from the file, but the host received it, so
    /// the sequence numbers jump and the client's ACKs cover it. Empty (the default): none lost.
    using SegmentLoss = std::function<bool(uint32_t seq, std::size_t length)>;
    void SetServerSegmentLoss(SegmentLoss lose) { lose_server_segment_ = std::move(lose); }
    uint64_t server_segments_lost() const { return server_segments_lost_; }

    uint32_t server_next_seq() const { return server_next_; }
    uint32_t client_next_seq() const { return client_next_; }
    uint32_t interface_id = 0;  ///< pcapng interface to write to

  private:
    CaptureFileWriter& out_;
    Endpoint client_;
    Endpoint server_;
    LinkFraming link_;
    TcpWriterConfig cfg_;
    uint32_t server_next_;
    uint32_t client_next_;
    uint32_t unacked_segments_ = 0;
    uint16_t ip_id_ = 1;
    SegmentLoss lose_server_segment_;
    uint64_t server_segments_lost_ = 0;
};

/// The IPv4 packets of a UDP datagram, in order: one, or its fragments (RFC 791) when it does
/// not fit the MTU. WriteUdp frames and writes them all; a writer that models a capture losing
/// single fragments writes the others.
std::vector<std::vector<uint8_t>> BuildUdpIpv4(const Endpoint& src,
                                               const Endpoint& dst,
                                               std::span<const uint8_t> payload,
                                               uint16_t ip_id,
                                               uint32_t mtu = 1500);

/// A UDP datagram, fragmented at the IPv4 level when it does not fit the MTU.
void WriteUdp(CaptureFileWriter& out,
              int64_t time_ns,
              const Endpoint& src,
              const Endpoint& dst,
              std::span<const uint8_t> payload,
              uint16_t ip_id,
              uint32_t mtu = 1500,
              const LinkFraming& link = {},
              uint32_t interface_id = 0);

/// Modbus/TCP exchanges over a TcpStreamWriter whose server is the PT (port 502).
class ModbusTcpWriter {
  public:
    explicit ModbusTcpWriter(TcpStreamWriter& tcp) : tcp_(tcp) {}

    /// FC03/FC04 request for values.size() registers and its normal response.
    void Read(int64_t request_ns,
              int64_t response_ns,
              uint8_t unit,
              uint8_t function_code,
              uint16_t start,
              std::span<const uint16_t> values);
    /// Read() in two halves, for a writer that emits them at their own times: the request
    /// (returns its transaction id), and later the normal response to it.
    uint16_t ReadRequest(
        int64_t request_ns, uint8_t unit, uint8_t function_code, uint16_t start, uint16_t quantity);
    void ReadResponse(int64_t response_ns,
                      uint16_t tid,
                      uint8_t unit,
                      uint8_t function_code,
                      std::span<const uint16_t> values);
    /// A request and an exception response with `code`.
    void ReadException(int64_t request_ns,
                       int64_t response_ns,
                       uint8_t unit,
                       uint8_t function_code,
                       uint16_t start,
                       uint16_t quantity,
                       uint8_t code);
    /// FC16 write and its echo.
    void WriteMultiple(int64_t request_ns,
                       int64_t response_ns,
                       uint8_t unit,
                       uint16_t start,
                       std::span<const uint16_t> values);
    /// Raw ADUs: the MBAP header around a PDU (function code + data).
    void Request(int64_t time_ns, uint16_t tid, uint8_t unit, std::span<const uint8_t> pdu);
    void Response(int64_t time_ns, uint16_t tid, uint8_t unit, std::span<const uint8_t> pdu);

    uint16_t next_transaction_id = 1;

  private:
    TcpStreamWriter& tcp_;
};

/// The MBAP header + PDU of one Modbus/TCP ADU.
std::vector<uint8_t> BuildMbap(uint16_t tid, uint8_t unit, std::span<const uint8_t> pdu);

}  // namespace hatch::capture
