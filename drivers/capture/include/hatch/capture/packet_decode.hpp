// Link-layer, IPv4, TCP and UDP header decoding of one captured frame.
// Pure functions: no state, no allocation, every read bounded by the span they are given.
#pragma once

#include <cstdint>
#include <span>

namespace hatch::capture {

enum class DecodeStatus : uint8_t {
    kOk,
    kForeign,  ///< not IP: ARP, LLDP, 802.3/LLC, ...
    kIpv6,     ///< IPv6 is not used by the M8 or the PT: skipped and counted
    kUnsupportedLink,
    kTruncated,    ///< the bytes end before a header or the IP total length does
    kMalformed,    ///< a header field that cannot be right (IHL < 5, data offset < 5, ...)
    kBadChecksum,  ///< IPv4 header checksum wrong: the header cannot be trusted
};

/// The IPv4 packet inside a frame: the network-layer bytes, trimmed to the IP total length so
/// Ethernet padding never reaches the payload.
struct Ipv4Packet {
    uint32_t src_addr = 0;  ///< host order
    uint32_t dst_addr = 0;
    uint8_t protocol = 0;
    uint16_t id = 0;
    bool more_fragments = false;
    uint32_t fragment_offset_bytes = 0;
    bool total_length_zero =
        false;  ///< TSO/GRO frame with IP length 0: length taken from the frame
    std::span<const uint8_t> header;   ///< the IPv4 header, options included
    std::span<const uint8_t> payload;  ///< after the header, up to the total length

    bool IsFragment() const { return more_fragments || fragment_offset_bytes != 0; }
};

/// Finds the network-layer bytes of a frame and its ethertype-like protocol (0x0800 IPv4,
/// 0x86DD IPv6), skipping any number of 802.1Q/802.1ad tags on Ethernet.
DecodeStatus DecodeLink(uint32_t link_type,
                        std::span<const uint8_t> frame,
                        std::span<const uint8_t>& network,
                        uint16_t& ethertype);

/// Parses and checks an IPv4 header (RFC 791), including its header checksum.
DecodeStatus DecodeIpv4(std::span<const uint8_t> network, Ipv4Packet& packet);

struct TcpSegment {
    uint16_t src_port = 0;
    uint16_t dst_port = 0;
    uint32_t seq = 0;
    uint32_t ack = 0;
    uint8_t flags = 0;
    std::span<const uint8_t> payload;

    static constexpr uint8_t kFin = 0x01;
    static constexpr uint8_t kSyn = 0x02;
    static constexpr uint8_t kRst = 0x04;
    static constexpr uint8_t kAck = 0x10;
};

struct UdpDatagram {
    uint16_t src_port = 0;
    uint16_t dst_port = 0;
    std::span<const uint8_t> payload;
};

/// Parses a TCP header (RFC 9293) from an unfragmented (or reassembled) IPv4 payload.
DecodeStatus DecodeTcp(std::span<const uint8_t> l4, TcpSegment& segment);
/// Parses a UDP header (RFC 768); the UDP length bounds the payload.
DecodeStatus DecodeUdp(std::span<const uint8_t> l4, UdpDatagram& datagram);

/// Ones'-complement sum of the bytes (RFC 1071), folded to 16 bits, not yet inverted. `initial`
/// chains partial sums (an even-length prefix first).
uint16_t OnesComplementSum(std::span<const uint8_t> bytes, uint32_t initial = 0);

/// The TCP or UDP checksum over the IPv4 pseudo-header and `l4` (the checksum field included
/// as it is): 0 when the stored checksum is right. For building, zero the field first and store
/// the result.
uint16_t TransportChecksum(uint32_t src_addr,
                           uint32_t dst_addr,
                           uint8_t protocol,
                           std::span<const uint8_t> l4);

}  // namespace hatch::capture
