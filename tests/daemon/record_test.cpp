// `hatchd record`'s Recorder: what it writes is read back through the capture reader and the
// replayer with replay's own flow selection (CaptureConfigFrom), and compared with what was
// handed to it: the M8 bytes of every connection at their receive times, the PT reads with the
// poller's request and response times (Modbus/TCP or serial PT records), the flows labelled from
// the config, and what it does with a path it cannot create.
#include "record.hpp"

#include "config.hpp"
#include "hatch/capture/capture_replay.hpp"
#include "hatch/capture/file_reader.hpp"
#include "replay.hpp"

#include "../capture/capture_test_util.hpp"
#include "test_dir.hpp"

#include <gtest/gtest.h>

#include <unistd.h>

#include <cerrno>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <optional>
#include <set>
#include <span>
#include <stdexcept>
#include <string>
#include <vector>

namespace hatch::daemon {
namespace {

namespace fs = std::filesystem;
using capture::Ipv4;
using capture::ModbusExchange;
using capture::StreamEvent;

constexpr std::size_t kPacketBytes = 6632;  // one M8 packet (docs/m8-wire.md "Type 0x00")

// A folder of the test's own (test_dir.hpp).
struct TestDir : ::hatch::test::TestDir {
    TestDir() : ::hatch::test::TestDir("hatchd_record_") {}
};

// `count` distinct M8-shaped packets (signature and size first, seeded bytes after).
std::vector<std::vector<uint8_t>> Packets(std::size_t count, uint32_t seed) {
    const std::vector<uint8_t> stream = capture::test::M8Stream(count, seed);
    std::vector<std::vector<uint8_t>> out;
    for (std::size_t k = 0; k < count; ++k) {
        const auto first = stream.begin() + static_cast<std::ptrdiff_t>(k * kPacketBytes);
        out.emplace_back(first, first + static_cast<std::ptrdiff_t>(kPacketBytes));
    }
    return out;
}

// One TCP direction of M8 bytes as the replayer reassembled it.
struct M8Stream {
    StreamEvent open;
    std::optional<StreamEvent> close;
    std::vector<uint8_t> bytes;
    std::vector<int64_t> byte_time_ns;  // the capture time each byte arrived with
    uint64_t holes = 0;
};

struct Datagram {
    int64_t time_ns = 0;
    capture::FlowEnds ends;
    std::vector<uint8_t> payload;
};

// Everything a recording holds, as replay reads it.
struct ReadBack {
    capture::ReadStatus file_end = capture::ReadStatus::kRecord;
    uint64_t frames = 0;               // frame records in the file
    uint64_t custom_blocks = 0;        // pcapng custom blocks (serial PT records)
    std::vector<uint16_t> udp_ip_ids;  // the IPv4 id of every UDP frame (fragments too)
    std::map<uint32_t, M8Stream> streams;
    std::vector<Datagram> datagrams;
    std::vector<ModbusExchange> exchanges;
    capture::ReplaySummary summary;
    capture::CaptureStats stats;
};

ReadBack ReadRecording(const DaemonConfig& config, const std::string& path) {
    ReadBack out;
    {
        capture::CaptureFileReader reader = capture::CaptureFileReader::Open(path);
        capture::CaptureRecord rec;
        capture::ReadStatus st;
        while ((st = reader.Next(rec)) == capture::ReadStatus::kRecord) {
            ++(rec.kind == capture::CaptureRecord::Kind::kFrame ? out.frames : out.custom_blocks);
            // Ethernet II (14 bytes) then IPv4: the id at bytes 4-5, the protocol at byte 9.
            const std::span<const uint8_t> f = rec.data;
            if (rec.kind == capture::CaptureRecord::Kind::kFrame && f.size() >= 34 &&
                f[12] == 0x08 && f[13] == 0x00 && f[14 + 9] == 17) {
                out.udp_ip_ids.push_back(static_cast<uint16_t>(f[14 + 4] << 8 | f[14 + 5]));
            }
        }
        out.file_end = st;
    }
    capture::CaptureSinks sinks;
    sinks.on_m8_stream = [&](const StreamEvent& ev) {
        M8Stream& s = out.streams[ev.stream_id];
        switch (ev.kind) {
            case StreamEvent::Kind::kOpen:
                s.open = ev;
                s.open.bytes = {};
                break;
            case StreamEvent::Kind::kData:
                s.bytes.insert(s.bytes.end(), ev.bytes.begin(), ev.bytes.end());
                s.byte_time_ns.insert(s.byte_time_ns.end(), ev.bytes.size(), ev.time_ns);
                break;
            case StreamEvent::Kind::kHole:
                ++s.holes;
                break;
            case StreamEvent::Kind::kClose:
                s.close = ev;
                s.close->bytes = {};
                break;
        }
    };
    sinks.on_m8_datagram = [&](const capture::Datagram& d) {
        out.datagrams.push_back({d.time_ns, d.ends, {d.payload.begin(), d.payload.end()}});
    };
    sinks.on_modbus = [&](const ModbusExchange& x) { out.exchanges.push_back(x); };
    capture::CaptureReplayer replayer(CaptureConfigFrom(config), sinks);
    capture::CaptureFileReader reader = capture::CaptureFileReader::Open(path);
    out.summary = replayer.Run(reader);
    out.stats = replayer.stats();
    return out;
}

std::vector<uint8_t> Concat(std::span<const std::vector<uint8_t>> packets) {
    std::vector<uint8_t> all;
    for (const auto& p : packets) {
        all.insert(all.end(), p.begin(), p.end());
    }
    return all;
}

// Every byte of packet k arrived with t_k: the recorder wrote each packet at its receive time.
void ExpectPacketTimes(const M8Stream& s, std::span<const int64_t> times) {
    ASSERT_EQ(s.byte_time_ns.size(), times.size() * kPacketBytes);
    for (std::size_t k = 0; k < times.size(); ++k) {
        for (std::size_t i = 0; i < kPacketBytes; ++i) {
            ASSERT_EQ(s.byte_time_ns[k * kPacketBytes + i], times[k]) << "packet " << k;
        }
    }
}

uint64_t FileSize(const std::string& path) {
    return static_cast<uint64_t>(fs::file_size(path));
}

// A config with every label the recorder copies set away from its default, so that a label
// taken from anywhere else shows.
DaemonConfig LabelledConfig() {
    DaemonConfig c;
    c.lidar.tcp.host = "10.1.2.4";
    c.lidar.tcp.port = 4242;
    c.lidar.udp.port = 2368;
    c.pt.poller.tcp.host = "10.1.2.3";
    c.pt.poller.tcp.port = 1502;
    c.pt.poller.unit_id = 7;
    return c;
}

// ---------------------------------------------------------------- flows from the config

TEST(RecordFlows, TcpConfigLabelsTheFlowsWithItsAddressesPortsAndUnit) {
    const web::RecordFlows f = RecordFlowsFrom(LabelledConfig());
    EXPECT_FALSE(f.m8_udp);
    EXPECT_EQ(f.sensor_addr, Ipv4(10, 1, 2, 4));
    EXPECT_EQ(f.sensor_port, 4242);  // the port hatchd connects to
    EXPECT_EQ(f.m8_udp_port, 2368);
    EXPECT_TRUE(f.pt_tcp);
    EXPECT_EQ(f.pt_addr, Ipv4(10, 1, 2, 3));
    EXPECT_EQ(f.pt_port, 1502);
    EXPECT_EQ(f.unit_id, 7);
}

TEST(RecordFlows, UdpM8IsFromTheSensorsOwnPortAndSerialPtHasNoTcpFlow) {
    DaemonConfig c = LabelledConfig();
    c.lidar.transport = LidarTransport::kUdp;
    c.pt.poller.link = pt::LinkKind::kRtu;
    const web::RecordFlows f = RecordFlowsFrom(c);
    EXPECT_TRUE(f.m8_udp);
    EXPECT_EQ(f.sensor_port, 4141);  // the M8 sends from 4141 (docs/m8-wire.md), not from 2368
    EXPECT_EQ(f.m8_udp_port, 2368);
    EXPECT_FALSE(f.pt_tcp);
}

TEST(RecordFlows, NamesIpv6AndTheUnspecifiedAddressBecomeDocumentationAddresses) {
    for (const char* host : {"m8.crane.local", "::1", "fe80::1", "0.0.0.0", "", "10.1.2"}) {
        DaemonConfig c;
        c.lidar.tcp.host = host;
        c.pt.poller.tcp.host = host;
        const web::RecordFlows f = RecordFlowsFrom(c);
        // RFC 5737 TEST-NET-1, as record.cpp chooses: replay selects by port, not address.
        EXPECT_EQ(f.sensor_addr, Ipv4(192, 0, 2, 2)) << host;
        EXPECT_EQ(f.pt_addr, Ipv4(192, 0, 2, 3)) << host;
    }
}

// ---------------------------------------------------------------- TCP M8, Modbus/TCP PT

TEST(Recorder, TcpM8StreamHoldsEveryPacketInOrderAtItsReceiveTime) {
    const TestDir tmp;
    const DaemonConfig config = LabelledConfig();
    const std::string path = tmp.File("run.pcapng");
    const auto packets = Packets(12, 11);
    std::vector<int64_t> times;
    RecorderStats stats;
    {
        Recorder rec(config, path);
        EXPECT_EQ(rec.path(), path);
        int64_t t = 1'700'000'000'000'000'000;  // a UNIX-epoch time in ns, as the daemon's clock
        for (const auto& p : packets) {
            times.push_back(t);
            rec.M8Packet(t, p);
            t += 928'900 + static_cast<int64_t>(times.size());  // ~1077 packets/s, uneven
        }
        rec.Close(t);
        stats = rec.stats();
    }
    EXPECT_FALSE(stats.failed) << stats.error;
    EXPECT_EQ(stats.m8_packets, packets.size());
    EXPECT_EQ(stats.m8_streams, 1U);
    EXPECT_EQ(stats.pt_reads, 0U);

    const ReadBack back = ReadRecording(config, path);
    EXPECT_EQ(back.file_end, capture::ReadStatus::kEnd);
    EXPECT_EQ(back.summary.end, capture::ReplayEnd::kEnd);
    EXPECT_EQ(stats.frames, back.frames);
    EXPECT_EQ(back.stats.tcp_bad_checksum, 0U);
    EXPECT_EQ(back.stats.ip_bad_checksum, 0U);
    ASSERT_EQ(back.streams.size(), 1U);
    const M8Stream& s = back.streams.begin()->second;
    EXPECT_EQ(s.bytes, Concat(packets));
    EXPECT_EQ(s.holes, 0U);
    ExpectPacketTimes(s, times);
    // A connection of its own: SYN seen at the first packet, FIN at Close.
    EXPECT_FALSE(s.open.mid_stream);
    EXPECT_EQ(s.open.time_ns, times.front());
    EXPECT_EQ(s.open.ends.src_addr, Ipv4(10, 1, 2, 4));
    EXPECT_EQ(s.open.ends.src_port, 4242);
    EXPECT_EQ(s.open.ends.dst_addr, Ipv4(192, 0, 2, 1));
    ASSERT_TRUE(s.close.has_value());
    EXPECT_FALSE(s.close->reset);
    EXPECT_FALSE(s.close->end_of_capture);
    EXPECT_TRUE(back.exchanges.empty());
    EXPECT_TRUE(back.datagrams.empty());
}

TEST(Recorder, ADisconnectEndsTheStreamAndTheNextPacketOpensANewOne) {
    const TestDir tmp;
    const DaemonConfig config = LabelledConfig();
    const std::string path = tmp.File("reconnect.pcapng");
    const auto first = Packets(3, 21), second = Packets(4, 22);
    const int64_t t0 = 2'000'000'000;
    RecorderStats stats;
    {
        Recorder rec(config, path);
        rec.M8Disconnected(t0 - 1'000);  // nothing open yet: no stream, no frame
        EXPECT_EQ(rec.stats().m8_streams, 0U);
        for (std::size_t k = 0; k < first.size(); ++k) {
            rec.M8Packet(t0 + static_cast<int64_t>(k) * 1'000'000, first[k]);
        }
        rec.M8Disconnected(t0 + 10'000'000);
        rec.M8Disconnected(t0 + 11'000'000);  // a second loss report closes nothing more
        for (std::size_t k = 0; k < second.size(); ++k) {
            rec.M8Packet(t0 + 500'000'000 + static_cast<int64_t>(k) * 1'000'000, second[k]);
        }
        rec.Close(t0 + 900'000'000);
        stats = rec.stats();
    }
    EXPECT_FALSE(stats.failed) << stats.error;
    EXPECT_EQ(stats.m8_packets, first.size() + second.size());
    EXPECT_EQ(stats.m8_streams, 2U);

    const ReadBack back = ReadRecording(config, path);
    ASSERT_EQ(back.streams.size(), 2U);
    const M8Stream& a = back.streams.begin()->second;
    const M8Stream& b = std::next(back.streams.begin())->second;
    EXPECT_EQ(a.bytes, Concat(first));
    EXPECT_EQ(b.bytes, Concat(second));
    ASSERT_TRUE(a.close.has_value());
    EXPECT_EQ(a.close->time_ns, t0 + 10'000'000);  // closed when the loss was reported
    EXPECT_FALSE(a.close->end_of_capture);
    EXPECT_EQ(b.open.time_ns, t0 + 500'000'000);
    EXPECT_FALSE(b.open.mid_stream);
    // Two connections of one client: its port differs, the sensor's does not.
    EXPECT_NE(a.open.ends.dst_port, b.open.ends.dst_port);
    EXPECT_EQ(a.open.ends.src_port, 4242);
    EXPECT_EQ(b.open.ends.src_port, 4242);
    ASSERT_TRUE(b.close.has_value());
    EXPECT_EQ(b.close->time_ns, t0 + 900'000'000);
}

TEST(Recorder, ModbusTcpPtReadsKeepThePollersTimesTablesAndWords) {
    const TestDir tmp;
    const DaemonConfig config = LabelledConfig();
    const std::string path = tmp.File("pt.pcapng");
    struct Read {
        pt::Table table;
        uint16_t start;
        std::vector<uint16_t> words;
        int64_t request_ns, response_ns;
    };
    const int64_t t0 = 3'000'000'000;
    const std::vector<Read> reads = {
        {pt::Table::kHolding, 100, {1, 2, 3, 0xFFFF, 0x8000}, t0, t0 + 1'234'567},
        {pt::Table::kInput, 7, {42}, t0 + 20'000'000, t0 + 20'900'001},
        {pt::Table::kHolding, 0, {9, 8, 7, 6, 5, 4, 3, 2, 1, 0}, t0 + 40'000'000, t0 + 40'000'001},
    };
    const auto packets = Packets(2, 31);
    RecorderStats stats;
    {
        Recorder rec(config, path);
        // M8 and PT traffic interleaved, as the loop hands them over.
        rec.M8Packet(t0 - 5'000'000, packets[0]);
        for (const Read& r : reads) {
            rec.PtRead(r.table, r.start, r.words, r.request_ns, r.response_ns);
        }
        // Coil and discrete reads are not recorded (record.hpp): neither counted nor written.
        const std::vector<uint16_t> bits = {1, 0, 1};
        rec.PtRead(pt::Table::kCoil, 5, bits, t0 + 50'000'000, t0 + 51'000'000);
        rec.PtRead(pt::Table::kDiscrete, 5, bits, t0 + 52'000'000, t0 + 53'000'000);
        rec.M8Packet(t0 + 45'000'000, packets[1]);
        rec.Close(t0 + 60'000'000);
        stats = rec.stats();
    }
    EXPECT_FALSE(stats.failed) << stats.error;
    EXPECT_EQ(stats.pt_reads, reads.size());
    EXPECT_EQ(stats.m8_packets, 2U);

    const ReadBack back = ReadRecording(config, path);
    EXPECT_EQ(back.file_end, capture::ReadStatus::kEnd);
    EXPECT_EQ(stats.frames, back.frames);
    EXPECT_EQ(back.custom_blocks, 0U);  // TCP PT: exchanges on the wire, no records
    EXPECT_EQ(back.stats.modbus_connections, 1U);
    ASSERT_EQ(back.exchanges.size(), reads.size());
    for (std::size_t i = 0; i < reads.size(); ++i) {
        const ModbusExchange& x = back.exchanges[i];
        const Read& r = reads[i];
        EXPECT_EQ(x.source, ModbusExchange::Source::kModbusTcp) << i;
        EXPECT_EQ(x.unit_id, 7) << i;
        EXPECT_EQ(x.function_code, r.table == pt::Table::kInput ? 4 : 3) << i;
        EXPECT_EQ(x.start_address, r.start) << i;
        EXPECT_EQ(x.quantity, r.words.size()) << i;
        EXPECT_FALSE(x.IsException()) << i;
        EXPECT_EQ(x.registers, r.words) << i;
        EXPECT_EQ(x.request_time_ns, r.request_ns) << i;
        EXPECT_EQ(x.response_time_ns, r.response_ns) << i;
    }
    ASSERT_EQ(back.streams.size(), 1U);  // the PT's flow is not taken for an M8 stream
    EXPECT_EQ(back.streams.begin()->second.bytes, Concat(packets));
}

// ---------------------------------------------------------------- UDP M8, serial PT

TEST(Recorder, UdpM8DatagramsAndSerialPtRecordsReadBackAsSent) {
    const TestDir tmp;
    DaemonConfig config = LabelledConfig();
    config.lidar.transport = LidarTransport::kUdp;
    config.pt.poller.link = pt::LinkKind::kRtu;
    const std::string path = tmp.File("udp_rtu.pcapng");
    const auto packets = Packets(6, 41);
    const int64_t t0 = 4'000'000'000;
    const std::vector<uint16_t> words_a = {0x1234, 0xABCD, 17}, words_b = {5};
    RecorderStats stats;
    {
        Recorder rec(config, path);
        for (std::size_t k = 0; k < packets.size(); ++k) {
            rec.M8Packet(t0 + static_cast<int64_t>(k) * 928'900, packets[k]);
            if (k == 2) {
                rec.PtRead(pt::Table::kHolding, 40, words_a, t0 + 1'000'000, t0 + 9'500'003);
            }
        }
        rec.M8Disconnected(t0 + 6'000'000);  // UDP has no connection: nothing to close
        rec.PtRead(pt::Table::kInput, 2, words_b, t0 + 20'000'000, t0 + 27'000'000);
        rec.Close(t0 + 30'000'000);
        stats = rec.stats();
    }
    EXPECT_FALSE(stats.failed) << stats.error;
    EXPECT_EQ(stats.m8_packets, packets.size());
    EXPECT_EQ(stats.m8_streams, 0U);
    EXPECT_EQ(stats.pt_reads, 2U);

    const ReadBack back = ReadRecording(config, path);
    EXPECT_EQ(back.file_end, capture::ReadStatus::kEnd);
    EXPECT_EQ(stats.frames, back.frames);
    EXPECT_TRUE(back.streams.empty());
    // 6632 bytes do not fit a 1500-byte MTU: each datagram went in as fragments and comes back
    // whole.
    EXPECT_GT(back.frames, packets.size());
    ASSERT_EQ(back.datagrams.size(), packets.size());
    for (std::size_t k = 0; k < packets.size(); ++k) {
        const Datagram& d = back.datagrams[k];
        EXPECT_EQ(d.payload, packets[k]) << k;
        EXPECT_EQ(d.time_ns, t0 + static_cast<int64_t>(k) * 928'900) << k;
        EXPECT_EQ(d.ends.src_port, 4141) << k;
        EXPECT_EQ(d.ends.dst_port, 2368) << k;
        EXPECT_EQ(d.ends.dst_addr, Ipv4(192, 0, 2, 1)) << k;
    }
    // Fragments of different datagrams never share an IPv4 id (RFC 6864): a reader that
    // reassembles by id could otherwise join pieces of two packets.
    EXPECT_EQ(back.udp_ip_ids.size(), back.frames);
    EXPECT_EQ(std::set<uint16_t>(back.udp_ip_ids.begin(), back.udp_ip_ids.end()).size(),
              packets.size());
    EXPECT_EQ(back.custom_blocks, 2U);
    EXPECT_EQ(back.stats.pt_records, 2U);
    EXPECT_EQ(back.stats.pt_records_bad, 0U);
    ASSERT_EQ(back.exchanges.size(), 2U);
    const ModbusExchange& a = back.exchanges[0];
    EXPECT_EQ(a.source, ModbusExchange::Source::kSerialRecord);
    EXPECT_EQ(a.unit_id, 7);
    EXPECT_EQ(a.function_code, 3);
    EXPECT_EQ(a.start_address, 40);
    EXPECT_EQ(a.quantity, words_a.size());
    EXPECT_EQ(a.registers, words_a);
    EXPECT_EQ(a.request_time_ns, t0 + 1'000'000);
    EXPECT_EQ(a.response_time_ns, t0 + 9'500'003);
    const ModbusExchange& b = back.exchanges[1];
    EXPECT_EQ(b.function_code, 4);
    EXPECT_EQ(b.start_address, 2);
    EXPECT_EQ(b.registers, words_b);
    EXPECT_EQ(b.request_time_ns, t0 + 20'000'000);
    EXPECT_EQ(b.response_time_ns, t0 + 27'000'000);
}

// ---------------------------------------------------------------- closing, flushing, errors

TEST(Recorder, CloseIsIdempotentAndNothingIsWrittenAfterIt) {
    const TestDir tmp;
    const DaemonConfig config;
    const std::string path = tmp.File("closed.pcapng");
    const auto packets = Packets(3, 51);
    const std::vector<uint16_t> words = {1, 2};
    uint64_t size_at_close = 0;
    {
        Recorder rec(config, path);
        rec.M8Packet(1'000, packets[0]);
        rec.PtRead(pt::Table::kHolding, 0, words, 2'000, 3'000);
        rec.Close(10'000);
        const RecorderStats at_close = rec.stats();
        size_at_close = FileSize(path);
        rec.Close(20'000);
        rec.M8Packet(30'000, packets[1]);
        rec.M8Disconnected(40'000);
        rec.M8Packet(50'000, packets[2]);
        rec.PtRead(pt::Table::kInput, 0, words, 60'000, 70'000);
        rec.Flush();
        EXPECT_EQ(rec.stats().m8_packets, at_close.m8_packets);
        EXPECT_EQ(rec.stats().m8_streams, at_close.m8_streams);
        EXPECT_EQ(rec.stats().pt_reads, at_close.pt_reads);
        EXPECT_EQ(rec.stats().frames, at_close.frames);
        EXPECT_FALSE(rec.stats().failed);
    }
    EXPECT_EQ(FileSize(path), size_at_close);
    const ReadBack back = ReadRecording(config, path);
    EXPECT_EQ(back.file_end, capture::ReadStatus::kEnd);
    ASSERT_EQ(back.streams.size(), 1U);
    EXPECT_EQ(back.streams.begin()->second.bytes, packets[0]);
    ASSERT_TRUE(back.streams.begin()->second.close.has_value());
    EXPECT_EQ(back.streams.begin()->second.close->time_ns, 10'000);
    ASSERT_EQ(back.exchanges.size(), 1U);
    EXPECT_EQ(back.exchanges[0].registers, words);
}

TEST(Recorder, FlushPutsWhatWasRecordedOnDiskWhileTheRecorderRuns) {
    const TestDir tmp;
    const DaemonConfig config;
    const std::string path = tmp.File("flush.pcapng");
    const auto packets = Packets(4, 61);
    Recorder rec(config, path);
    for (std::size_t k = 0; k < packets.size(); ++k) {
        rec.M8Packet(static_cast<int64_t>(k + 1) * 1'000'000, packets[k]);
    }
    rec.Flush();
    // Read while the recorder is open: a readable prefix with every packet so far (the stream
    // is still open: the replayer closes it at the end of the capture).
    const ReadBack back = ReadRecording(config, path);
    EXPECT_EQ(back.file_end, capture::ReadStatus::kEnd);
    EXPECT_EQ(back.frames, rec.stats().frames);
    ASSERT_EQ(back.streams.size(), 1U);
    const M8Stream& s = back.streams.begin()->second;
    EXPECT_EQ(s.bytes, Concat(packets));
    ASSERT_TRUE(s.close.has_value());
    EXPECT_TRUE(s.close->end_of_capture);
}

TEST(Recorder, DestroyedWithoutCloseLeavesAReadableFileWithEverything) {
    const TestDir tmp;
    const DaemonConfig config;
    const std::string path = tmp.File("no_close.pcapng");
    const auto packets = Packets(5, 71);
    const std::vector<uint16_t> words = {11, 12, 13};
    {
        Recorder rec(config, path);
        for (std::size_t k = 0; k < packets.size(); ++k) {
            rec.M8Packet(static_cast<int64_t>(k + 1) * 1'000'000, packets[k]);
        }
        rec.PtRead(pt::Table::kHolding, 3, words, 7'000'000, 8'000'000);
    }
    const ReadBack back = ReadRecording(config, path);
    EXPECT_EQ(back.file_end, capture::ReadStatus::kEnd);
    ASSERT_EQ(back.streams.size(), 1U);
    EXPECT_EQ(back.streams.begin()->second.bytes, Concat(packets));
    ASSERT_EQ(back.exchanges.size(), 1U);
    EXPECT_EQ(back.exchanges[0].registers, words);
}

TEST(Recorder, ANewRecorderTruncatesAnOldFile) {
    const TestDir tmp;
    const DaemonConfig config;
    const std::string path = tmp.File("again.pcapng");
    {
        std::ofstream old(path, std::ios::binary);
        old << std::string(100'000, 'x');  // not a capture: would make the file unreadable
    }
    const auto packets = Packets(1, 81);
    {
        Recorder rec(config, path);
        rec.M8Packet(1'000'000, packets[0]);
        rec.Close(2'000'000);
    }
    const ReadBack back = ReadRecording(config, path);
    EXPECT_EQ(back.file_end, capture::ReadStatus::kEnd);
    ASSERT_EQ(back.streams.size(), 1U);
    EXPECT_EQ(back.streams.begin()->second.bytes, packets[0]);
}

TEST(Recorder, APathThatCannotBeCreatedThrowsNamingIt) {
    const TestDir tmp;
    const DaemonConfig config;
    const std::string blocker = tmp.File("a_file");
    { std::ofstream(blocker) << "x"; }
    fs::create_directories(tmp.dir / "a_dir");
    // The tests may run as root, which writes through permission bits: these fail for anyone.
    for (const std::string& path :
         {tmp.File("missing/run.pcapng"), blocker + "/run.pcapng", tmp.File("a_dir")}) {
        try {
            Recorder rec(config, path);
            ADD_FAILURE() << "no error for " << path;
        } catch (const std::runtime_error& e) {
            EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
        }
    }
    EXPECT_FALSE(fs::exists(tmp.dir / "missing"));
}

// /dev/full takes open(2) and fails every write(2) with ENOSPC, like a disk that is full.
constexpr const char* kFullDisk = "/dev/full";

// The error says what failed and where: the path (once), the errno text.
void ExpectFullDiskError(const RecorderStats& s) {
    EXPECT_TRUE(s.failed);
    const std::string& e = s.error;
    EXPECT_NE(e.find(kFullDisk), std::string::npos) << e;
    EXPECT_EQ(e.find(kFullDisk), e.rfind(kFullDisk)) << e;
    EXPECT_NE(e.find(std::strerror(ENOSPC)), std::string::npos) << e;
}

TEST(Recorder, AFullDiskMarksItFailedOnceAndStopsRecordingWhileTheCallsGoOn) {
    const DaemonConfig config;
    const auto packets = Packets(200, 91);  // 1.3 MB: past the writer's 1 MiB buffer
    const std::vector<uint16_t> words = {1, 2};
    Recorder rec(config, kFullDisk);
    for (std::size_t k = 0; k < packets.size(); ++k) {
        rec.M8Packet(static_cast<int64_t>(k + 1) * 1'000'000, packets[k]);
    }
    // The first write failed in the data path, before any flush was asked for.
    const RecorderStats at_failure = rec.stats();
    ExpectFullDiskError(at_failure);
    EXPECT_LT(at_failure.m8_packets, packets.size());
    // Later calls neither throw nor write nor count, and keep the first error.
    rec.M8Packet(300'000'000, packets[0]);
    rec.M8Disconnected(301'000'000);
    rec.PtRead(pt::Table::kHolding, 0, words, 302'000'000, 303'000'000);
    rec.Flush();
    rec.Close(304'000'000);
    EXPECT_EQ(rec.stats().m8_packets, at_failure.m8_packets);
    EXPECT_EQ(rec.stats().pt_reads, 0U);
    EXPECT_EQ(rec.stats().error, at_failure.error);
}

TEST(Recorder, CloseReportsAFullDiskThatTheBufferHidUntilThen) {
    for (const bool udp : {false, true}) {
        DaemonConfig config;
        if (udp) {
            config.lidar.transport = LidarTransport::kUdp;
            config.pt.poller.link = pt::LinkKind::kRtu;  // PT records as custom blocks
        }
        const auto packets = Packets(3, 95);
        const std::vector<uint16_t> words = {1, 2};
        Recorder rec(config, kFullDisk);
        rec.M8Packet(1'000'000, packets[0]);
        rec.PtRead(pt::Table::kInput, 0, words, 2'000'000, 3'000'000);
        rec.M8Packet(4'000'000, packets[1]);
        EXPECT_FALSE(rec.stats().failed) << "nothing written yet";
        rec.Close(5'000'000);
        ExpectFullDiskError(rec.stats());
    }
}

}  // namespace
}  // namespace hatch::daemon
