// End-to-end capture reading: writer → file image → reader → reassembly →
// sinks, for every scenario the task lists. Streams are M8-shaped bytes from a fixed seed, so
// each test knows exactly which bytes must come out.
#include "hatch/capture/capture_replay.hpp"

#include <arpa/inet.h>
#include <fcntl.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <signal.h>
#include <spawn.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <future>
#include <thread>

#include <sstream>
#include <tuple>

#include "capture_test_util.hpp"
#include "hatch/capture/pt_record.hpp"

namespace hatch::capture {
namespace {

using test::Collector;
using test::M8Client;
using test::M8Server;
using test::M8Stream;
using test::PtClient;
using test::PtServer;
using test::Replay;

constexpr int64_t kT0 = 1'700'000'000'000'000'000;  // ns; a µs multiple
constexpr int64_t kPacketNs = 928'000;              // ~1077 packets per second

/// An M8 connection: handshake, `packets` packets one Send() each, close.
std::vector<uint8_t> WriteM8(CaptureFileWriter& w, size_t packets, const LinkFraming& link = {}) {
    const std::vector<uint8_t> d = M8Stream(packets);
    TcpStreamWriter tcp(w, M8Client(), M8Server(), link);
    tcp.Open(kT0);
    for (size_t k = 0; k < packets; ++k) {
        tcp.Send(kT0 + static_cast<int64_t>(k + 1) * kPacketNs,
                 std::span<const uint8_t>(d).subspan(k * 6632, 6632));
    }
    tcp.Close(kT0 + static_cast<int64_t>(packets + 1) * kPacketNs);
    return d;
}

class FormatRoundTrip : public ::testing::TestWithParam<std::tuple<FileFormat, bool>> {};

TEST_P(FormatRoundTrip, M8StreamComesBackExactly) {
    CaptureWriterConfig cfg;
    cfg.format = std::get<0>(GetParam());
    cfg.big_endian = std::get<1>(GetParam());
    CaptureFileWriter w = CaptureFileWriter::InMemory(cfg);
    const auto d = WriteM8(w, 20);
    Collector c;
    CaptureStats st;
    const ReplaySummary s = Replay(w.bytes(), c, {}, &st);
    EXPECT_EQ(s.end, ReplayEnd::kEnd);
    EXPECT_TRUE(s.has_m8);
    EXPECT_EQ(c.bytes, d);
    EXPECT_TRUE(c.holes.empty());
    ASSERT_EQ(c.opens.size(), 1u);
    EXPECT_FALSE(c.opens[0].mid_stream);
    EXPECT_EQ(c.opens[0].ends.src_port, 4141);
    ASSERT_EQ(c.closes.size(), 1u);
    EXPECT_FALSE(c.closes[0].reset);
    EXPECT_FALSE(c.closes[0].end_of_capture);  // the FIN was seen
    EXPECT_EQ(st.tcp_bad_checksum, 0u);
    EXPECT_EQ(st.ip_bad_checksum, 0u);
    EXPECT_EQ(st.m8_streams, 1u);
    EXPECT_EQ(s.first_time_ns, kT0);
    EXPECT_EQ(s.last_time_ns, kT0 + 21 * kPacketNs);
}

INSTANTIATE_TEST_SUITE_P(Formats,
                         FormatRoundTrip,
                         ::testing::Combine(::testing::Values(FileFormat::kPcapMicro,
                                                              FileFormat::kPcapNano,
                                                              FileFormat::kPcapng),
                                            ::testing::Bool()));

/// Everything a sink sees, as one comparable transcript.
std::vector<std::string> Transcript(std::span<const uint8_t> image) {
    std::vector<std::string> t;
    const auto line = [&t](std::initializer_list<int64_t> numbers, std::span<const uint8_t> bytes) {
        std::ostringstream os;
        for (int64_t n : numbers)
            os << n << ' ';
        os.write(reinterpret_cast<const char*>(bytes.data()),
                 static_cast<std::streamsize>(bytes.size()));
        t.push_back(os.str());
    };
    CaptureSinks s;
    s.on_m8_stream = [&](const StreamEvent& ev) {
        line({1, static_cast<int>(ev.kind), ev.time_ns, static_cast<int64_t>(ev.missing_bytes)},
             ev.bytes);
    };
    s.on_m8_datagram = [&](const Datagram& d) { line({2, d.time_ns}, d.payload); };
    s.on_modbus = [&](const ModbusExchange& e) {
        std::vector<uint8_t> regs;
        for (uint16_t v : e.registers) {
            regs.push_back(static_cast<uint8_t>(v >> 8));
            regs.push_back(static_cast<uint8_t>(v));
        }
        line({3, e.start_address, e.SampleTimeNs()}, regs);
    };
    CaptureFileReader reader = CaptureFileReader::FromMemory(image);
    CaptureReplayer rp({}, s);
    rp.Run(reader);
    return t;
}

TEST(CaptureReplay, StepHandsOverOneRecordAtATimeForPacing) {
    CaptureFileWriter w = CaptureFileWriter::InMemory();
    const auto d = WriteM8(w, 3);
    CaptureFileReader reader = CaptureFileReader::FromMemory(w.bytes());
    Collector c;
    CaptureReplayer rp({}, c.Sinks());
    uint64_t steps = 0;
    size_t bytes_before = 0;
    while (rp.Step(reader)) {
        ++steps;
        // A frame hands over at most one segment's bytes: a pacer sleeps between steps.
        EXPECT_LE(c.bytes.size() - bytes_before, 1448u);
        bytes_before = c.bytes.size();
    }
    EXPECT_EQ(steps, w.frames_written());
    EXPECT_FALSE(rp.Step(reader));
    EXPECT_TRUE(c.closes.size() == 1u);
    const ReplaySummary s = rp.Finish();
    EXPECT_EQ(rp.Finish().last_time_ns, s.last_time_ns);  // idempotent
    EXPECT_EQ(c.bytes, d);
    EXPECT_EQ(rp.stats().frames, w.frames_written());
    EXPECT_EQ(rp.stats().file.frames, w.frames_written());
}

TEST(CaptureReplay, PcapAndPcapngGiveIdenticalStreams) {
    std::vector<std::vector<std::string>> transcripts;
    for (FileFormat f : {FileFormat::kPcapMicro, FileFormat::kPcapNano, FileFormat::kPcapng}) {
        CaptureWriterConfig cfg;
        cfg.format = f;
        CaptureFileWriter w = CaptureFileWriter::InMemory(cfg);
        WriteM8(w, 5);
        TcpStreamWriter pt(w, PtClient(), PtServer());
        pt.Open(kT0);
        ModbusTcpWriter mb(pt);
        const uint16_t regs[2] = {1234, 5678};
        mb.Read(kT0 + 1000, kT0 + 3000, 1, 3, 100, regs);
        const std::vector<uint8_t> dgram = M8Stream(1, 9);
        WriteUdp(w, kT0 + 5000, M8Server(), M8Client(), dgram, 77);
        transcripts.push_back(Transcript(w.bytes()));
    }
    ASSERT_FALSE(transcripts[0].empty());
    EXPECT_EQ(transcripts[0], transcripts[1]);
    EXPECT_EQ(transcripts[0], transcripts[2]);
}

TEST(CaptureReplay, CaptureStartingMidPacketStartsTheStreamThere) {
    CaptureFileWriter w = CaptureFileWriter::InMemory();
    const auto d = M8Stream(6);
    TcpStreamWriter tcp(w, M8Client(), M8Server());
    // No handshake: the capture begins 10000 bytes into the stream, inside packet 1.
    const uint32_t start = 10000;
    tcp.SkipServerBytes(start);
    tcp.Send(kT0, std::span<const uint8_t>(d).subspan(start));
    Collector c;
    Replay(w.bytes(), c);
    ASSERT_EQ(c.opens.size(), 1u);
    EXPECT_TRUE(c.opens[0].mid_stream);
    EXPECT_EQ(c.bytes, std::vector<uint8_t>(d.begin() + start, d.end()));
}

TEST(CaptureReplay, LostSegmentsBecomeAHoleOfTheirSize) {
    CaptureFileWriter w = CaptureFileWriter::InMemory();
    const auto d = M8Stream(40);
    TcpStreamWriter tcp(w, M8Client(), M8Server());
    tcp.Open(kT0);
    const std::span<const uint8_t> all(d);
    tcp.Send(kT0 + 1, all.first(3 * 6632 + 100));
    tcp.SkipServerBytes(5000);  // the capture dropped these (e.g. a kernel ring overflow)
    // The rest is spread over 2 s, so the 1 s hold bound gives up on the hole mid-capture.
    size_t off = 3 * 6632 + 100 + 5000;
    int64_t t = kT0 + 2;
    while (off < d.size()) {
        const size_t n = std::min<size_t>(6632, d.size() - off);
        tcp.Send(t, all.subspan(off, n));
        off += n;
        t += 60'000'000;
    }
    Collector c;
    CaptureStats st;
    Replay(w.bytes(), c, {}, &st);
    ASSERT_EQ(c.holes.size(), 1u);
    EXPECT_EQ(c.holes[0], 5000u);
    EXPECT_EQ(c.hole_at[0], 3u * 6632 + 100);
    std::vector<uint8_t> expect(d.begin(), d.begin() + 3 * 6632 + 100);
    expect.insert(expect.end(), d.begin() + 3 * 6632 + 5100, d.end());
    EXPECT_EQ(c.bytes, expect);
    EXPECT_EQ(st.m8_tcp.hole_bytes, 5000u);
    EXPECT_EQ(c.closes.size(), 1u);
}

TEST(CaptureReplay, RetransmissionsAndReorderingAreRepaired) {
    CaptureFileWriter w = CaptureFileWriter::InMemory();
    const auto d = M8Stream(3);
    TcpStreamWriter tcp(w, M8Client(), M8Server());
    tcp.Open(kT0);
    const uint32_t base = tcp.server_next_seq();
    const std::span<const uint8_t> all(d);
    // Segments 1448 bytes each, written as 0 2 1 1 3 3(partial) 4 ... with repeats.
    std::vector<size_t> order = {0, 2, 1, 1, 3, 5, 4, 4, 6, 8, 7, 9, 10, 11, 12, 13, 3};
    const size_t segs = (d.size() + 1447) / 1448;
    for (size_t k = 0; k < segs; ++k) {
        if (std::find(order.begin(), order.end(), k) == order.end())
            order.push_back(k);
    }
    int64_t t = kT0;
    for (size_t k : order) {
        if (k >= segs)
            continue;
        const size_t off = k * 1448;
        const size_t n = std::min<size_t>(1448, d.size() - off);
        tcp.WriteSegment(t += 1000, true, base + static_cast<uint32_t>(off), 0x18,
                         all.subspan(off, n));
    }
    // An overlapping resend of bytes 700..2200.
    tcp.WriteSegment(t += 1000, true, base + 700, 0x18, all.subspan(700, 1500));
    Collector c;
    CaptureStats st;
    Replay(w.bytes(), c, {}, &st);
    EXPECT_EQ(c.bytes, d);
    EXPECT_TRUE(c.holes.empty());
    EXPECT_GE(st.m8_tcp.retransmissions, 4u);
    EXPECT_GE(st.m8_tcp.out_of_order, 3u);
}

TEST(CaptureReplay, FileTruncatedInsideAFrameGivesThePrefix) {
    for (FileFormat f : {FileFormat::kPcapNano, FileFormat::kPcapng}) {
        CaptureWriterConfig cfg;
        cfg.format = f;
        CaptureFileWriter w = CaptureFileWriter::InMemory(cfg);
        const auto d = WriteM8(w, 10);
        std::vector<uint8_t> cut(w.bytes().begin(), w.bytes().begin() + static_cast<std::ptrdiff_t>(
                                                                            w.bytes().size() / 2));
        Collector c;
        const ReplaySummary s = Replay(cut, c);
        EXPECT_EQ(s.end, ReplayEnd::kTruncated);
        ASSERT_GT(c.bytes.size(), 20000u);
        EXPECT_LT(c.bytes.size(), d.size());
        EXPECT_TRUE(std::equal(c.bytes.begin(), c.bytes.end(), d.begin()));
        ASSERT_EQ(c.closes.size(), 1u);  // Finish closes the stream the file cut off
        EXPECT_TRUE(c.closes[0].end_of_capture);
        EXPECT_NE(s.Describe({}).find("truncated"), std::string::npos);
    }
}

TEST(CaptureReplay, ForeignTrafficOnlySaysThereIsNoM8) {
    CaptureFileWriter w = CaptureFileWriter::InMemory();
    std::vector<uint8_t> arp(42, 0);
    std::fill(arp.begin(), arp.begin() + 6, 0xFF);
    arp[12] = 0x08;
    arp[13] = 0x06;
    w.WriteFrame(kT0, arp);
    std::vector<uint8_t> lldp(60, 0);
    lldp[0] = 0x01;
    lldp[1] = 0x80;
    lldp[2] = 0xC2;
    lldp[5] = 0x0E;
    lldp[12] = 0x88;
    lldp[13] = 0xCC;
    w.WriteFrame(kT0 + 1, lldp);
    const Endpoint dhcp_client{0, 68, {2, 0, 0, 0, 0, 9}};
    const Endpoint broadcast{0xFFFFFFFFu, 67, {0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF}};
    WriteUdp(w, kT0 + 2, dhcp_client, broadcast, std::vector<uint8_t>(300, 0), 1);
    TcpStreamWriter web(w, {Ipv4(10, 0, 0, 1), 40001, {}}, {Ipv4(10, 0, 0, 9), 80, {}});
    web.Open(kT0 + 3);
    web.Send(kT0 + 4, std::vector<uint8_t>(5000, 'x'));
    Collector c;
    CaptureStats st;
    const ReplaySummary s = Replay(w.bytes(), c, {}, &st);
    EXPECT_EQ(s.end, ReplayEnd::kEnd);
    EXPECT_FALSE(s.has_m8);
    EXPECT_TRUE(c.bytes.empty());
    EXPECT_TRUE(c.opens.empty());
    EXPECT_EQ(st.foreign, 2u);
    EXPECT_EQ(st.udp_other, 1u);
    EXPECT_GT(st.tcp_other, 0u);
    const std::string why = s.Describe({});
    EXPECT_NE(why.find("no M8 traffic"), std::string::npos) << why;
    EXPECT_NE(why.find("4141"), std::string::npos) << why;
}

struct LinkCase {
    const char* name;
    LinkFraming link;
};
class ReplayLinks : public ::testing::TestWithParam<LinkCase> {};

TEST_P(ReplayLinks, StreamIsTheSameOnEveryLinkType) {
    CaptureWriterConfig cfg;
    cfg.link_type = GetParam().link.link_type;
    CaptureFileWriter w = CaptureFileWriter::InMemory(cfg);
    const auto d = WriteM8(w, 4, GetParam().link);
    Collector c;
    Replay(w.bytes(), c);
    EXPECT_EQ(c.bytes, d);
    EXPECT_TRUE(c.holes.empty());
}

INSTANTIATE_TEST_SUITE_P(Links,
                         ReplayLinks,
                         ::testing::Values(LinkCase{"vlan", {LinkType::kEthernet, {7}}},
                                           LinkCase{"qinq", {LinkType::kEthernet, {100, 7}}},
                                           LinkCase{"sll", {LinkType::kLinuxSll, {}}},
                                           LinkCase{"sll2", {LinkType::kLinuxSll2, {}}},
                                           LinkCase{"null", {LinkType::kNull, {}}},
                                           LinkCase{"loop", {LinkType::kLoop, {}}},
                                           LinkCase{"raw", {LinkType::kRaw, {}}}),
                         [](const ::testing::TestParamInfo<LinkCase>& p) {
                             return std::string(p.param.name);
                         });

TEST(CaptureReplay, MixedLinkTypeInterfacesInOnePcapng) {
    CaptureFileWriter w = CaptureFileWriter::InMemory();
    const uint32_t sll2 = w.AddInterface(LinkType::kLinuxSll2);
    const auto d = M8Stream(4);
    TcpStreamWriter tcp(w, M8Client(), M8Server());
    tcp.Open(kT0);
    tcp.Send(kT0 + 1, std::span<const uint8_t>(d).first(10000));
    tcp.interface_id = sll2;  // the rest was captured on `any`
    // TcpStreamWriter frames for Ethernet; a second writer frames for SLL2 at the same seq.
    TcpStreamWriter tail(w, M8Client(), M8Server(), {LinkType::kLinuxSll2, {}});
    tail.interface_id = sll2;
    tail.SkipServerBytes(10000);
    tail.Send(kT0 + 2, std::span<const uint8_t>(d).subspan(10000));
    Collector c;
    Replay(w.bytes(), c);
    EXPECT_EQ(c.bytes, d);
}

TEST(CaptureReplay, UdpDatagramsAreReassembledAndHandedOverWhole) {
    CaptureFileWriter w = CaptureFileWriter::InMemory();
    const auto d = M8Stream(3);
    const std::span<const uint8_t> all(d);
    for (uint16_t k = 0; k < 3; ++k) {
        WriteUdp(w, kT0 + k * kPacketNs, M8Server(), M8Client(), all.subspan(k * 6632u, 6632), k,
                 1500);
    }
    // A datagram that lost a fragment: times out, is counted, never handed over.
    CaptureFileWriter partial = CaptureFileWriter::InMemory();
    WriteUdp(partial, 0, M8Server(), M8Client(), all.first(6632), 99, 1500);
    CaptureRecord r;
    CaptureFileReader pr = CaptureFileReader::FromMemory(partial.bytes());
    int n = 0;
    while (pr.Next(r) == ReadStatus::kRecord) {
        if (n++ != 2)
            w.WriteFrame(kT0 + 4 * kPacketNs, r.data);
    }
    w.WriteFrame(kT0 + 4'000'000'000,
                 BuildFrame({}, {}, {}, BuildIpv4(1, 2, 1, 5, 0, {})));  // ICMP-ish
    Collector c;
    CaptureStats st;
    Replay(w.bytes(), c, {}, &st);
    ASSERT_EQ(c.datagrams.size(), 3u);
    for (size_t k = 0; k < 3; ++k) {
        EXPECT_TRUE(std::equal(c.datagrams[k].begin(), c.datagrams[k].end(),
                               d.begin() + static_cast<std::ptrdiff_t>(k * 6632)));
        EXPECT_EQ(c.datagrams[k].size(), 6632u);
    }
    EXPECT_EQ(st.defrag.reassembled, 3u);
    EXPECT_EQ(st.defrag.timed_out, 1u);
    EXPECT_EQ(st.ip_other_protocol, 1u);
    EXPECT_EQ(st.udp_bad_checksum, 0u);
}

TEST(CaptureReplay, ModbusExchangesFromBothDirections) {
    CaptureFileWriter w = CaptureFileWriter::InMemory();
    TcpWriterConfig tc;
    tc.mss = 5;  // every ADU split over several segments
    TcpStreamWriter pt(w, PtClient(), PtServer(), {}, tc);
    pt.Open(kT0);
    ModbusTcpWriter mb(pt);
    const uint16_t angles[4] = {100, 200, 300, 400};
    mb.Read(kT0 + 1'000'000, kT0 + 3'000'000, 1, 3, 0x10, angles);
    mb.ReadException(kT0 + 4'000'000, kT0 + 5'000'000, 1, 4, 0x99, 2, 0x02);
    const uint16_t target[2] = {0x0102, 0x0304};
    mb.WriteMultiple(kT0 + 6'000'000, kT0 + 7'000'000, 1, 0x40, target);
    uint8_t req[5] = {3, 0, 0, 0, 1};
    mb.Request(kT0 + 8'000'000, 500, 1, req);  // never answered
    const uint8_t stray[4] = {3, 2, 0, 0};
    mb.Response(kT0 + 9'000'000, 600, 1, stray);  // answers nothing
    Collector c;
    CaptureStats st;
    const ReplaySummary s = Replay(w.bytes(), c, {}, &st);
    EXPECT_TRUE(s.has_modbus);
    EXPECT_FALSE(s.has_m8);
    ASSERT_EQ(c.exchanges.size(), 3u);
    EXPECT_EQ(c.exchanges[0].function_code, 3);
    EXPECT_EQ(c.exchanges[0].start_address, 0x10);
    EXPECT_EQ(c.exchanges[0].registers, (std::vector<uint16_t>{100, 200, 300, 400}));
    EXPECT_EQ(c.exchanges[0].SampleTimeNs(), kT0 + 2'000'000);
    EXPECT_EQ(c.exchanges[0].source, ModbusExchange::Source::kModbusTcp);
    EXPECT_EQ(c.exchanges[1].exception_code, 2);
    EXPECT_EQ(c.exchanges[1].function_code, 4);
    EXPECT_EQ(c.exchanges[2].function_code, 16);
    EXPECT_EQ(c.exchanges[2].registers, (std::vector<uint16_t>{0x0102, 0x0304}));
    EXPECT_EQ(st.modbus.unmatched_requests, 1u);
    EXPECT_EQ(st.modbus.unmatched_responses, 1u);
    EXPECT_EQ(st.modbus.exceptions, 1u);
    EXPECT_EQ(st.modbus_connections, 1u);
}

TEST(CaptureReplay, SerialPtRecordsComeBackAsExchanges) {
    CaptureFileWriter w = CaptureFileWriter::InMemory();
    ModbusExchange ex;
    ex.unit_id = 2;
    ex.function_code = 4;
    ex.start_address = 7;
    ex.quantity = 3;
    ex.registers = {65535, 0, 42};
    ex.request_time_ns = kT0;
    ex.response_time_ns = kT0 + 4'000'001;
    ASSERT_TRUE(w.WritePtRecord(ex));
    ASSERT_TRUE(w.WriteCustom(kPtRecordPen, std::vector<uint8_t>{1, 2, 3}));  // ours, but bad
    ASSERT_TRUE(w.WriteCustom(99, std::vector<uint8_t>{1, 2, 3}));            // someone else's
    Collector c;
    CaptureStats st;
    const ReplaySummary s = Replay(w.bytes(), c, {}, &st);
    ASSERT_EQ(c.exchanges.size(), 1u);
    const ModbusExchange& got = c.exchanges[0];
    EXPECT_EQ(got.source, ModbusExchange::Source::kSerialRecord);
    EXPECT_EQ(got.unit_id, 2);
    EXPECT_EQ(got.function_code, 4);
    EXPECT_EQ(got.start_address, 7);
    EXPECT_EQ(got.quantity, 3);
    EXPECT_EQ(got.registers, ex.registers);
    EXPECT_EQ(got.request_time_ns, ex.request_time_ns);
    EXPECT_EQ(got.response_time_ns, ex.response_time_ns);
    EXPECT_TRUE(s.has_modbus);
    EXPECT_EQ(st.pt_records_bad, 1u);
    EXPECT_EQ(st.custom_other, 1u);
    // Classic pcap cannot carry custom blocks: the writer says so.
    CaptureWriterConfig pcap;
    pcap.format = FileFormat::kPcapNano;
    CaptureFileWriter pw = CaptureFileWriter::InMemory(pcap);
    EXPECT_FALSE(pw.WritePtRecord(ex));
}

TEST(CaptureReplay, M8OnAnotherPortIsFoundByItsSignature) {
    CaptureFileWriter w = CaptureFileWriter::InMemory();
    const auto d = M8Stream(5);
    Endpoint server = M8Server();
    server.port = 9000;
    TcpStreamWriter tcp(w, M8Client(), server);
    tcp.Open(kT0);
    tcp.Send(kT0 + 1, d);
    // The same on another connection that starts mid-packet.
    Endpoint server2 = server;
    server2.port = 9001;
    TcpStreamWriter late(w, M8Client(), server2);
    late.SkipServerBytes(100);
    late.Send(kT0 + 2, std::span<const uint8_t>(d).subspan(100));
    Collector c;
    CaptureStats st;
    const ReplaySummary s = Replay(w.bytes(), c, {}, &st);
    EXPECT_TRUE(s.has_m8);
    EXPECT_EQ(st.m8_streams_auto, 2u);
    ASSERT_EQ(c.opens.size(), 2u);
    EXPECT_FALSE(c.opens[0].mid_stream);
    EXPECT_TRUE(c.opens[1].mid_stream);
    std::vector<uint8_t> expect = d;
    expect.insert(expect.end(), d.begin() + 6632, d.end());  // the late one starts at packet 1
    EXPECT_EQ(c.bytes, expect);

    CaptureReplayConfig off;
    off.select.m8_auto_detect = false;
    Collector none;
    EXPECT_FALSE(Replay(w.bytes(), none, off).has_m8);
}

TEST(CaptureReplay, FramesCutBySnaplenAreCountedAndBecomeHoles) {
    CaptureWriterConfig cfg;
    cfg.snaplen = 1000;  // shorter than the 1514-byte M8 frames
    CaptureFileWriter w = CaptureFileWriter::InMemory(cfg);
    const auto d = WriteM8(w, 2);
    Collector c;
    CaptureStats st;
    Replay(w.bytes(), c, {}, &st);
    EXPECT_GT(st.frames_truncated, 0u);
    // Only the short last segment of each write fits in 1000 bytes; the rest are holes.
    EXPECT_FALSE(c.holes.empty());
    uint64_t missing = 0;
    for (uint64_t h : c.holes)
        missing += h;
    EXPECT_EQ(missing + c.bytes.size(), d.size());
}

TEST(CaptureReplay, ChecksumErrorsCountedTcpKeptIpDropped) {
    CaptureFileWriter clean = CaptureFileWriter::InMemory();
    const auto d = WriteM8(clean, 2);
    // Corrupt one TCP checksum (offload) and one IPv4 header checksum (real damage).
    CaptureFileWriter w = CaptureFileWriter::InMemory();
    CaptureFileReader r = CaptureFileReader::FromMemory(clean.bytes());
    CaptureRecord rec;
    int n = 0;
    while (r.Next(rec) == ReadStatus::kRecord) {
        std::vector<uint8_t> f(rec.data.begin(), rec.data.end());
        if (f.size() > 1000) {
            ++n;
            if (n == 2)
                f[14 + 20 + 16] ^= 0xFF;  // TCP checksum
            if (n == 4)
                f[14 + 10] ^= 0xFF;  // IPv4 header checksum
        }
        w.WriteFrame(rec.time_ns, f);
    }
    Collector c;
    CaptureStats st;
    Replay(w.bytes(), c, {}, &st);
    EXPECT_EQ(st.tcp_bad_checksum, 1u);
    EXPECT_EQ(st.ip_bad_checksum, 1u);
    ASSERT_EQ(c.holes.size(), 1u);
    EXPECT_EQ(c.holes[0], 1448u);
    EXPECT_EQ(c.bytes.size(), d.size() - 1448);
}

TEST(CaptureReplay, ManyConnectionsStayWithinTheFlowBound) {
    CaptureFileWriter w = CaptureFileWriter::InMemory();
    const auto d = M8Stream(1);
    for (uint16_t k = 0; k < 40; ++k) {
        Endpoint client = M8Client();
        client.port = static_cast<uint16_t>(30000 + k);
        TcpStreamWriter tcp(w, client, M8Server());
        tcp.Open(kT0 + k * 10);
        tcp.Send(kT0 + k * 10 + 1, d);  // never closed: the table must evict
    }
    CaptureReplayConfig cfg;
    cfg.max_flows = 8;
    Collector c;
    CaptureStats st;
    Replay(w.bytes(), c, cfg, &st);
    EXPECT_EQ(c.opens.size(), 40u);
    EXPECT_EQ(c.closes.size(), 40u);
    EXPECT_EQ(c.bytes.size(), 40u * d.size());
    EXPECT_GE(st.flows_evicted, 30u);
    CaptureReplayConfig zero;
    zero.max_flows = 0;
    EXPECT_THROW(CaptureReplayer(zero, {}), std::invalid_argument);
}

// ---------------------------------------------------------------- a capture made by tcpdump

/// A loopback TCP server on an ephemeral port that sends `data` to its first client and closes.
struct TinyServer {
    int fd = -1;
    uint16_t port = 0;
    std::future<bool> done;

