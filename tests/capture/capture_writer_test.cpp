// The writer: the TCP connection model, segmentation, fragmentation, and
// tshark's verdict on what it writes (no malformed packets, no checksum errors).
#include "hatch/capture/capture_writer.hpp"

#include <gtest/gtest.h>
#include <sys/resource.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "capture_test_util.hpp"
#include "hatch/capture/packet_decode.hpp"

namespace hatch::capture {
namespace {

using test::M8Client;
using test::M8Server;
using test::M8Stream;
using test::PtClient;
using test::PtServer;
using test::TempPath;

struct Seen {
    Ipv4Packet ip;
    TcpSegment tcp;
    std::vector<uint8_t> frame;
};

/// Every frame of an image decoded down to TCP (frames must be TCP over Ethernet).
std::vector<Seen> DecodeAll(std::span<const uint8_t> image) {
    std::vector<Seen> out;
    CaptureFileReader r = CaptureFileReader::FromMemory(image);
    CaptureRecord rec;
    while (r.Next(rec) == ReadStatus::kRecord) {
        Seen s;
        s.frame.assign(rec.data.begin(), rec.data.end());
        std::span<const uint8_t> net;
        uint16_t et = 0;
        EXPECT_EQ(DecodeLink(rec.link_type, s.frame, net, et), DecodeStatus::kOk);
        EXPECT_EQ(DecodeIpv4(net, s.ip), DecodeStatus::kOk);
        if (s.ip.protocol == 6) {
            EXPECT_EQ(DecodeTcp(s.ip.payload, s.tcp), DecodeStatus::kOk);
            EXPECT_EQ(TransportChecksum(s.ip.src_addr, s.ip.dst_addr, 6, s.ip.payload), 0);
        }
        out.push_back(std::move(s));
    }
    return out;
}

TEST(TcpStreamWriter, HandshakeSegmentationAndDelayedAcks) {
    CaptureFileWriter w = CaptureFileWriter::InMemory();
    TcpWriterConfig cfg;
    cfg.client_isn = 100;
    cfg.server_isn = 900;
    TcpStreamWriter tcp(w, M8Client(), M8Server(), {}, cfg);
    tcp.Open(0);
    tcp.Send(1, M8Stream(1));
    tcp.Close(2);
    const auto f = DecodeAll(w.bytes());
    // SYN, SYN-ACK, ACK; 5 data segments with 2 client ACKs after segments 2 and 4; 3 to close.
    ASSERT_EQ(f.size(), 3u + 5u + 2u + 3u);
    EXPECT_EQ(f[0].tcp.flags, 0x02);
    EXPECT_EQ(f[0].tcp.seq, 100u);
    EXPECT_EQ(f[1].tcp.flags, 0x12);
    EXPECT_EQ(f[1].tcp.seq, 900u);
    EXPECT_EQ(f[1].tcp.ack, 101u);
    EXPECT_EQ(f[2].tcp.flags, 0x10);
    EXPECT_EQ(f[2].tcp.ack, 901u);
    const size_t sizes[] = {1448, 1448, 0, 1448, 1448, 0, 840};
    uint32_t seq = 901;
    for (size_t i = 0; i < 7; ++i) {
        const Seen& s = f[3 + i];
        EXPECT_EQ(s.tcp.payload.size(), sizes[i]) << i;
        if (sizes[i] == 0) {
            EXPECT_EQ(s.tcp.src_port, M8Client().port);
            EXPECT_EQ(s.tcp.ack, seq);
        } else {
            EXPECT_EQ(s.tcp.src_port, 4141);
            EXPECT_EQ(s.tcp.seq, seq);
            seq += static_cast<uint32_t>(sizes[i]);
        }
    }
    EXPECT_EQ(f[9].tcp.flags, 0x18);  // PSH on the last segment of the write
    EXPECT_EQ(f[10].tcp.flags, 0x11);
    EXPECT_EQ(f[10].tcp.seq, 901u + 6632u);
    EXPECT_EQ(f[11].tcp.ack, 901u + 6633u);
    EXPECT_EQ(tcp.server_next_seq(), 901u + 6633u);
    // Ethernet frames are padded to the 60-byte minimum.
    EXPECT_EQ(f[0].frame.size(), 60u);
}

TEST(WriteUdp, FragmentsAtTheMtuOnEightByteBoundaries) {
    CaptureFileWriter w = CaptureFileWriter::InMemory();
    WriteUdp(w, 0, M8Server(), M8Client(), M8Stream(1), 321, 1500);
    CaptureFileReader r = CaptureFileReader::FromMemory(w.bytes());
    CaptureRecord rec;
    std::vector<Ipv4Packet> frags;
    std::vector<std::vector<uint8_t>> keep;
    while (r.Next(rec) == ReadStatus::kRecord) {
        keep.emplace_back(rec.data.begin(), rec.data.end());
        std::span<const uint8_t> net;
        uint16_t et = 0;
        ASSERT_EQ(DecodeLink(1, keep.back(), net, et), DecodeStatus::kOk);
        Ipv4Packet p;
        ASSERT_EQ(DecodeIpv4(net, p), DecodeStatus::kOk);
        frags.push_back(p);
    }
    // 8 + 6632 bytes of UDP in 1480-byte pieces: 4 full and one of 720.
    ASSERT_EQ(frags.size(), 5u);
    for (size_t i = 0; i < 5; ++i) {
        EXPECT_EQ(frags[i].id, 321);
        EXPECT_EQ(frags[i].fragment_offset_bytes, 1480u * i);
        EXPECT_EQ(frags[i].more_fragments, i < 4);
        EXPECT_EQ(frags[i].payload.size(), i < 4 ? 1480u : 720u);
    }
    EXPECT_THROW(WriteUdp(w, 0, M8Server(), M8Client(), M8Stream(1), 1, 20), std::invalid_argument);
}

TEST(TcpStreamWriter, ASegmentTheCaptureLosesLeavesAJumpInTheSequenceNumbers) {
    CaptureFileWriter w = CaptureFileWriter::InMemory();
    TcpWriterConfig cfg;
    cfg.server_isn = 900;
    TcpStreamWriter tcp(w, M8Client(), M8Server(), {}, cfg);
    std::vector<std::pair<uint32_t, std::size_t>> asked;
    tcp.SetServerSegmentLoss([&](uint32_t seq, std::size_t length) {
        asked.emplace_back(seq, length);
        return asked.size() == 2;  // the second data segment
    });
    tcp.Open(0);
    tcp.Send(1, M8Stream(1));
    tcp.Close(2);
    EXPECT_EQ(tcp.server_segments_lost(), 1u);
    ASSERT_EQ(asked.size(), 5u);
    EXPECT_EQ(asked[1], std::make_pair(901u + 1448u, std::size_t{1448}));
    std::vector<uint32_t> data_seqs;
    uint32_t last_ack = 0;
    for (const Seen& s : DecodeAll(w.bytes())) {
        if (s.tcp.src_port == 4141 && !s.tcp.payload.empty()) {
            data_seqs.push_back(s.tcp.seq);
        } else if (s.tcp.src_port != 4141 && (s.tcp.flags & 0x10) != 0) {
            last_ack = std::max(last_ack, s.tcp.ack);
        }
    }
    // 901, [2349 missing], 3797, 5245, 6693: the jump is the lost segment's 1448 bytes.
    EXPECT_EQ(data_seqs,
              (std::vector<uint32_t>{901u, 901u + 2 * 1448u, 901u + 3 * 1448u, 901u + 4 * 1448u}));
    // The host did receive it: its ACKs cover the whole stream.
    EXPECT_EQ(last_ack, 901u + 6633u);
    EXPECT_EQ(tcp.server_next_seq(), 901u + 6633u);
}

TEST(WriteUdp, BuildUdpIpv4GivesTheFragmentsWriteUdpWrites) {
    const auto packets = BuildUdpIpv4(M8Server(), M8Client(), M8Stream(1), 77, 1500);
    ASSERT_EQ(packets.size(), 5u);
    CaptureFileWriter w = CaptureFileWriter::InMemory();
    WriteUdp(w, 0, M8Server(), M8Client(), M8Stream(1), 77, 1500);
    CaptureFileReader r = CaptureFileReader::FromMemory(w.bytes());
    CaptureRecord rec;
    std::size_t i = 0;
    while (r.Next(rec) == ReadStatus::kRecord) {
        ASSERT_LT(i, packets.size());
        std::span<const uint8_t> net;
        uint16_t et = 0;
        ASSERT_EQ(DecodeLink(1, rec.data, net, et), DecodeStatus::kOk);
        EXPECT_TRUE(std::equal(net.begin(), net.end(), packets[i].begin(), packets[i].end()));
        ++i;
    }
    EXPECT_EQ(i, packets.size());
    // A datagram that fits the MTU is one unfragmented packet.
    const std::vector<uint8_t> small(100, 0xAB);
    const auto one = BuildUdpIpv4(M8Server(), M8Client(), small, 78, 1500);
    ASSERT_EQ(one.size(), 1u);
    Ipv4Packet p;
    ASSERT_EQ(DecodeIpv4(one[0], p), DecodeStatus::kOk);
    EXPECT_FALSE(p.more_fragments);
    EXPECT_EQ(p.fragment_offset_bytes, 0u);
}

TEST(ModbusTcpWriter, ReadInTwoHalvesIsTheSameExchange) {
    const std::vector<uint16_t> regs = {1, 2, 3, 4, 5};
    CaptureFileWriter whole = CaptureFileWriter::InMemory();
    {
        TcpStreamWriter tcp(whole, PtClient(), PtServer());
        ModbusTcpWriter modbus(tcp);
        modbus.Read(10, 20, 1, 3, 0, regs);
        modbus.Read(30, 40, 1, 3, 0, regs);
    }
    CaptureFileWriter halves = CaptureFileWriter::InMemory();
    {
        TcpStreamWriter tcp(halves, PtClient(), PtServer());
        ModbusTcpWriter modbus(tcp);
        const uint16_t t1 = modbus.ReadRequest(10, 1, 3, 0, 5);
        modbus.ReadResponse(20, t1, 1, 3, regs);
        const uint16_t t2 = modbus.ReadRequest(30, 1, 3, 0, 5);
        EXPECT_EQ(t2, t1 + 1);
        modbus.ReadResponse(40, t2, 1, 3, regs);
    }
    EXPECT_EQ(halves.bytes(), whole.bytes());
}

TEST(CaptureFileWriter, ClassicPcapHasOneInterfaceAndFilesAreFlushed) {
    CaptureWriterConfig cfg;
    cfg.format = FileFormat::kPcapMicro;
    CaptureFileWriter mem = CaptureFileWriter::InMemory(cfg);
    EXPECT_THROW(mem.AddInterface(LinkType::kLinuxSll), std::invalid_argument);
    TempPath path(".pcap");
    {
        cfg.flush_bytes = 100;
        CaptureFileWriter w = CaptureFileWriter::Create(path.path, cfg);
        for (int i = 0; i < 10; ++i)
            w.WriteFrame(i, std::vector<uint8_t>(64, static_cast<uint8_t>(i)));
        EXPECT_EQ(w.frames_written(), 10u);
    }
    std::ifstream in(path.path, std::ios::binary | std::ios::ate);
    EXPECT_EQ(static_cast<size_t>(in.tellg()), 24u + 10u * (16u + 64u));
    EXPECT_THROW(CaptureFileWriter::Create("/nonexistent/dir/x.pcap"), std::runtime_error);
}

// ---------------------------------------------------------------- write errors

// /dev/full takes open(2) and fails every write(2) with ENOSPC, like a disk that is full.
constexpr const char* kFullDisk = "/dev/full";

std::string Strerror(int e) {
    return std::strerror(e);
}

TEST(CaptureFileWriter, AFullDiskThrowsFromFlushNamingThePathTheErrnoAndTheBytesLost) {
    CaptureFileWriter w = CaptureFileWriter::Create(kFullDisk);
    for (int i = 0; i < 3; ++i)
        w.WriteFrame(i, std::vector<uint8_t>(100, 1));
    std::string what;
    try {
        w.Flush();
    } catch (const std::runtime_error& e) {
        what = e.what();
    }
    ASSERT_NE(what, "") << "no error from a flush to " << kFullDisk;
    EXPECT_NE(what.find(kFullDisk), std::string::npos) << what;
    EXPECT_NE(what.find(Strerror(ENOSPC)), std::string::npos) << what;
    // The section header block (28), the interface block (32) and three 132-byte frames.
    EXPECT_NE(what.find("456 bytes lost"), std::string::npos) << what;
    EXPECT_EQ(w.error(), what);
    EXPECT_EQ(w.bytes_lost(), 456u);
    // The error stays; later writes are dropped and counted, never thrown again.
    EXPECT_NO_THROW(w.WriteFrame(3, std::vector<uint8_t>(100, 1)));
    EXPECT_NO_THROW(w.Flush());
    EXPECT_NO_THROW(w.Close());
    EXPECT_EQ(w.error(), what);
    EXPECT_EQ(w.bytes_lost(), 456u + 132u);
    EXPECT_EQ(w.frames_written(), 3u);
}

TEST(CaptureFileWriter, AFullDiskThrowsFromTheWriteThatFillsTheBufferAndOnlyOnce) {
    CaptureWriterConfig cfg;
    cfg.flush_bytes = 1000;
    CaptureFileWriter w = CaptureFileWriter::Create(kFullDisk, cfg);
    int thrown = 0;
    int first = -1;
    for (int i = 0; i < 100; ++i) {
        try {
            w.WriteFrame(i, std::vector<uint8_t>(100, 1));
            (void)w.WritePtRecord(ModbusExchange{});
        } catch (const std::runtime_error& e) {
            ++thrown;
            first = first < 0 ? i : first;
            EXPECT_NE(std::string(e.what()).find(kFullDisk), std::string::npos) << e.what();
        }
    }
    // 60 header bytes and 180 a round: the sixth frame takes the buffer past 1000 bytes.
    EXPECT_EQ(first, 5);
    EXPECT_EQ(thrown, 1);
    EXPECT_NO_THROW(w.Flush());
    // The frames handed over before the error, the one whose write failed included; every
    // byte but the PT record that the throw skipped is lost.
    EXPECT_EQ(w.frames_written(), 6u);
    EXPECT_EQ(w.bytes_lost(), 60u + 100u * 180u - 48u);
}

TEST(CaptureFileWriter, CloseReportsWhatTheLastFlushCouldNotWriteAndRefusesLaterWrites) {
    CaptureFileWriter full = CaptureFileWriter::Create(kFullDisk);
    full.WriteFrame(0, std::vector<uint8_t>(100, 1));
    try {
        full.Close();
        ADD_FAILURE() << "no error from closing " << kFullDisk;
    } catch (const std::runtime_error& e) {
        EXPECT_NE(std::string(e.what()).find(kFullDisk), std::string::npos) << e.what();
        EXPECT_NE(std::string(e.what()).find("192 bytes lost"), std::string::npos) << e.what();
    }
    EXPECT_NO_THROW(full.Close());
    EXPECT_THROW(full.WriteFrame(1, std::vector<uint8_t>(100, 1)), std::logic_error);

    // A file that could be written: everything is in it after Close(), nothing lost.
    TempPath path(".pcapng");
    CaptureFileWriter w = CaptureFileWriter::Create(path.path);
    w.WriteFrame(0, std::vector<uint8_t>(100, 1));
    w.Close();
    EXPECT_NO_THROW(w.Close());
    EXPECT_EQ(w.error(), "");
    EXPECT_EQ(w.bytes_lost(), 0u);
    EXPECT_THROW(w.WriteFrame(1, std::vector<uint8_t>(100, 1)), std::logic_error);
    EXPECT_THROW((void)w.WritePtRecord(ModbusExchange{}), std::logic_error);
    std::ifstream in(path.path, std::ios::binary | std::ios::ate);
    EXPECT_EQ(static_cast<size_t>(in.tellg()), 60u + 132u);
}

// A file size limit for this process (RLIMIT_FSIZE): writes past it are cut short, then fail
// with EFBIG, as on a disk that fills in the middle of a write. The signal the kernel sends with
// them is ignored while the limit holds; both are restored after.
class FileSizeLimit {
  public:
    explicit FileSizeLimit(rlim_t bytes) {
        ::getrlimit(RLIMIT_FSIZE, &old_);
        old_handler_ = std::signal(SIGXFSZ, SIG_IGN);
        rlimit lim = old_;
        lim.rlim_cur = bytes;
        ::setrlimit(RLIMIT_FSIZE, &lim);
    }
    ~FileSizeLimit() {
        ::setrlimit(RLIMIT_FSIZE, &old_);
        std::signal(SIGXFSZ, old_handler_);
    }
    FileSizeLimit(const FileSizeLimit&) = delete;
    FileSizeLimit& operator=(const FileSizeLimit&) = delete;

