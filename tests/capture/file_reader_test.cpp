// pcap / pcapng reading, checked against hand-built files and libpcap.
#include "hatch/capture/file_reader.hpp"

#include <gtest/gtest.h>
#include <pcap/pcap.h>

#include <cstring>
#include <fstream>
#include <tuple>
#include <vector>

#include "capture_test_util.hpp"
#include "hatch/capture/capture_writer.hpp"

namespace hatch::capture {
namespace {

using test::TempPath;

std::vector<uint8_t> Bytes(size_t n, uint8_t seed) {
    std::vector<uint8_t> v(n);
    for (size_t i = 0; i < n; ++i)
        v[i] = static_cast<uint8_t>(seed + i * 7);
    return v;
}

struct Read {
    std::vector<CaptureRecord> records;
    std::vector<std::vector<uint8_t>> data;
    ReadStatus end = ReadStatus::kRecord;
};

Read ReadAll(CaptureFileReader& r) {
    Read out;
    CaptureRecord rec;
    for (;;) {
        const ReadStatus s = r.Next(rec);
        if (s != ReadStatus::kRecord) {
            out.end = s;
            return out;
        }
        out.records.push_back(rec);
        out.data.emplace_back(rec.data.begin(), rec.data.end());
    }
}

Read ReadAll(std::span<const uint8_t> image, const FileReaderConfig& cfg = {}) {
    CaptureFileReader r = CaptureFileReader::FromMemory(image, cfg);
    return ReadAll(r);
}

// ---------------------------------------------------------------- classic pcap round trips

class PcapRoundTrip : public ::testing::TestWithParam<std::tuple<FileFormat, bool>> {};

TEST_P(PcapRoundTrip, FramesTimesAndLinkTypeComeBackExactly) {
    const auto [format, big_endian] = GetParam();
    CaptureWriterConfig cfg;
    cfg.format = format;
    cfg.big_endian = big_endian;
    cfg.link_type = LinkType::kLinuxSll2;
    CaptureFileWriter w = CaptureFileWriter::InMemory(cfg);
    // µs multiples so that the µs format is exact too.
    const int64_t times[3] = {1'700'000'000'123'456'000, 1'700'000'001'000'001'000, 5'000};
    const auto a = Bytes(60, 1), b = Bytes(1514, 2), c = Bytes(1, 3);
    w.WriteFrame(times[0], a);
    w.WriteFrame(times[1], b, 2000);  // captured 1514 of 2000 bytes
    w.WriteFrame(times[2], c);

    const Read got = ReadAll(w.bytes());
    ASSERT_EQ(got.end, ReadStatus::kEnd);
    ASSERT_EQ(got.records.size(), 3u);
    EXPECT_EQ(got.data[0], a);
    EXPECT_EQ(got.data[1], b);
    EXPECT_EQ(got.data[2], c);
    for (int i = 0; i < 3; ++i) {
        EXPECT_EQ(got.records[static_cast<size_t>(i)].time_ns, times[i]);
        EXPECT_EQ(got.records[static_cast<size_t>(i)].link_type, 276u);
    }
    EXPECT_EQ(got.records[1].original_length, 2000u);
    CaptureFileReader r = CaptureFileReader::FromMemory(w.bytes());
    CaptureRecord rec;
    ASSERT_EQ(r.Next(rec), ReadStatus::kRecord);
    EXPECT_EQ(r.format(), format);
    // The file really is in the requested order: the magic's 0xA1 byte first or last.
    const size_t magic_at =
        format == FileFormat::kPcapng ? (big_endian ? 8 : 11) : (big_endian ? 0 : 3);
    EXPECT_EQ(w.bytes()[magic_at], format == FileFormat::kPcapng ? 0x1A : 0xA1);
}

INSTANTIATE_TEST_SUITE_P(Formats,
                         PcapRoundTrip,
                         ::testing::Combine(::testing::Values(FileFormat::kPcapMicro,
                                                              FileFormat::kPcapNano,
                                                              FileFormat::kPcapng),
                                            ::testing::Bool()));

TEST(PcapReader, MicrosecondFilesDropSubMicrosecondDigits) {
    CaptureWriterConfig cfg;
    cfg.format = FileFormat::kPcapMicro;
    CaptureFileWriter w = CaptureFileWriter::InMemory(cfg);
    w.WriteFrame(1'000'000'999, Bytes(10, 0));
    const Read got = ReadAll(w.bytes());
    ASSERT_EQ(got.records.size(), 1u);
    EXPECT_EQ(got.records[0].time_ns, 1'000'000'000);
}

// ---------------------------------------------------------------- hand-built pcapng

/// Minimal pcapng builder in either byte order, independent of the writer under test.
struct Png {
    bool be;
    std::vector<uint8_t> out;
    void U16(uint16_t v) {
        uint8_t b[2];
        std::memcpy(b, &v, 2);
        if (be)
            std::swap(b[0], b[1]);
        out.insert(out.end(), b, b + 2);
    }
    void U32(uint32_t v) {
        if (be)
            v = __builtin_bswap32(v);
        uint8_t b[4];
        std::memcpy(b, &v, 4);
        out.insert(out.end(), b, b + 4);
    }
    void Block(uint32_t type, const std::vector<uint8_t>& body_in_order) {
        const auto len = static_cast<uint32_t>(12 + ((body_in_order.size() + 3) & ~size_t{3}));
        U32(type);
        U32(len);
        out.insert(out.end(), body_in_order.begin(), body_in_order.end());
        out.insert(out.end(), (4 - body_in_order.size() % 4) % 4, 0);
        U32(len);
    }
    std::vector<uint8_t> Body(const std::function<void(Png&)>& f) const {
        Png p{be, {}};
        f(p);
        return p.out;
    }
    void Shb() {
        Block(0x0A0D0D0A, Body([](Png& p) {
                  p.U32(0x1A2B3C4D);
                  p.U16(1);
                  p.U16(0);
                  p.U32(0xFFFFFFFF);
                  p.U32(0xFFFFFFFF);
              }));
    }
    void Idb(uint16_t link, int tsresol, int64_t tsoffset_s = 0) {
        Block(1, Body([&](Png& p) {
                  p.U16(link);
                  p.U16(0);
                  p.U32(0);
                  if (tsresol >= 0) {
                      p.U16(9);
                      p.U16(1);
                      p.out.push_back(static_cast<uint8_t>(tsresol));
                      p.out.insert(p.out.end(), 3, 0);
                  }
                  if (tsoffset_s != 0) {
                      p.U16(14);
                      p.U16(8);
                      const auto u = static_cast<uint64_t>(tsoffset_s);
                      if (p.be) {
                          p.U32(static_cast<uint32_t>(u >> 32));
                          p.U32(static_cast<uint32_t>(u));
                      } else {
                          p.U32(static_cast<uint32_t>(u));
                          p.U32(static_cast<uint32_t>(u >> 32));
                      }
                  }
                  p.U32(0);  // opt_endofopt
              }));
    }
    void Epb(uint32_t itf, uint64_t ticks, const std::vector<uint8_t>& data) {
        Block(6, Body([&](Png& p) {
                  p.U32(itf);
                  p.U32(static_cast<uint32_t>(ticks >> 32));
                  p.U32(static_cast<uint32_t>(ticks));
                  p.U32(static_cast<uint32_t>(data.size()));
                  p.U32(static_cast<uint32_t>(data.size()));
                  p.out.insert(p.out.end(), data.begin(), data.end());
                  p.out.insert(p.out.end(), (4 - data.size() % 4) % 4, 0);
              }));
    }
};

class PcapngHandBuilt : public ::testing::TestWithParam<bool> {};

TEST_P(PcapngHandBuilt, InterfacesWithOwnLinkTypeAndResolutionUnknownBlocksSkipped) {
    Png f{GetParam(), {}};
    f.Shb();
    f.Idb(1, -1);                 // Ethernet, default resolution: µs
    f.Idb(276, 0x8A, 100);        // SLL2, 2^-10 s, +100 s offset
    f.Idb(113, 9);                // SLL, ns
    f.Block(0x99, {1, 2, 3, 4});  // unknown block type
    f.Block(4, {0, 0, 0, 0});     // name resolution block: skipped
    f.Epb(0, 1'700'000'000'123'456ull, Bytes(42, 9));
    f.Epb(1, 5 * 1024 + 512, Bytes(7, 1));
    f.Epb(2, 123'456'789'012ull, Bytes(64, 5));
    f.Epb(7, 1, Bytes(4, 0));  // no such interface
    const Read got = ReadAll(f.out);
    ASSERT_EQ(got.end, ReadStatus::kEnd);
    ASSERT_EQ(got.records.size(), 3u);
    EXPECT_EQ(got.records[0].link_type, 1u);
    EXPECT_EQ(got.records[0].time_ns, 1'700'000'000'123'456'000);
    EXPECT_EQ(got.data[0], Bytes(42, 9));
    EXPECT_EQ(got.records[1].link_type, 276u);
    EXPECT_EQ(got.records[1].interface_id, 1u);
    EXPECT_EQ(got.records[1].time_ns, 105'500'000'000);  // 5.5 s + 100 s offset
    EXPECT_EQ(got.data[1], Bytes(7, 1));
    EXPECT_EQ(got.records[2].link_type, 113u);
    EXPECT_EQ(got.records[2].time_ns, 123'456'789'012);
    CaptureFileReader r = CaptureFileReader::FromMemory(f.out);
    (void)ReadAll(r);
    EXPECT_EQ(r.stats().blocks_skipped, 2u);
    EXPECT_EQ(r.stats().frames_bad_interface, 1u);
    EXPECT_EQ(r.stats().interfaces, 3u);
}

INSTANTIATE_TEST_SUITE_P(ByteOrders, PcapngHandBuilt, ::testing::Bool());

TEST(PcapngReader, SimpleAndObsoletePacketBlocks) {
    Png f{false, {}};
    f.Shb();
    f.Idb(1, 9);
    const auto a = Bytes(30, 4);
    f.Epb(0, 500, Bytes(8, 1));
    // SPB: original length + data, no timestamp (the last one is kept).
    f.Block(3, f.Body([&](Png& p) {
        p.U32(static_cast<uint32_t>(a.size()));
        p.out.insert(p.out.end(), a.begin(), a.end());
    }));
    // OPB: 16-bit interface, 16-bit drops, then as an EPB.
    f.Block(2, f.Body([&](Png& p) {
        p.U16(0);
        p.U16(0);
        p.U32(0);
        p.U32(777);
        p.U32(static_cast<uint32_t>(a.size()));
        p.U32(static_cast<uint32_t>(a.size()));
        p.out.insert(p.out.end(), a.begin(), a.end());
    }));
    const Read got = ReadAll(f.out);
    ASSERT_EQ(got.end, ReadStatus::kEnd);
    ASSERT_EQ(got.records.size(), 3u);
    EXPECT_EQ(got.records[1].time_ns, 500);
    EXPECT_EQ(got.data[1], a);
    EXPECT_EQ(got.records[2].time_ns, 777);
    EXPECT_EQ(got.data[2], a);
}

TEST(PcapngReader, SecondSectionResetsInterfacesAndByteOrder) {
    Png a{false, {}};
    a.Shb();
    a.Idb(1, 9);
    a.Epb(0, 10, Bytes(20, 1));
    Png b{true, {}};
    b.Shb();
    b.Idb(228, 6);
    b.Epb(0, 10, Bytes(20, 2));
    std::vector<uint8_t> both = a.out;
    both.insert(both.end(), b.out.begin(), b.out.end());
    const Read got = ReadAll(both);
    ASSERT_EQ(got.records.size(), 2u);
    EXPECT_EQ(got.records[0].time_ns, 10);
    EXPECT_EQ(got.records[1].time_ns, 10'000);
    EXPECT_EQ(got.records[1].link_type, 228u);
}

TEST(PcapngReader, OversizeBlocksAreSkippedWithoutBuffering) {
    Png f{false, {}};
    f.Shb();
    f.Idb(1, 9);
    f.Epb(0, 1, Bytes(2000, 1));
    f.Epb(0, 2, Bytes(100, 2));
    FileReaderConfig cfg;
    cfg.max_block_bytes = 1024;
    CaptureFileReader r = CaptureFileReader::FromMemory(f.out, cfg);
    const Read got = ReadAll(r);
    ASSERT_EQ(got.records.size(), 1u);
    EXPECT_EQ(got.records[0].time_ns, 2);
    EXPECT_EQ(r.stats().blocks_oversize, 1u);
}

TEST(PcapngReader, CustomBlocksAreHandedOverWithTheirPen) {
    CaptureFileWriter w = CaptureFileWriter::InMemory();
    const std::vector<uint8_t> payload = {1, 2, 3, 4, 5};
    ASSERT_TRUE(w.WriteCustom(12345, payload));
    const Read got = ReadAll(w.bytes());
    ASSERT_EQ(got.records.size(), 1u);
    EXPECT_EQ(got.records[0].kind, CaptureRecord::Kind::kCustom);
    EXPECT_EQ(got.records[0].custom_pen, 12345u);
    // The block pads to 4 bytes; the payload's own format says where it ends.
    ASSERT_GE(got.data[0].size(), payload.size());
    EXPECT_TRUE(std::equal(payload.begin(), payload.end(), got.data[0].begin()));
}

// ---------------------------------------------------------------- damaged files

TEST(CaptureReaderDamage, TruncatedInsideARecordReturnsTheFramesBeforeIt) {
    for (FileFormat format : {FileFormat::kPcapMicro, FileFormat::kPcapng}) {
        CaptureWriterConfig cfg;
        cfg.format = format;
        CaptureFileWriter w = CaptureFileWriter::InMemory(cfg);
        w.WriteFrame(1000, Bytes(100, 1));
        w.WriteFrame(2000, Bytes(100, 2));
        std::vector<uint8_t> cut(w.bytes().begin(), w.bytes().end() - 50);
        const Read got = ReadAll(cut);
        EXPECT_EQ(got.end, ReadStatus::kTruncated);
        ASSERT_EQ(got.records.size(), 1u);
        EXPECT_EQ(got.data[0], Bytes(100, 1));
    }
}

TEST(CaptureReaderDamage, EmptyGarbageAndAbsurdLengths) {
    EXPECT_EQ(ReadAll(std::span<const uint8_t>()).end, ReadStatus::kTruncated);
    const std::vector<uint8_t> garbage = {'h', 'e', 'l', 'l', 'o', ' ', 'w', 'o', 'r', 'l', 'd'};
    EXPECT_EQ(ReadAll(garbage).end, ReadStatus::kCorrupt);

    CaptureWriterConfig cfg;
    cfg.format = FileFormat::kPcapNano;
    CaptureFileWriter w = CaptureFileWriter::InMemory(cfg);
    w.WriteFrame(1, Bytes(10, 1));
    std::vector<uint8_t> bad = w.bytes();
    bad[24 + 8 + 3] = 0x7F;  // caplen of record 1 now ~2 GB
    const Read got = ReadAll(bad);
    EXPECT_EQ(got.end, ReadStatus::kCorrupt);
    EXPECT_TRUE(got.records.empty());

    Png f{false, {}};
    f.Shb();
    f.Idb(1, 9);
    f.Epb(0, 1, Bytes(8, 1));
    f.out[f.out.size() - 1] ^= 0x10;  // trailing length disagrees with the leading one
    EXPECT_EQ(ReadAll(f.out).end, ReadStatus::kCorrupt);
}

// Where reading stopped, as a replay names it: the offset of the record that is cut or bad. By
// hand for classic pcap: a 24-byte file header, then 16 bytes of record header and the frame.
TEST(CaptureReaderDamage, TheEndOffsetIsTheStartOfTheRecordThatIsCutOrBad) {
    CaptureWriterConfig cfg;
    cfg.format = FileFormat::kPcapMicro;
    CaptureFileWriter w = CaptureFileWriter::InMemory(cfg);
    w.WriteFrame(1000, Bytes(100, 1));
    w.WriteFrame(2000, Bytes(100, 2));
    const std::vector<uint8_t> cut(w.bytes().begin(), w.bytes().end() - 50);
    TempPath path(".pcap");
    {
        std::ofstream out(path.path, std::ios::binary);
        out.write(reinterpret_cast<const char*>(cut.data()),
                  static_cast<std::streamsize>(cut.size()));
    }
    FileReaderConfig small;
    small.read_buffer_bytes = 64;  // the offset must not depend on what is buffered
    std::vector<CaptureFileReader> readers;
    readers.push_back(CaptureFileReader::FromMemory(cut));
    readers.push_back(CaptureFileReader::Open(path.path));
    readers.push_back(CaptureFileReader::Open(path.path, small));
    for (CaptureFileReader& r : readers) {
        EXPECT_EQ(ReadAll(r).end, ReadStatus::kTruncated);
        EXPECT_EQ(r.stats().end_offset, 24u + 16u + 100u);
    }
    std::vector<uint8_t> bad = w.bytes();
    bad[24 + 8 + 3] = 0x7F;  // caplen of record 1 now ~2 GB
    CaptureFileReader r = CaptureFileReader::FromMemory(bad);
    EXPECT_EQ(ReadAll(r).end, ReadStatus::kCorrupt);
    EXPECT_EQ(r.stats().end_offset, 24u);
    CaptureFileReader whole = CaptureFileReader::FromMemory(w.bytes());
    EXPECT_EQ(ReadAll(whole).end, ReadStatus::kEnd);
    EXPECT_EQ(whole.stats().end_offset, w.bytes().size());
}

TEST(CaptureReaderFile, SmallReadBufferGivesTheSameRecordsAsMemory) {
    TempPath path(".pcapng");
    {
        CaptureFileWriter w = CaptureFileWriter::Create(path.path);
        for (int i = 0; i < 50; ++i) {
            w.WriteFrame(i * 1000,
                         Bytes(static_cast<size_t>(10 + i * 37), static_cast<uint8_t>(i)));
        }
    }
    FileReaderConfig cfg;
    cfg.read_buffer_bytes = 64;  // every block needs a refill, many need the buffer to grow
    CaptureFileReader r = CaptureFileReader::Open(path.path, cfg);
    const Read got = ReadAll(r);
    ASSERT_EQ(got.end, ReadStatus::kEnd);
    ASSERT_EQ(got.records.size(), 50u);
    for (size_t i = 0; i < 50; ++i) {
        EXPECT_EQ(got.data[i], Bytes(10 + i * 37, static_cast<uint8_t>(i)));
        EXPECT_EQ(got.records[i].time_ns, static_cast<int64_t>(i) * 1000);
    }
    EXPECT_THROW(CaptureFileReader::Open("/nonexistent/x.pcap"), std::runtime_error);
}

// ---------------------------------------------------------------- against libpcap

struct PcapFrame {
    int64_t time_ns;
    std::vector<uint8_t> data;
};

/// libpcap's view of a file (ns precision); `error` set when libpcap gave up.
std::vector<PcapFrame> ReadWithLibpcap(const std::string& path, bool& error) {
    char errbuf[PCAP_ERRBUF_SIZE] = {};
    std::vector<PcapFrame> out;
    error = false;
    pcap_t* p =
        pcap_open_offline_with_tstamp_precision(path.c_str(), PCAP_TSTAMP_PRECISION_NANO, errbuf);
    if (p == nullptr) {
        error = true;
        return out;
    }
    pcap_pkthdr* h = nullptr;
    const u_char* data = nullptr;
    int rc = 0;
    while ((rc = pcap_next_ex(p, &h, &data)) == 1) {
        out.push_back({static_cast<int64_t>(h->ts.tv_sec) * 1000000000 + h->ts.tv_usec,
                       std::vector<uint8_t>(data, data + h->caplen)});
    }
    error = rc == PCAP_ERROR;
    pcap_close(p);
    return out;
}

TEST(CaptureReaderVsLibpcap, SameFramesAndNanosecondTimesOnSingleLinkFiles) {
    for (FileFormat format : {FileFormat::kPcapNano, FileFormat::kPcapng}) {
        for (bool be : {false, true}) {
            TempPath path(".cap");
            {
                CaptureWriterConfig cfg;
                cfg.format = format;
                cfg.big_endian = be;
                CaptureFileWriter w = CaptureFileWriter::Create(path.path, cfg);
                for (int i = 0; i < 20; ++i) {
                    w.WriteFrame(1'700'000'000'000'000'000 + i * 123'457,
                                 Bytes(static_cast<size_t>(60 + i), static_cast<uint8_t>(i)));
                }
            }
            bool error = false;
            const auto theirs = ReadWithLibpcap(path.path, error);
            EXPECT_FALSE(error);
            CaptureFileReader r = CaptureFileReader::Open(path.path);
            const Read ours = ReadAll(r);
            ASSERT_EQ(ours.records.size(), theirs.size());
            for (size_t i = 0; i < theirs.size(); ++i) {
                EXPECT_EQ(ours.records[i].time_ns, theirs[i].time_ns);
                EXPECT_EQ(ours.data[i], theirs[i].data);
            }
        }
    }
}

// The reason this room parses pcapng itself (file_reader.hpp): a file with an Ethernet and a
// Linux-cooked interface, as dumpcap writes for `-i eth0 -i any`, is refused by libpcap 1.10.
TEST(CaptureReaderVsLibpcap, MixedLinkTypesReadHereButNotByLibpcap) {
    TempPath path(".pcapng");
    {
        CaptureFileWriter w = CaptureFileWriter::Create(path.path);
        const uint32_t sll2 = w.AddInterface(LinkType::kLinuxSll2);
        w.WriteFrame(1000, Bytes(60, 1), 0, 0);
        w.WriteFrame(2000, Bytes(60, 2), 0, sll2);
        w.WriteFrame(3000, Bytes(60, 3), 0, 0);
    }
    bool error = false;
    const auto theirs = ReadWithLibpcap(path.path, error);
    EXPECT_TRUE(error || theirs.size() < 3u);
    CaptureFileReader r = CaptureFileReader::Open(path.path);
    const Read ours = ReadAll(r);
    ASSERT_EQ(ours.end, ReadStatus::kEnd);
    ASSERT_EQ(ours.records.size(), 3u);
    EXPECT_EQ(ours.records[0].link_type, 1u);
    EXPECT_EQ(ours.records[1].link_type, 276u);
    EXPECT_EQ(ours.records[2].link_type, 1u);
}

}  // namespace
}  // namespace hatch::capture
