#include "hatch/capture/packet_decode.hpp"

#include <cstring>

#include "bytes.hpp"
#include "hatch/capture/file_reader.hpp"

namespace hatch::capture {

using detail::LoadBe16;
using detail::LoadBe32;

namespace {

constexpr uint16_t kEtherIpv4 = 0x0800;
constexpr uint16_t kEtherIpv6 = 0x86DD;
constexpr uint16_t kEtherVlan = 0x8100;     // 802.1Q
constexpr uint16_t kEtherQinQ = 0x88A8;     // 802.1ad
constexpr uint16_t kEtherQinQOld = 0x9100;  // pre-standard QinQ, still seen on switches

/// Address families of the null/loop link types: AF_INET is 2 everywhere; AF_INET6 differs by
/// OS (Linux 10, BSDs 24, 28 or 30).
uint16_t EthertypeFromFamily(uint32_t family) {
    if (family == 2)
        return kEtherIpv4;
    if (family == 10 || family == 24 || family == 28 || family == 30)
        return kEtherIpv6;
    return 0;
}

uint16_t EthertypeFromVersion(std::span<const uint8_t> network) {
    if (network.empty())
        return 0;
    const unsigned version = network[0] >> 4;
    return version == 4 ? kEtherIpv4 : (version == 6 ? kEtherIpv6 : 0);
}

}  // namespace

DecodeStatus DecodeLink(uint32_t link_type,
                        std::span<const uint8_t> frame,
                        std::span<const uint8_t>& network,
                        uint16_t& ethertype) {
    switch (static_cast<LinkType>(link_type)) {
        case LinkType::kEthernet: {
            if (frame.size() < 14)
                return DecodeStatus::kTruncated;
            size_t off = 12;
            uint16_t type = LoadBe16(frame.data() + off);
            // Any stack of VLAN tags: each is TPID (already read) + 2-byte TCI.
            while (type == kEtherVlan || type == kEtherQinQ || type == kEtherQinQOld) {
                off += 4;
                if (frame.size() < off + 2)
                    return DecodeStatus::kTruncated;
                type = LoadBe16(frame.data() + off);
            }
            if (type < 0x0600)
                return DecodeStatus::kForeign;  // 802.3 length: LLC/SNAP
            ethertype = type;
            network = frame.subspan(off + 2);
            break;
        }
        case LinkType::kLinuxSll:
            if (frame.size() < 16)
                return DecodeStatus::kTruncated;
            ethertype = LoadBe16(frame.data() + 14);
            network = frame.subspan(16);
            break;
        case LinkType::kLinuxSll2:
            if (frame.size() < 20)
                return DecodeStatus::kTruncated;
            ethertype = LoadBe16(frame.data());
            network = frame.subspan(20);
            break;
        case LinkType::kNull:
        case LinkType::kLoop: {
            if (frame.size() < 4)
                return DecodeStatus::kTruncated;
            // The family is in the capturing host's order for kNull and network order for
            // kLoop, but writers disagree in practice: accept either order for both.
            const uint32_t le = detail::LoadLe32(frame.data());
            uint16_t type = EthertypeFromFamily(le);
            if (type == 0)
                type = EthertypeFromFamily(detail::Swap32(le));
            if (type == 0)
                return DecodeStatus::kForeign;
            ethertype = type;
            network = frame.subspan(4);
            break;
        }
        case LinkType::kRaw:
        case LinkType::kIpv4:
            ethertype = EthertypeFromVersion(frame);
            if (ethertype == 0)
                return frame.empty() ? DecodeStatus::kTruncated : DecodeStatus::kForeign;
            network = frame;
            break;
        default:
            return DecodeStatus::kUnsupportedLink;
    }
    if (ethertype == kEtherIpv6)
        return DecodeStatus::kIpv6;
    if (ethertype != kEtherIpv4)
        return DecodeStatus::kForeign;
    return DecodeStatus::kOk;
}

uint16_t OnesComplementSum(std::span<const uint8_t> bytes, uint32_t initial) {
    // 64-bit accumulation of 32-bit big-endian words (RFC 1071 §2: the sum can be computed in
    // any word size and folded); fast enough to check every M8 segment.
    uint64_t sum = initial;
    const uint8_t* p = bytes.data();
    size_t n = bytes.size();
    while (n >= 8) {
        sum += LoadBe32(p);
        sum += LoadBe32(p + 4);
        p += 8;
        n -= 8;
    }
    while (n >= 2) {
        sum += LoadBe16(p);
        p += 2;
        n -= 2;
    }
    if (n == 1)
        sum += static_cast<uint32_t>(p[0]) << 8;
    while (sum >> 16)
        sum = (sum & 0xFFFFu) + (sum >> 16);
    return static_cast<uint16_t>(sum);
}

uint16_t TransportChecksum(uint32_t src_addr,
                           uint32_t dst_addr,
                           uint8_t protocol,
                           std::span<const uint8_t> l4) {
    uint32_t pseudo = (src_addr >> 16) + (src_addr & 0xFFFFu) + (dst_addr >> 16) +
                      (dst_addr & 0xFFFFu) + protocol + static_cast<uint32_t>(l4.size() & 0xFFFFu) +
                      static_cast<uint32_t>(l4.size() >> 16);
    return static_cast<uint16_t>(~OnesComplementSum(l4, pseudo));
}

DecodeStatus DecodeIpv4(std::span<const uint8_t> network, Ipv4Packet& packet) {
    if (network.size() < 20)
        return DecodeStatus::kTruncated;
    const uint8_t* h = network.data();
    if ((h[0] >> 4) != 4)
        return DecodeStatus::kMalformed;
    const size_t ihl = static_cast<size_t>(h[0] & 0x0Fu) * 4;
    if (ihl < 20)
        return DecodeStatus::kMalformed;
    if (network.size() < ihl)
        return DecodeStatus::kTruncated;
    size_t total = LoadBe16(h + 2);
    packet.total_length_zero = false;
    if (total == 0) {
        // TSO/GRO super-frames captured on the host carry IP length 0 (split only after the tap).
        packet.total_length_zero = true;
        total = network.size();
    }
    if (total < ihl)
        return DecodeStatus::kMalformed;
    if (total > network.size())
        return DecodeStatus::kTruncated;
    if (OnesComplementSum(network.first(ihl)) != 0xFFFFu)
        return DecodeStatus::kBadChecksum;
    const uint16_t frag = LoadBe16(h + 6);
    packet.src_addr = LoadBe32(h + 12);
    packet.dst_addr = LoadBe32(h + 16);
    packet.protocol = h[9];
    packet.id = LoadBe16(h + 4);
    packet.more_fragments = (frag & 0x2000u) != 0;
    packet.fragment_offset_bytes = static_cast<uint32_t>(frag & 0x1FFFu) * 8;
    packet.header = network.first(ihl);
    packet.payload = network.subspan(ihl, total - ihl);
    return DecodeStatus::kOk;
}

DecodeStatus DecodeTcp(std::span<const uint8_t> l4, TcpSegment& segment) {
    if (l4.size() < 20)
        return DecodeStatus::kTruncated;
    const uint8_t* h = l4.data();
    const size_t data_offset = static_cast<size_t>(h[12] >> 4) * 4;
    if (data_offset < 20)
        return DecodeStatus::kMalformed;
    if (data_offset > l4.size())
        return DecodeStatus::kTruncated;
    segment.src_port = LoadBe16(h);
    segment.dst_port = LoadBe16(h + 2);
    segment.seq = LoadBe32(h + 4);
    segment.ack = LoadBe32(h + 8);
    segment.flags = h[13];
    segment.payload = l4.subspan(data_offset);
    return DecodeStatus::kOk;
}

DecodeStatus DecodeUdp(std::span<const uint8_t> l4, UdpDatagram& datagram) {
    if (l4.size() < 8)
        return DecodeStatus::kTruncated;
    const uint8_t* h = l4.data();
    const size_t length = LoadBe16(h + 4);
    if (length < 8)
        return DecodeStatus::kMalformed;
    if (length > l4.size())
        return DecodeStatus::kTruncated;
    datagram.src_port = LoadBe16(h);
    datagram.dst_port = LoadBe16(h + 2);
    datagram.payload = l4.subspan(8, length - 8);
    return DecodeStatus::kOk;
}

}  // namespace hatch::capture
