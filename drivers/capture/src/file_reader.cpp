// pcap / pcapng parsing by hand; file_reader.hpp says why not libpcap.
#include "hatch/capture/file_reader.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <stdexcept>
#include <utility>

#include "bytes.hpp"

namespace hatch::capture {

using detail::Load16;
using detail::Load32;
using detail::LoadLe32;

namespace {

__extension__ typedef __int128 Int128;

constexpr uint32_t kPcapMagicMicro = 0xA1B2C3D4u;
constexpr uint32_t kPcapMagicNano = 0xA1B23C4Du;
constexpr uint32_t kBlockShb = 0x0A0D0D0Au;
constexpr uint32_t kBlockIdb = 0x00000001u;
constexpr uint32_t kBlockOpb = 0x00000002u;  // obsolete packet block, still written by old tools
constexpr uint32_t kBlockSpb = 0x00000003u;
constexpr uint32_t kBlockEpb = 0x00000006u;
constexpr uint32_t kBlockCustomCopy = 0x00000BADu;
constexpr uint32_t kBlockCustomNoCopy = 0x40000BADu;
constexpr uint32_t kByteOrderMagic = 0x1A2B3C4Du;
constexpr size_t kMaxInterfaces = 4096;  // bound on IDBs per section (memory)
constexpr uint16_t kOptTsresol = 9;
constexpr uint16_t kOptTsoffset = 14;

/// pcapng timestamp ticks to ns since the epoch. tsresol: MSB clear → 10^-v s, set → 2^-v s
/// (pcapng spec, if_tsresol). False when the value does not fit in int64 ns.
bool TicksToNs(uint64_t ticks, uint8_t tsresol, int64_t offset_s, int64_t& out_ns) {
    Int128 ns = 0;
    const unsigned v = tsresol & 0x7Fu;
    if ((tsresol & 0x80u) == 0) {
        if (v <= 9) {
            Int128 scale = 1;
            for (unsigned i = v; i < 9; ++i)
                scale *= 10;
            ns = static_cast<Int128>(ticks) * scale;
        } else if (v <= 38) {
            Int128 div = 1;
            for (unsigned i = 9; i < v; ++i)
                div *= 10;
            ns = static_cast<Int128>(ticks) / div;
        } else {
            return false;
        }
    } else {
        if (v > 63)
            return false;
        ns = (static_cast<Int128>(ticks) * 1000000000) >> v;
    }
    ns += static_cast<Int128>(offset_s) * 1000000000;
    if (ns > static_cast<Int128>(INT64_MAX) || ns < static_cast<Int128>(INT64_MIN))
        return false;
    out_ns = static_cast<int64_t>(ns);
    return true;
}

struct Interface {
    uint32_t link_type = 0;
    uint32_t snaplen = 0;
    uint8_t tsresol = 6;  // pcapng default: µs
    int64_t tsoffset_s = 0;
};

}  // namespace

struct CaptureFileReader::Impl {
    FileReaderConfig cfg;
    int fd = -1;
    bool from_memory = false;
    std::span<const uint8_t> mem;
    std::vector<uint8_t> buf;
    size_t pos = 0;
    size_t end = 0;
    bool io_error = false;
    bool eof = false;

    bool started = false;
    bool finished = false;
    ReadStatus final_status = ReadStatus::kEnd;
    FileFormat format = FileFormat::kPcapng;
    bool big_endian = false;  // of the pcap file or the current pcapng section
    uint32_t pcap_link_type = 0;
    std::vector<Interface> interfaces;
    int64_t last_time_ns = 0;
    FileReaderStats stats;

    ~Impl() {
        if (fd >= 0)
            ::close(fd);
    }

    const uint8_t* Cursor() const { return (from_memory ? mem.data() : buf.data()) + pos; }
    size_t Available() const { return end - pos; }

    /// Makes n bytes available at the cursor; false at end of data (or on an I/O error).
    bool Ensure(size_t n) {
        if (Available() >= n)
            return true;
        if (from_memory || eof || io_error)
            return false;
        if (pos > 0) {
            std::memmove(buf.data(), buf.data() + pos, Available());
            end -= pos;
            pos = 0;
        }
        if (buf.size() < n)
            buf.resize(std::max<size_t>(n, cfg.read_buffer_bytes));
        while (end < n) {
            const ssize_t got = ::read(fd, buf.data() + end, buf.size() - end);
            if (got < 0) {
                if (errno == EINTR)
                    continue;
                io_error = true;
                return false;
            }
            if (got == 0) {
                eof = true;
                return false;
            }
            end += static_cast<size_t>(got);
            stats.bytes_read += static_cast<uint64_t>(got);
        }
        return true;
    }