    explicit TinyServer(const std::vector<uint8_t>& data) {
        fd = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
        sockaddr_in a{};
        a.sin_family = AF_INET;
        a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
        socklen_t len = sizeof a;
        if (fd < 0 || ::bind(fd, reinterpret_cast<sockaddr*>(&a), len) != 0 ||
            ::listen(fd, 1) != 0 || ::getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len) != 0) {
            return;
        }
        port = ntohs(a.sin_port);
        done = std::async(std::launch::async, [this, &data] {
            const int c = ::accept(fd, nullptr, nullptr);
            if (c < 0)
                return false;
            size_t off = 0;
            while (off < data.size()) {
                const ssize_t n = ::send(c, data.data() + off,
                                         std::min<size_t>(data.size() - off, 20000), MSG_NOSIGNAL);
                if (n <= 0)
                    break;
                off += static_cast<size_t>(n);
            }
            ::close(c);
            return off == data.size();
        });
    }
    ~TinyServer() {
        if (fd >= 0)
            ::shutdown(fd, SHUT_RDWR);
        if (done.valid())
            done.wait_for(std::chrono::seconds(10));
        if (fd >= 0)
            ::close(fd);
    }
};

std::vector<uint8_t> ReceiveAll(uint16_t port) {
    std::vector<uint8_t> got;
    const int s = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    a.sin_port = htons(port);
    if (::connect(s, reinterpret_cast<sockaddr*>(&a), sizeof a) == 0) {
        uint8_t buf[65536];
        ssize_t n = 0;
        while ((n = ::recv(s, buf, sizeof buf, 0)) > 0)
            got.insert(got.end(), buf, buf + n);
    }
    ::close(s);
    return got;
}

void SendProbe(uint16_t port) {
    const int s = ::socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    a.sin_port = htons(port);
    const uint8_t probe[4] = {'p', 'r', 'o', 'b'};
    (void)::sendto(s, probe, sizeof probe, 0, reinterpret_cast<sockaddr*>(&a), sizeof a);
    ::close(s);
}

/// Replays whatever the file holds so far.
Collector ReplayFile(const std::string& path, uint16_t port, CaptureStats* st = nullptr) {
    Collector c;
    CaptureReplayConfig cfg;
    cfg.select.m8_tcp_port = port;
    cfg.select.m8_udp_port = port;
    CaptureFileReader reader = CaptureFileReader::Open(path);
    CaptureReplayer rp(cfg, c.Sinks());
    rp.Run(reader);
    if (st != nullptr)
        *st = rp.stats();
    return c;
}

/// Polls `ready` every 20 ms until it holds or `timeout` passes (a condition wait on a file
/// another process writes: there is nothing to block on).
template <typename F>
bool PollUntil(F ready, std::chrono::seconds timeout) {
    const auto end = std::chrono::steady_clock::now() + timeout;
    while (std::chrono::steady_clock::now() < end) {
        if (ready())
            return true;
        std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    return ready();
}

TEST(CaptureReplayTcpdump, LoopbackCaptureByTcpdumpReadsBackExactly) {
    if (std::system("command -v tcpdump >/dev/null 2>&1") != 0)
        GTEST_SKIP() << "no tcpdump";
    const std::vector<uint8_t> data = M8Stream(60);  // ~400 kB
    TinyServer server(data);
    ASSERT_NE(server.port, 0);
    test::TempPath file(".pcap");
    const std::string port = std::to_string(server.port);
    std::vector<std::string> args = {"tcpdump", "-i", "lo",      "-U",   "-n", "-Z",
                                     "root",    "-w", file.path, "port", port};
    std::vector<char*> argv;
    for (auto& a : args)
        argv.push_back(a.data());
    argv.push_back(nullptr);
    posix_spawn_file_actions_t fa;
    posix_spawn_file_actions_init(&fa);
    posix_spawn_file_actions_addopen(&fa, 1, "/dev/null", O_WRONLY, 0);
    posix_spawn_file_actions_addopen(&fa, 2, "/dev/null", O_WRONLY, 0);
    pid_t pid = -1;
    const int rc = posix_spawnp(&pid, "tcpdump", &fa, nullptr, argv.data(), environ);
    posix_spawn_file_actions_destroy(&fa);
    ASSERT_EQ(rc, 0);
    const auto alive = [pid] { return ::waitpid(pid, nullptr, WNOHANG) == 0; };
    // Capturing once a probe datagram to the port shows up in the file.
    const bool capturing = PollUntil(
        [&] {
            if (!alive())
                return true;
            struct stat sb {};
            if (::stat(file.path.c_str(), &sb) != 0 || sb.st_size < 24)
                return false;
            SendProbe(server.port);
            return !ReplayFile(file.path, server.port).datagrams.empty();
        },
        std::chrono::seconds(15));
    if (!alive())
        GTEST_SKIP() << "tcpdump exited (no permission to capture on lo?)";
    if (!capturing) {
        ::kill(pid, SIGINT);
        ::waitpid(pid, nullptr, 0);
        GTEST_SKIP() << "tcpdump never captured the probe";
    }
    const std::vector<uint8_t> received = ReceiveAll(server.port);
    ASSERT_EQ(received, data);
    // Wait until tcpdump has written the server's FIN, then stop it by its PID.
    const bool complete = PollUntil(
        [&] {
            const Collector c = ReplayFile(file.path, server.port);
            return !c.closes.empty() && !c.closes[0].end_of_capture;
        },
        std::chrono::seconds(15));
    ::kill(pid, SIGINT);
    int status = 0;
    ::waitpid(pid, &status, 0);
    ASSERT_TRUE(complete);

    CaptureStats st;
    const Collector c = ReplayFile(file.path, server.port, &st);
    ASSERT_EQ(c.opens.size(), 1u);
    EXPECT_FALSE(c.opens[0].mid_stream);
    EXPECT_EQ(c.bytes.size(), data.size());
    EXPECT_TRUE(c.bytes == data);  // (not EXPECT_EQ: 400 kB would be printed)
    EXPECT_TRUE(c.holes.empty());
    EXPECT_EQ(st.frames_truncated, 0u)
        << st.frames << " frames, " << st.m8_tcp.retransmissions << " retransmissions, "
        << st.m8_tcp.out_of_order << " out of order, " << st.tcp_bad_checksum << " bad sums";
    EXPECT_EQ(st.m8_streams, 1u);
}

}  // namespace
}  // namespace hatch::capture
