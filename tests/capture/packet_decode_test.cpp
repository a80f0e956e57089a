// Link, IPv4, TCP and UDP decoding against hand-computed headers.
#include "hatch/capture/packet_decode.hpp"

#include <gtest/gtest.h>

#include "hatch/capture/capture_writer.hpp"

namespace hatch::capture {
namespace {

// The textbook IPv4 header (Wikipedia "Internet checksum" example): checksum 0xB861.
const std::vector<uint8_t> kExampleIpHeader = {0x45, 0x00, 0x00, 0x73, 0x00, 0x00, 0x40,
                                               0x00, 0x40, 0x11, 0xB8, 0x61, 0xC0, 0xA8,
                                               0x00, 0x01, 0xC0, 0xA8, 0x00, 0xC7};

TEST(Checksum, TextbookIpv4HeaderSumsToAllOnes) {
    EXPECT_EQ(OnesComplementSum(kExampleIpHeader), 0xFFFF);
    std::vector<uint8_t> zeroed = kExampleIpHeader;
    zeroed[10] = zeroed[11] = 0;
    EXPECT_EQ(static_cast<uint16_t>(~OnesComplementSum(zeroed)), 0xB861);
    // Odd length: the last byte counts as the high byte of a word (RFC 1071).
    const std::vector<uint8_t> odd = {0x01, 0x02, 0x03};
    EXPECT_EQ(OnesComplementSum(odd), 0x0102 + 0x0300);
}

TEST(Checksum, BuiltPacketsVerify) {
    const Endpoint a{Ipv4(10, 0, 0, 1), 1234, {}}, b{Ipv4(10, 0, 0, 2), 4141, {}};
    const std::vector<uint8_t> payload = {1, 2, 3, 4, 5, 6, 7};
    const auto tcp = BuildTcp(a, b, 0x12345678, 0x9ABCDEF0, 0x18, 1000, payload);
    EXPECT_EQ(TransportChecksum(a.addr, b.addr, 6, tcp), 0);
    const auto udp = BuildUdp(a, b, payload);
    EXPECT_EQ(TransportChecksum(a.addr, b.addr, 17, udp), 0);
    auto broken = tcp;
    broken.back() ^= 1;
    EXPECT_NE(TransportChecksum(a.addr, b.addr, 6, broken), 0);
    const auto ip = BuildIpv4(a.addr, b.addr, 6, 7, 0x4000, tcp);
    EXPECT_EQ(OnesComplementSum(std::span<const uint8_t>(ip).first(20)), 0xFFFF);
}

/// Recomputes the IPv4 header checksum of a hand-edited header of `ihl_bytes`.
void SetHeaderChecksum(std::vector<uint8_t>& ip, size_t ihl_bytes) {
    ip[10] = ip[11] = 0;
    const auto sum =
        static_cast<uint16_t>(~OnesComplementSum(std::span<const uint8_t>(ip).first(ihl_bytes)));
    ip[10] = static_cast<uint8_t>(sum >> 8);
    ip[11] = static_cast<uint8_t>(sum);
}

std::vector<uint8_t> SampleIp() {
    const Endpoint a{Ipv4(192, 168, 1, 10), 4141, {}}, b{Ipv4(192, 168, 1, 2), 50000, {}};
    const std::vector<uint8_t> payload = {0x75, 0xBD, 0x7E, 0x97};
    return BuildIpv4(a.addr, b.addr, 6, 42, 0x4000, BuildTcp(a, b, 1, 1, 0x18, 100, payload));
}

struct LinkCase {
    const char* name;
    LinkFraming link;
};

class LinkDecode : public ::testing::TestWithParam<LinkCase> {};

TEST_P(LinkDecode, FindsTheIpv4PacketAndTrimsPadding) {
    const std::vector<uint8_t> ip = SampleIp();
    const MacAddress mac{1, 2, 3, 4, 5, 6};
    const std::vector<uint8_t> frame = BuildFrame(GetParam().link, mac, mac, ip);
    std::span<const uint8_t> network;
    uint16_t ethertype = 0;
    ASSERT_EQ(
        DecodeLink(static_cast<uint32_t>(GetParam().link.link_type), frame, network, ethertype),
        DecodeStatus::kOk);
    EXPECT_EQ(ethertype, 0x0800);
    Ipv4Packet pkt;
    ASSERT_EQ(DecodeIpv4(network, pkt), DecodeStatus::kOk);
    EXPECT_EQ(pkt.src_addr, Ipv4(192, 168, 1, 10));
    EXPECT_EQ(pkt.protocol, 6);
    EXPECT_EQ(pkt.id, 42);
    EXPECT_FALSE(pkt.IsFragment());
    ASSERT_EQ(pkt.payload.size(), 24u);  // Ethernet's padding to 60 bytes is not payload
    TcpSegment seg;
    ASSERT_EQ(DecodeTcp(pkt.payload, seg), DecodeStatus::kOk);
    EXPECT_EQ(seg.src_port, 4141);
    EXPECT_EQ(seg.payload.size(), 4u);
    EXPECT_EQ(seg.payload[0], 0x75);
}

INSTANTIATE_TEST_SUITE_P(Links,
                         LinkDecode,
                         ::testing::Values(LinkCase{"ethernet", {LinkType::kEthernet, {}}},
                                           LinkCase{"vlan", {LinkType::kEthernet, {100}}},
                                           LinkCase{"qinq", {LinkType::kEthernet, {10, 20}}},
                                           LinkCase{"triple", {LinkType::kEthernet, {1, 2, 3}}},
                                           LinkCase{"sll", {LinkType::kLinuxSll, {}}},
                                           LinkCase{"sll2", {LinkType::kLinuxSll2, {}}},
                                           LinkCase{"null", {LinkType::kNull, {}}},
                                           LinkCase{"loop", {LinkType::kLoop, {}}},
                                           LinkCase{"raw", {LinkType::kRaw, {}}},
                                           LinkCase{"ipv4", {LinkType::kIpv4, {}}}),
                         [](const ::testing::TestParamInfo<LinkCase>& p) {
                             return std::string(p.param.name);
                         });

TEST(LinkDecodeOther, ForeignIpv6TruncatedUnsupported) {
    std::span<const uint8_t> network;
    uint16_t et = 0;
    // ARP over Ethernet.
    std::vector<uint8_t> arp(42, 0);
    arp[12] = 0x08;
    arp[13] = 0x06;
    EXPECT_EQ(DecodeLink(1, arp, network, et), DecodeStatus::kForeign);
    // LLDP.
    std::vector<uint8_t> lldp(60, 0);
    lldp[12] = 0x88;
    lldp[13] = 0xCC;
    EXPECT_EQ(DecodeLink(1, lldp, network, et), DecodeStatus::kForeign);
    // 802.3 length field (LLC, e.g. STP).
    std::vector<uint8_t> llc(60, 0);
    llc[13] = 0x26;
    EXPECT_EQ(DecodeLink(1, llc, network, et), DecodeStatus::kForeign);
    // IPv6 on Ethernet, on BSD loopback (family 24 and 30), on raw.
    std::vector<uint8_t> v6(60, 0);
    v6[12] = 0x86;
    v6[13] = 0xDD;
    EXPECT_EQ(DecodeLink(1, v6, network, et), DecodeStatus::kIpv6);
    const std::vector<uint8_t> null6 = {24, 0, 0, 0, 0x60, 0, 0, 0};
    EXPECT_EQ(DecodeLink(0, null6, network, et), DecodeStatus::kIpv6);
    const std::vector<uint8_t> loop6 = {0, 0, 0, 30, 0x60, 0, 0, 0};
    EXPECT_EQ(DecodeLink(108, loop6, network, et), DecodeStatus::kIpv6);
    const std::vector<uint8_t> raw6 = {0x60, 0, 0, 0};
    EXPECT_EQ(DecodeLink(101, raw6, network, et), DecodeStatus::kIpv6);
    // A VLAN tag cut in the middle; a header shorter than its link type's.
    const std::vector<uint8_t> cut = {0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0x81, 0x00, 0};
    EXPECT_EQ(DecodeLink(1, cut, network, et), DecodeStatus::kTruncated);
    EXPECT_EQ(DecodeLink(113, std::vector<uint8_t>(15, 0), network, et), DecodeStatus::kTruncated);
    EXPECT_EQ(DecodeLink(276, std::vector<uint8_t>(19, 0), network, et), DecodeStatus::kTruncated);
    EXPECT_EQ(DecodeLink(147, arp, network, et), DecodeStatus::kUnsupportedLink);
}

TEST(Ipv4Decode, RejectsWhatCannotBeRight) {
    Ipv4Packet pkt;
    std::vector<uint8_t> ip = SampleIp();
    EXPECT_EQ(DecodeIpv4(std::span<const uint8_t>(ip).first(19), pkt), DecodeStatus::kTruncated);
    auto bad_sum = ip;
    bad_sum[8] ^= 0x01;  // TTL changed, checksum not
    EXPECT_EQ(DecodeIpv4(bad_sum, pkt), DecodeStatus::kBadChecksum);
    auto short_ihl = ip;
    short_ihl[0] = 0x44;
    EXPECT_EQ(DecodeIpv4(short_ihl, pkt), DecodeStatus::kMalformed);
    auto long_total = ip;
    long_total[3] = static_cast<uint8_t>(long_total[3] + 1);  // one byte more than captured
    EXPECT_EQ(DecodeIpv4(long_total, pkt), DecodeStatus::kTruncated);
    // TSO/GRO: total length 0 means "the rest of the frame" (checksum recomputed here).
    auto zero = ip;
    zero[2] = zero[3] = 0;
    SetHeaderChecksum(zero, 20);
    ASSERT_EQ(DecodeIpv4(zero, pkt), DecodeStatus::kOk);
    EXPECT_TRUE(pkt.total_length_zero);
    EXPECT_EQ(pkt.payload.size(), ip.size() - 20);
}

TEST(Ipv4Decode, OptionsAreSkippedByTheHeaderLength) {
    // IHL 6: one 4-byte option (NOP NOP NOP EOL) before a 4-byte payload.
    std::vector<uint8_t> ip = {0x46, 0, 0,  28, 0, 1, 0, 0, 64, 17, 0,    0,    10,   0,
                               0,    1, 10, 0,  0, 2, 1, 1, 1,  0,  0xAA, 0xBB, 0xCC, 0xDD};
    SetHeaderChecksum(ip, 24);
    Ipv4Packet pkt;
    ASSERT_EQ(DecodeIpv4(ip, pkt), DecodeStatus::kOk);
    EXPECT_EQ(pkt.header.size(), 24u);
    ASSERT_EQ(pkt.payload.size(), 4u);
    EXPECT_EQ(pkt.payload[0], 0xAA);
    // Fragment fields: MF and an offset of 3 units = 24 bytes.
    ip[6] = 0x20;
    ip[7] = 3;
    SetHeaderChecksum(ip, 24);
    ASSERT_EQ(DecodeIpv4(ip, pkt), DecodeStatus::kOk);
    EXPECT_TRUE(pkt.more_fragments);
    EXPECT_EQ(pkt.fragment_offset_bytes, 24u);
}

TEST(TransportDecode, TcpAndUdpBounds) {
    TcpSegment seg;
    std::vector<uint8_t> tcp(20, 0);
    tcp[12] = 0x40;  // data offset 4 words: below the minimum
    EXPECT_EQ(DecodeTcp(tcp, seg), DecodeStatus::kMalformed);
    tcp[12] = 0xF0;  // 60 bytes of header in a 20-byte segment
    EXPECT_EQ(DecodeTcp(tcp, seg), DecodeStatus::kTruncated);
    EXPECT_EQ(DecodeTcp(std::span<const uint8_t>(tcp).first(19), seg), DecodeStatus::kTruncated);
    UdpDatagram d;
    std::vector<uint8_t> udp = {0, 1, 0, 2, 0, 12, 0, 0, 9, 9, 9, 9, 7, 7};  // 2 bytes of trailer
    ASSERT_EQ(DecodeUdp(udp, d), DecodeStatus::kOk);
    EXPECT_EQ(d.payload.size(), 4u);
    udp[5] = 20;
    EXPECT_EQ(DecodeUdp(udp, d), DecodeStatus::kTruncated);
    udp[5] = 7;
    EXPECT_EQ(DecodeUdp(udp, d), DecodeStatus::kMalformed);
}

}  // namespace
}  // namespace hatch::capture