    /// Skips n bytes without buffering them; false when the data ends first.
    bool Skip(uint64_t n) {
        while (n > 0) {
            if (Available() == 0 && !Ensure(1))
                return false;
            const size_t step = static_cast<size_t>(std::min<uint64_t>(n, Available()));
            pos += step;
            n -= step;
        }
        return true;
    }

    /// The status when Ensure failed: nothing left is a clean end, part of a unit is truncation.
    ReadStatus ShortStatus() const {
        if (io_error)
            return ReadStatus::kIoError;
        return Available() == 0 ? ReadStatus::kEnd : ReadStatus::kTruncated;
    }

    ReadStatus Finish(ReadStatus status) {
        finished = true;
        final_status = status;
        // The cursor is at the start of the unit being read: its offset in the file is what
        // was read from the file less what is still buffered.
        stats.end_offset = from_memory ? pos : stats.bytes_read - Available();
        return status;
    }

    ReadStatus Start();
    ReadStatus NextPcap(CaptureRecord& record);
    ReadStatus NextPcapng(CaptureRecord& record);
    bool ParseIdb(const uint8_t* block, uint32_t length);
    void FrameFromBlock(CaptureRecord& record,
                        uint32_t interface_id,
                        uint64_t ticks,
                        bool has_time,
                        const uint8_t* data,
                        uint32_t caplen,
                        uint32_t original_length);
};

ReadStatus CaptureFileReader::Impl::Start() {
    started = true;
    if (!Ensure(4))
        return Finish(io_error ? ReadStatus::kIoError : ReadStatus::kTruncated);
    const uint32_t magic = LoadLe32(Cursor());
    if (magic == kBlockShb) {
        format = FileFormat::kPcapng;
        return ReadStatus::kRecord;  // the SHB is parsed as an ordinary block
    }
    if (magic == kPcapMagicMicro || magic == detail::Swap32(kPcapMagicMicro)) {
        format = FileFormat::kPcapMicro;
    } else if (magic == kPcapMagicNano || magic == detail::Swap32(kPcapMagicNano)) {
        format = FileFormat::kPcapNano;
    } else {
        return Finish(ReadStatus::kCorrupt);
    }
    big_endian =
        (magic == detail::Swap32(kPcapMagicMicro) || magic == detail::Swap32(kPcapMagicNano));
    if (!Ensure(24))
        return Finish(io_error ? ReadStatus::kIoError : ReadStatus::kTruncated);
    const uint8_t* h = Cursor();
    if (Load16(h + 4, big_endian) != 2)
        return Finish(ReadStatus::kCorrupt);
    // The link type is the low 16 bits; the upper bits may carry FCS information (pcap spec).
    pcap_link_type = Load32(h + 20, big_endian) & 0xFFFFu;
    pos += 24;
    return ReadStatus::kRecord;
}

void CaptureFileReader::Impl::FrameFromBlock(CaptureRecord& record,
                                             uint32_t interface_id,
                                             uint64_t ticks,
                                             bool has_time,
                                             const uint8_t* data,
                                             uint32_t caplen,
                                             uint32_t original_length) {
    const Interface& itf = interfaces[interface_id];
    if (has_time) {
        int64_t ns = 0;
        if (TicksToNs(ticks, itf.tsresol, itf.tsoffset_s, ns)) {
            last_time_ns = ns;
        } else {
            ++stats.timestamps_bad;
        }
    }
    if (caplen > original_length) {
        ++stats.frames_caplen_clamped;
        original_length = caplen;
    }
    record.kind = CaptureRecord::Kind::kFrame;
    record.time_ns = last_time_ns;
    record.link_type = itf.link_type;
    record.interface_id = interface_id;
    record.original_length = original_length;
    record.custom_pen = 0;
    record.data = std::span<const uint8_t>(data, caplen);
    ++stats.frames;
}

ReadStatus CaptureFileReader::Impl::NextPcap(CaptureRecord& record) {
    if (!Ensure(16))
        return Finish(ShortStatus());
    const uint8_t* h = Cursor();
    const uint32_t sec = Load32(h, big_endian);
    const uint32_t frac = Load32(h + 4, big_endian);
    const uint32_t caplen = Load32(h + 8, big_endian);
    uint32_t original_length = Load32(h + 12, big_endian);
    // A record longer than any snaplen means the file is corrupt: the next header cannot be
    // found again, so stop rather than guess.
    if (caplen > cfg.max_frame_bytes)
        return Finish(ReadStatus::kCorrupt);
    if (!Ensure(16 + static_cast<size_t>(caplen))) {
        return Finish(io_error ? ReadStatus::kIoError : ReadStatus::kTruncated);
    }
    h = Cursor();
    const bool nano = format == FileFormat::kPcapNano;
    if (frac >= (nano ? 1000000000u : 1000000u))
        ++stats.timestamps_bad;
    last_time_ns =
        static_cast<int64_t>(sec) * 1000000000 + static_cast<int64_t>(frac) * (nano ? 1 : 1000);
    if (caplen > original_length) {
        ++stats.frames_caplen_clamped;
        original_length = caplen;
    }
    record.kind = CaptureRecord::Kind::kFrame;
    record.time_ns = last_time_ns;
    record.link_type = pcap_link_type;
    record.interface_id = 0;
    record.original_length = original_length;
    record.custom_pen = 0;
    record.data = std::span<const uint8_t>(h + 16, caplen);
    pos += 16 + static_cast<size_t>(caplen);
    ++stats.frames;
    return ReadStatus::kRecord;
}

bool CaptureFileReader::Impl::ParseIdb(const uint8_t* block, uint32_t length) {
    if (length < 20)
        return false;
    Interface itf;
    itf.link_type = Load16(block + 8, big_endian);
    itf.snaplen = Load32(block + 12, big_endian);
    // Options run from offset 16 to the trailing length; each is code, length, value padded to 4.
    size_t off = 16;
    const size_t limit = length - 4;
    while (off + 4 <= limit) {
        const uint16_t code = Load16(block + off, big_endian);
        const uint16_t len = Load16(block + off + 2, big_endian);
        off += 4;
        if (code == 0)
            break;
        if (off + len > limit)
            break;  // a bad option ends the option list, not the file
        if (code == kOptTsresol && len >= 1)
            itf.tsresol = block[off];
        if (code == kOptTsoffset && len >= 8) {
            itf.tsoffset_s = static_cast<int64_t>(detail::Load64(block + off, big_endian));
        }
        off += (static_cast<size_t>(len) + 3u) & ~size_t{3};
    }
    if (interfaces.size() >= kMaxInterfaces)
        return false;
    interfaces.push_back(itf);
    ++stats.interfaces;
    return true;
}

ReadStatus CaptureFileReader::Impl::NextPcapng(CaptureRecord& record) {
    for (;;) {
        if (!Ensure(8))
            return Finish(ShortStatus());
        uint32_t type = LoadLe32(Cursor());
        if (type == kBlockShb) {
            // The section's byte order comes from its byte-order magic, after type and length.
            if (!Ensure(12))
                return Finish(io_error ? ReadStatus::kIoError : ReadStatus::kTruncated);
            const uint32_t bom = LoadLe32(Cursor() + 8);
            if (bom == kByteOrderMagic) {
                big_endian = false;
            } else if (bom == detail::Swap32(kByteOrderMagic)) {
                big_endian = true;
            } else {
                return Finish(ReadStatus::kCorrupt);
            }
            interfaces.clear();
        } else {
            type = Load32(Cursor(), big_endian);
        }
        const uint32_t length = Load32(Cursor() + 4, big_endian);
        if (length < 12 || length % 4 != 0)
            return Finish(ReadStatus::kCorrupt);
        if (length > cfg.max_block_bytes) {
            if (type == kBlockShb)
                return Finish(ReadStatus::kCorrupt);
            ++stats.blocks_oversize;
            if (!Skip(length))
                return Finish(io_error ? ReadStatus::kIoError : ReadStatus::kTruncated);
            continue;
        }
        if (!Ensure(length))
            return Finish(io_error ? ReadStatus::kIoError : ReadStatus::kTruncated);
        const uint8_t* b = Cursor();
        if (Load32(b + length - 4, big_endian) != length)
            return Finish(ReadStatus::kCorrupt);
        pos += length;  // the block stays in the buffer until the next Ensure()
        const uint32_t body_end = length - 4;

        switch (type) {
            case kBlockShb:
                if (length < 28 || Load16(b + 12, big_endian) != 1)
                    return Finish(ReadStatus::kCorrupt);
                ++stats.sections;
                break;
            case kBlockIdb:
                if (!ParseIdb(b, length))
                    ++stats.blocks_skipped;
                break;
            case kBlockEpb:
            case kBlockOpb: {
                if (body_end < 28) {
                    ++stats.blocks_skipped;
                    break;
                }
                const bool epb = type == kBlockEpb;
                const uint32_t itf = epb ? Load32(b + 8, big_endian) : Load16(b + 8, big_endian);
                const uint64_t ticks = (static_cast<uint64_t>(Load32(b + 12, big_endian)) << 32) |
                                       Load32(b + 16, big_endian);
                const uint32_t caplen = Load32(b + 20, big_endian);
                const uint32_t orig = Load32(b + 24, big_endian);
                if (itf >= interfaces.size()) {
                    ++stats.frames_bad_interface;
                    break;
                }
                if (caplen > body_end - 28) {  // data would run past the block
                    ++stats.blocks_skipped;
                    break;
                }
                FrameFromBlock(record, itf, ticks, true, b + 28, caplen, orig);
                return ReadStatus::kRecord;
            }
            case kBlockSpb: {
                if (interfaces.empty()) {
                    ++stats.frames_bad_interface;
                    break;
                }
                const uint32_t orig = Load32(b + 8, big_endian);
                uint32_t caplen = std::min(orig, body_end - 12);
                if (interfaces[0].snaplen != 0)
                    caplen = std::min(caplen, interfaces[0].snaplen);
                FrameFromBlock(record, 0, 0, false, b + 12, caplen, orig);
                return ReadStatus::kRecord;
            }
            case kBlockCustomCopy:
            case kBlockCustomNoCopy:
                if (body_end < 12) {
                    ++stats.blocks_skipped;
                    break;
                }
                record.kind = CaptureRecord::Kind::kCustom;
                record.time_ns = last_time_ns;
                record.link_type = 0;
                record.interface_id = 0;
                record.original_length = body_end - 12;
                record.custom_pen = Load32(b + 8, big_endian);
                record.data = std::span<const uint8_t>(b + 12, body_end - 12);
                ++stats.custom_blocks;
                return ReadStatus::kRecord;
            default:
                ++stats.blocks_skipped;
                break;
        }
    }
}

CaptureFileReader::CaptureFileReader(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
CaptureFileReader::CaptureFileReader(CaptureFileReader&&) noexcept = default;
CaptureFileReader& CaptureFileReader::operator=(CaptureFileReader&&) noexcept = default;
CaptureFileReader::~CaptureFileReader() = default;

CaptureFileReader CaptureFileReader::Open(const std::string& path, const FileReaderConfig& config) {
    auto impl = std::make_unique<Impl>();
    impl->cfg = config;
    impl->fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
    if (impl->fd < 0) {
        throw std::runtime_error("capture: cannot open '" + path + "': " + std::strerror(errno));
    }
    impl->buf.resize(std::max<size_t>(config.read_buffer_bytes, 64));
    return CaptureFileReader(std::move(impl));
}

CaptureFileReader CaptureFileReader::FromMemory(std::span<const uint8_t> bytes,
                                                const FileReaderConfig& config) {
    auto impl = std::make_unique<Impl>();
    impl->cfg = config;
    impl->from_memory = true;
    impl->mem = bytes;
    impl->end = bytes.size();
    impl->stats.bytes_read = bytes.size();
    return CaptureFileReader(std::move(impl));
}

ReadStatus CaptureFileReader::Next(CaptureRecord& record) {
    Impl& m = *impl_;
    if (m.finished)
        return m.final_status;
    if (!m.started) {
        const ReadStatus s = m.Start();
        if (s != ReadStatus::kRecord)
            return s;
    }
    return m.format == FileFormat::kPcapng ? m.NextPcapng(record) : m.NextPcap(record);
}

FileFormat CaptureFileReader::format() const {
    return impl_->format;
}
const FileReaderStats& CaptureFileReader::stats() const {
    return impl_->stats;
}

}  // namespace hatch::capture
