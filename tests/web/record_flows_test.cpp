// RecordFlowWriter: the flows of a recording as frames, read back header by header. A TCP M8
// stream opens with its first packet from client port 40000 and a reconnect is a new stream from
// the next port; UDP M8 needs no stream; PT reads go to the PT's port from 40999, or as custom
// blocks for a serial PT; coil reads are not recorded; Close ends every stream with a FIN.
#include "record_flows.hpp"

#include "hatch/capture/file_reader.hpp"

#include <gtest/gtest.h>

#include <cstdint>
#include <span>
#include <vector>

namespace hatch::daemon::web {
namespace {

constexpr uint8_t kSyn = 0x02, kFin = 0x01, kAck = 0x10;

// One IPv4 frame's ports and TCP flags (Ethernet II, no VLAN: what the writer makes).
struct Frame {
    uint8_t protocol = 0;  // 6 TCP, 17 UDP
    uint16_t src_port = 0, dst_port = 0;
    uint8_t flags = 0;  // TCP only
    bool first_fragment = true;
};

struct ReadBack {
    std::vector<Frame> frames;
    uint64_t custom_blocks = 0;
};

uint16_t Be16(std::span<const uint8_t> b, std::size_t at) {
    return static_cast<uint16_t>(b[at] << 8 | b[at + 1]);
}

ReadBack Read(const capture::CaptureFileWriter& writer) {
    ReadBack out;
    capture::CaptureFileReader reader = capture::CaptureFileReader::FromMemory(writer.bytes());
    capture::CaptureRecord rec;
    while (reader.Next(rec) == capture::ReadStatus::kRecord) {
        if (rec.kind == capture::CaptureRecord::Kind::kCustom) {
            ++out.custom_blocks;
            continue;
        }
        const std::span<const uint8_t> f = rec.data;
        EXPECT_GE(f.size(), 34u);
        EXPECT_EQ(Be16(f, 12), 0x0800);  // IPv4
        Frame fr;
        const std::size_t ip = 14, l4 = ip + (f[ip] & 0x0F) * 4u;
        fr.protocol = f[ip + 9];
        fr.first_fragment = (Be16(f, ip + 6) & 0x1FFF) == 0;
        if (fr.first_fragment) {
            fr.src_port = Be16(f, l4);
            fr.dst_port = Be16(f, l4 + 2);
            if (fr.protocol == 6) {
                fr.flags = f[l4 + 13];
            }
        }
        out.frames.push_back(fr);
    }
    return out;
}

std::vector<uint8_t> Packet(uint8_t fill) {
    return std::vector<uint8_t>(600, fill);
}

RecordFlows Labelled() {
    RecordFlows f;
    f.sensor_port = 4242;
    f.m8_udp_port = 2368;
    f.pt_port = 1502;
    f.unit_id = 7;
    return f;
}

std::vector<uint16_t> SynPorts(const ReadBack& r, uint16_t dst_port) {
    std::vector<uint16_t> out;
    for (const Frame& f : r.frames) {
        if (f.protocol == 6 && f.dst_port == dst_port && (f.flags & (kSyn | kAck)) == kSyn) {
            out.push_back(f.src_port);
        }
    }
    return out;
}

TEST(RecordFlowWriter, ATcpM8StreamOpensWithItsFirstPacketAndAReconnectIsANewStream) {
    capture::CaptureFileWriter file = capture::CaptureFileWriter::InMemory();
    RecordFlowWriter w(file, Labelled());
    EXPECT_FALSE(w.M8Disconnected(1'000)) << "no stream is open before the first packet";
    EXPECT_EQ(file.frames_written(), 0u);
    const std::vector<uint8_t> a = Packet(0xA1), b = Packet(0xB2);
    w.M8Packet(2'000'000'000, a);
    w.M8Packet(2'001'000'000, a);
    EXPECT_TRUE(w.M8Disconnected(2'002'000'000));
    EXPECT_FALSE(w.M8Disconnected(2'003'000'000));
    w.M8Packet(3'000'000'000, b);
    EXPECT_EQ(w.m8_streams(), 2u);

    const ReadBack r = Read(file);
    EXPECT_EQ(SynPorts(r, 4242), (std::vector<uint16_t>{40000, 40001}));
    int fins_from_first = 0;
    for (const Frame& f : r.frames) {
        ASSERT_EQ(f.protocol, 6);
        fins_from_first += (f.flags & kFin) != 0 && (f.src_port == 40000 || f.dst_port == 40000);
    }
    EXPECT_GE(fins_from_first, 1) << "the disconnect closes the first stream";
}

TEST(RecordFlowWriter, UdpM8IsDatagramsFromTheSensorsPortWithoutAStream) {
    RecordFlows flows = Labelled();
    flows.m8_udp = true;
    capture::CaptureFileWriter file = capture::CaptureFileWriter::InMemory();
    RecordFlowWriter w(file, flows);
    w.M8Packet(1'000'000'000, Packet(1));
    w.M8Packet(1'001'000'000, Packet(2));
    EXPECT_FALSE(w.M8Disconnected(1'002'000'000));
    EXPECT_EQ(w.m8_streams(), 0u);
    const ReadBack r = Read(file);
    ASSERT_EQ(r.frames.size(), 2u);
    for (const Frame& f : r.frames) {
        EXPECT_EQ(f.protocol, 17);
        EXPECT_EQ(f.src_port, 4242);
        EXPECT_EQ(f.dst_port, 2368);
    }
}

TEST(RecordFlowWriter, TcpPtReadsGoToThePtsPortAndCoilReadsAreNotRecorded) {
    capture::CaptureFileWriter file = capture::CaptureFileWriter::InMemory();
    RecordFlowWriter w(file, Labelled());
    const std::vector<uint16_t> words = {1, 2, 3, 4};
    EXPECT_TRUE(w.PtRead(pt::Table::kCoil, 0, words, 10, 20));
    EXPECT_TRUE(w.PtRead(pt::Table::kDiscrete, 0, words, 10, 20));
    EXPECT_EQ(file.frames_written(), 0u);
    EXPECT_FALSE(RecordFlowWriter::Records(pt::Table::kCoil));
    EXPECT_TRUE(RecordFlowWriter::Records(pt::Table::kInput));

    EXPECT_TRUE(w.PtRead(pt::Table::kHolding, 100, words, 1'000'000, 3'000'000));
    EXPECT_TRUE(w.PtRead(pt::Table::kInput, 200, words, 21'000'000, 23'000'000));
    w.Close(30'000'000);
    const ReadBack r = Read(file);
    EXPECT_EQ(SynPorts(r, 1502), (std::vector<uint16_t>{40999})) << "one Modbus/TCP connection";
    bool fin = false;
    for (const Frame& f : r.frames) {
        ASSERT_EQ(f.protocol, 6);
        EXPECT_TRUE((f.src_port == 40999 && f.dst_port == 1502) ||
                    (f.src_port == 1502 && f.dst_port == 40999));
        fin = fin || (f.flags & kFin) != 0;
    }
    EXPECT_TRUE(fin) << "Close ends the PT connection";
}

TEST(RecordFlowWriter, ASerialPtIsCustomBlocksWhichAClassicPcapCannotHold) {
    RecordFlows flows = Labelled();
    flows.pt_tcp = false;
    const std::vector<uint16_t> words = {7, 8};
    {
        capture::CaptureFileWriter file = capture::CaptureFileWriter::InMemory();
        RecordFlowWriter w(file, flows);
        EXPECT_TRUE(w.PtRead(pt::Table::kHolding, 0, words, 1'000, 2'000));
        EXPECT_TRUE(w.PtRead(pt::Table::kInput, 0, words, 3'000, 4'000));
        const ReadBack r = Read(file);
        EXPECT_EQ(r.custom_blocks, 2u);
        EXPECT_TRUE(r.frames.empty());
    }
    capture::CaptureWriterConfig pcap;
    pcap.format = capture::FileFormat::kPcapNano;
    capture::CaptureFileWriter file = capture::CaptureFileWriter::InMemory(pcap);
    RecordFlowWriter w(file, flows);
    EXPECT_FALSE(w.PtRead(pt::Table::kHolding, 0, words, 1'000, 2'000));
}

}  // namespace
}  // namespace hatch::daemon::web