  private:
    rlimit old_{};
    void (*old_handler_)(int) = SIG_DFL;
};

TEST(CaptureFileWriter, AWriteCutShortLeavesTheFileAtItsLastWholeFlush) {
    TempPath path(".pcapng");
    CaptureWriterConfig cfg;
    cfg.flush_bytes = 1000;
    std::string what;
    {
        const FileSizeLimit limit(1500);
        CaptureFileWriter w = CaptureFileWriter::Create(path.path, cfg);
        // 60 header bytes and 132 a frame: the first flush (8 frames, 1116 bytes) fits, the
        // second (1056 bytes) is cut short after 384 bytes, mid-frame.
        for (int i = 0; i < 16 && what.empty(); ++i) {
            try {
                w.WriteFrame(i, std::vector<uint8_t>(100, static_cast<uint8_t>(i)));
            } catch (const std::runtime_error& e) {
                what = e.what();
            }
        }
    }
    ASSERT_NE(what, "") << "no error from a write past the file size limit";
    EXPECT_NE(what.find(path.path), std::string::npos) << what;
    EXPECT_NE(what.find(Strerror(EFBIG)), std::string::npos) << what;
    EXPECT_NE(what.find("1056 bytes lost, the file keeps its first 1116 bytes"), std::string::npos)
        << what;
    // What is on the disk reads to a clean end: the first flush, whole.
    CaptureFileReader r = CaptureFileReader::Open(path.path);
    CaptureRecord rec;
    int frames = 0;
    ReadStatus status = ReadStatus::kRecord;
    while ((status = r.Next(rec)) == ReadStatus::kRecord)
        ++frames;
    EXPECT_EQ(status, ReadStatus::kEnd);
    EXPECT_EQ(frames, 8);
}

// ---------------------------------------------------------------- tshark's verdict

bool HaveTool(const char* name) {
    const std::string cmd = std::string("command -v ") + name + " >/dev/null 2>&1";
    return std::system(cmd.c_str()) == 0;
}

/// Runs a shell command; returns its stdout, sets `status` to its exit status.
std::string RunShell(const std::string& cmd, int& status) {
    std::string out;
    FILE* p = ::popen(cmd.c_str(), "r");
    if (p == nullptr) {
        status = -1;
        return out;
    }
    std::array<char, 4096> buf{};
    size_t n = 0;
    while ((n = std::fread(buf.data(), 1, buf.size(), p)) > 0)
        out.append(buf.data(), n);
    status = ::pclose(p);
    return out;
}

/// A capture with everything the writer makes: M8 over TCP (tagged), Modbus/TCP reads,
/// exceptions and writes, fragmented UDP, a PT record.
void WriteEverything(CaptureFileWriter& w) {
    const int64_t t0 = 1'700'000'000'000'000'000;
    const auto d = M8Stream(8);
    TcpStreamWriter m8(w, M8Client(), M8Server(), {LinkType::kEthernet, {12}});
    m8.Open(t0);
    for (size_t k = 0; k < 8; ++k) {
        m8.Send(t0 + static_cast<int64_t>(k + 1) * 928'000,
                std::span<const uint8_t>(d).subspan(k * 6632, 6632));
    }
    m8.Close(t0 + 9 * 928'000);
    TcpStreamWriter pt(w, PtClient(), PtServer());
    pt.Open(t0 + 100);
    ModbusTcpWriter mb(pt);
    const uint16_t regs[3] = {1, 2, 3};
    mb.Read(t0 + 1'000'000, t0 + 2'000'000, 1, 3, 0, regs);
    mb.Read(t0 + 3'000'000, t0 + 4'000'000, 1, 4, 10, regs);
    mb.ReadException(t0 + 5'000'000, t0 + 6'000'000, 1, 3, 999, 2, 2);
    mb.WriteMultiple(t0 + 7'000'000, t0 + 8'000'000, 1, 0x20, regs);
    pt.Close(t0 + 9'000'000);
    WriteUdp(w, t0 + 10'000'000, M8Server(), M8Client(), M8Stream(1, 3), 55, 1500);
    ModbusExchange ex;
    ex.function_code = 3;
    ex.quantity = 1;
    ex.registers = {7};
    w.WritePtRecord(ex);
}

TEST(CaptureFileWriterTshark, NoMalformedPacketsNoChecksumErrors) {
    if (!HaveTool("tshark"))
        GTEST_SKIP() << "tshark not installed";
    for (FileFormat f : {FileFormat::kPcapng, FileFormat::kPcapMicro, FileFormat::kPcapNano}) {
        TempPath path(f == FileFormat::kPcapng ? ".pcapng" : ".pcap");
        uint64_t frames = 0;
        {
            CaptureWriterConfig cfg;
            cfg.format = f;
            CaptureFileWriter w = CaptureFileWriter::Create(path.path, cfg);
            WriteEverything(w);
            frames = w.frames_written();
        }
        const std::string base = "tshark -n -r " + path.path +
                                 " -o tcp.check_checksum:TRUE -o ip.check_checksum:TRUE"
                                 " -o udp.check_checksum:TRUE";
        int status = 0;
        const std::string bad = RunShell(
            base + " -Y '_ws.malformed || _ws.expert.severity >= error' 2>/dev/null", status);
        EXPECT_EQ(status, 0);
        EXPECT_EQ(bad, "") << "tshark flagged packets in " << path.path;
        // tshark read every frame, and dissected Modbus/TCP from our exchanges.
        const std::string all = RunShell(base + " 2>/dev/null", status);
        // tshark lists the PT record's custom block as a record of its own (pcapng only).
        const uint64_t records = frames + (f == FileFormat::kPcapng ? 1 : 0);
        EXPECT_EQ(static_cast<uint64_t>(std::count(all.begin(), all.end(), '\n')), records)
            << all.substr(all.size() > 400 ? all.size() - 400 : 0);
        const std::string modbus = RunShell(base + " -Y mbtcp 2>/dev/null", status);
        EXPECT_EQ(std::count(modbus.begin(), modbus.end(), '\n'), 8);
    }
}

}  // namespace
}  // namespace hatch::capture
