// pcap and pcapng reader (the formats: drivers/capture/README.md).
//
// Why our own block parser rather than libpcap: libpcap 1.10's pcapng reader refuses a file whose
// interfaces have different link types (dumpcap writes such files when it records `any` plus a
// physical interface), hands back timestamps only in µs or ns chosen per file, and hides custom
// blocks, which carry `record`'s serial PT samples (README.md). The formats are small and
// exactly specified (pcap: 24-byte header + 16-byte records; pcapng: type/length-framed blocks),
// so parsing them here is exact, streams in constant memory, and fuzzes well.
// file_reader_test.cpp checks both claims against libpcap itself.
#pragma once

#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <vector>

namespace hatch::capture {

/// LINKTYPE_* values as they appear in capture files (tcpdump.org/linktypes.html).
enum class LinkType : uint32_t {
    kNull = 0,         ///< BSD loopback: 4-byte address family in the capturing host's order
    kEthernet = 1,     ///< Ethernet II, possibly 802.1Q / 802.1ad tagged
    kRaw = 101,        ///< raw IP, version from the first nibble
    kLoop = 108,       ///< OpenBSD loopback: address family in network order
    kLinuxSll = 113,   ///< Linux cooked v1 (16-byte header)
    kIpv4 = 228,       ///< raw IPv4
    kLinuxSll2 = 276,  ///< Linux cooked v2 (20-byte header)
};

enum class FileFormat : uint8_t { kPcapMicro, kPcapNano, kPcapng };

/// Reader settings; every size is a bound against a corrupt file (never allocate from it).
struct FileReaderConfig {
    uint32_t max_frame_bytes = 262144;      ///< larger pcap records mean a corrupt file
    uint32_t max_block_bytes = 16u << 20;   ///< larger pcapng blocks are skipped unread
    uint32_t read_buffer_bytes = 4u << 20;  ///< file read chunk
};

/// One record of a capture: a frame, or a custom block (pcapng only).
struct CaptureRecord {
    enum class Kind : uint8_t { kFrame, kCustom };
    Kind kind = Kind::kFrame;
    int64_t time_ns = 0;            ///< capture time, ns since the UNIX epoch
    uint32_t link_type = 0;         ///< LINKTYPE_* of the frame's interface
    uint32_t interface_id = 0;      ///< pcapng interface (0 for pcap)
    uint32_t original_length = 0;   ///< the frame's length on the wire (>= data.size())
    uint32_t custom_pen = 0;        ///< kCustom: the block's Private Enterprise Number
    std::span<const uint8_t> data;  ///< frame bytes or custom payload; valid until the next Next()
};

enum class ReadStatus : uint8_t {
    kRecord,     ///< `record` holds the next record
    kEnd,        ///< clean end of file
    kTruncated,  ///< the file ends inside a header or a record (e.g. tcpdump was killed)
    kCorrupt,    ///< a length or magic that cannot be resynchronised from
    kIoError,
};

/// What the reader saw, by reason.
struct FileReaderStats {
    uint64_t frames = 0;
    uint64_t custom_blocks = 0;
    uint64_t sections = 0;               ///< pcapng section header blocks
    uint64_t interfaces = 0;             ///< pcapng interface description blocks
    uint64_t blocks_skipped = 0;         ///< unknown or uninteresting pcapng blocks (NRB, ISB, ...)
    uint64_t blocks_oversize = 0;        ///< pcapng blocks above max_block_bytes, skipped
    uint64_t frames_bad_interface = 0;   ///< EPB naming an interface no IDB described
    uint64_t frames_caplen_clamped = 0;  ///< caplen > original length: clamped to the block
    uint64_t timestamps_bad = 0;         ///< µs/ns field out of range or overflowing int64 ns
    uint64_t bytes_read = 0;
    /// Where reading stopped: the file offset of the unit (header, record or block) that was
    /// truncated or corrupt, or of the end. Set when Next() first returns anything but kRecord.
    uint64_t end_offset = 0;
};

/// Streams records out of a pcap or pcapng file or memory buffer, in file order.
class CaptureFileReader {
  public:
    /// Opens a file; throws std::runtime_error naming the path when it cannot be opened.
    static CaptureFileReader Open(const std::string& path, const FileReaderConfig& config = {});
    /// Reads from memory the caller keeps alive for the reader's lifetime (tests, fuzzing).
    static CaptureFileReader FromMemory(std::span<const uint8_t> bytes,
                                        const FileReaderConfig& config = {});

    CaptureFileReader(CaptureFileReader&&) noexcept;
    CaptureFileReader& operator=(CaptureFileReader&&) noexcept;
    ~CaptureFileReader();

    /// The next record; never throws, never reads outside the file.
    ReadStatus Next(CaptureRecord& record);

    /// Known after the first Next(); kPcapng until then.
    FileFormat format() const;
    const FileReaderStats& stats() const;

  private:
    struct Impl;
    explicit CaptureFileReader(std::unique_ptr<Impl> impl);
    std::unique_ptr<Impl> impl_;
};

}  // namespace hatch::capture
