#include "hatch/capture/capture_writer.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <stdexcept>
#include <utility>

#include "bytes.hpp"
#include "hatch/capture/packet_decode.hpp"
#include "hatch/capture/pt_record.hpp"

namespace hatch::capture {

using detail::StoreBe16;
using detail::StoreBe32;

namespace {

constexpr uint8_t kProtoTcp = 6;
constexpr uint8_t kProtoUdp = 17;
constexpr uint16_t kEtherIpv4 = 0x0800;
constexpr size_t kMinEthernetFrame = 60;  // without FCS: shorter frames are padded on the wire

size_t Pad4(size_t n) {
    return (n + 3u) & ~size_t{3};
}

std::vector<uint8_t> Concat(std::span<const uint8_t> head, std::span<const uint8_t> tail) {
    std::vector<uint8_t> v;
    v.reserve(head.size() + tail.size());
    v.insert(v.end(), head.begin(), head.end());
    v.insert(v.end(), tail.begin(), tail.end());
    return v;
}

void PushBe16(std::vector<uint8_t>& v, uint16_t x) {
    v.push_back(static_cast<uint8_t>(x >> 8));
    v.push_back(static_cast<uint8_t>(x));
}

/// RFC 768 / RFC 9293 checksum: pseudo-header + a header's partial sum + the payload.
uint16_t PseudoChecksum(uint32_t src,
                        uint32_t dst,
                        uint8_t protocol,
                        size_t l4_length,
                        uint16_t header_sum,
                        std::span<const uint8_t> payload) {
    const uint32_t pseudo = (src >> 16) + (src & 0xFFFFu) + (dst >> 16) + (dst & 0xFFFFu) +
                            protocol + static_cast<uint32_t>(l4_length & 0xFFFFu) +
                            static_cast<uint32_t>(l4_length >> 16) + header_sum;
    return static_cast<uint16_t>(~OnesComplementSum(payload, pseudo));
}

}  // namespace

struct CaptureFileWriter::Impl {
    CaptureWriterConfig cfg;
    int fd = -1;
    bool to_file = false;  // Create(): a file; InMemory(): `out` is the image
    bool closed = false;
    std::string path;
    std::vector<uint8_t> out;
    uint64_t frames = 0;
    uint64_t file_bytes = 0;  // what whole flushes put in the file
    std::vector<LinkType> interfaces;
    // The first write error, kept: later writes are dropped (counted), not retried, because a
    // full disk fails every retry and a half-written block would make the rest unreadable.
    std::string error;
    uint64_t bytes_lost = 0;

    ~Impl() {
        if (fd >= 0) {
            (void)FlushToFile();  // the error cannot leave a destructor: Close() reports it
            ::close(fd);
        }
    }

    // Drops the buffer into `bytes_lost` (after a failure, or when the file is gone).
    void Drop() {
        bytes_lost += out.size();
        out.clear();
    }

    // Writes the buffer. False only for the write that fails first: then `error` says what and
    // where, and the file is cut back to its last whole flush so that it reads to a clean end.
    bool FlushToFile() {
        if (!to_file) {
            return true;
        }
        if (fd < 0 || !error.empty()) {
            Drop();
            return true;
        }
        size_t done = 0;
        while (done < out.size()) {
            const ssize_t n = ::write(fd, out.data() + done, out.size() - done);
            if (n < 0 && errno == EINTR) {
                continue;
            }
            if (n <= 0) {
                // A write that takes nothing would be retried forever: fail it like a full disk.
                const int e = n < 0 ? errno : ENOSPC;
                Fail("write", e,
                     std::to_string(out.size()) + " bytes lost, the file keeps its first " +
                         std::to_string(file_bytes) + " bytes");
                if (done > 0 && ::ftruncate(fd, static_cast<off_t>(file_bytes)) != 0 &&
                    errno != EINVAL) {
                    error += "; cannot cut it back to " + std::to_string(file_bytes) +
                             " bytes: " + std::strerror(errno);
                }
                Drop();
                return false;
            }
            done += static_cast<size_t>(n);
        }
        file_bytes += out.size();
        out.clear();
        return true;
    }

    void Fail(const char* what, int errno_value, const std::string& consequence) {
        error = "capture: cannot " + std::string(what) + " '" + path +
                "': " + std::strerror(errno_value) + "; " + consequence;
    }

    void FlushOrThrow() {
        if (!FlushToFile()) {
            throw std::runtime_error(error);
        }
    }

    void MaybeFlush() {
        if (to_file && (out.size() >= cfg.flush_bytes || !error.empty())) {
            FlushOrThrow();
        }
    }

    void CheckOpen() const {
        if (closed) {
            throw std::logic_error("capture: '" + path + "' is closed");
        }
    }

    // Fields are appended one by one (no pointer into the growing buffer), in the file's order.
    void Put16(uint16_t v) {
        uint8_t b[2];
        detail::Store16(b, v, cfg.big_endian);
        out.insert(out.end(), b, b + 2);
    }
    void Put32(uint32_t v) {
        uint8_t b[4];
        detail::Store32(b, v, cfg.big_endian);
        out.insert(out.end(), b, b + 4);
    }
    void PutBytes(std::span<const uint8_t> bytes) {
        out.insert(out.end(), bytes.begin(), bytes.end());
    }
    void PutZeros(size_t n) { out.insert(out.end(), n, uint8_t{0}); }

    void WriteHeader() {
        if (cfg.format == FileFormat::kPcapng) {
            // SHB: type, length, byte-order magic, version 1.0, section length -1 (unknown),
            // no options, length.
            Put32(0x0A0D0D0Au);
            Put32(28);
            Put32(0x1A2B3C4Du);
            Put16(1);
            Put16(0);
            Put32(0xFFFFFFFFu);
            Put32(0xFFFFFFFFu);
            Put32(28);
            AddIdb(cfg.link_type);
        } else {
            Put32(cfg.format == FileFormat::kPcapNano ? 0xA1B23C4Du : 0xA1B2C3D4u);
            Put16(2);
            Put16(4);
            Put32(0);  // thiszone
            Put32(0);  // sigfigs
            Put32(cfg.snaplen);
            Put32(static_cast<uint32_t>(cfg.link_type));
            interfaces.push_back(cfg.link_type);
        }
    }

    void AddIdb(LinkType link_type) {
        // IDB with if_tsresol = 9 (ns), so capture times survive exactly.
        Put32(1);
        Put32(32);
        Put16(static_cast<uint16_t>(link_type));
        Put16(0);
        Put32(cfg.snaplen);
        Put16(9);  // option code if_tsresol, length 1, value 9, padding
        Put16(1);
        out.push_back(9);
        PutZeros(3);
        PutZeros(4);  // opt_endofopt
        Put32(32);
        interfaces.push_back(link_type);
    }
};

CaptureFileWriter::CaptureFileWriter(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {
    impl_->WriteHeader();
}
CaptureFileWriter::CaptureFileWriter(CaptureFileWriter&&) noexcept = default;
CaptureFileWriter& CaptureFileWriter::operator=(CaptureFileWriter&&) noexcept = default;
CaptureFileWriter::~CaptureFileWriter() = default;

CaptureFileWriter CaptureFileWriter::Create(const std::string& path,
                                            const CaptureWriterConfig& config) {
    auto impl = std::make_unique<Impl>();
    impl->cfg = config;
    impl->path = path;
    impl->to_file = true;
    impl->fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
    if (impl->fd < 0) {
        throw std::runtime_error("capture: cannot create '" + path + "': " + std::strerror(errno));
    }
    return CaptureFileWriter(std::move(impl));
}

CaptureFileWriter CaptureFileWriter::InMemory(const CaptureWriterConfig& config) {
    auto impl = std::make_unique<Impl>();
    impl->cfg = config;
    return CaptureFileWriter(std::move(impl));
}

uint32_t CaptureFileWriter::AddInterface(LinkType link_type) {
    if (impl_->cfg.format != FileFormat::kPcapng) {
        throw std::invalid_argument("capture: format: classic pcap has a single interface");
    }
    impl_->CheckOpen();
    impl_->AddIdb(link_type);
    return static_cast<uint32_t>(impl_->interfaces.size() - 1);
}

void CaptureFileWriter::WriteFrame(int64_t time_ns,
                                   std::span<const uint8_t> frame,
                                   uint32_t original_length,
                                   uint32_t interface_id) {
    Impl& m = *impl_;
    m.CheckOpen();
    const auto caplen = static_cast<uint32_t>(std::min<size_t>(frame.size(), m.cfg.snaplen));
    const uint32_t orig = std::max(original_length, static_cast<uint32_t>(frame.size()));
    const uint64_t t = time_ns < 0 ? 0 : static_cast<uint64_t>(time_ns);
    if (m.cfg.format == FileFormat::kPcapng) {
        const size_t len = 32 + Pad4(caplen);
        m.Put32(6);
        m.Put32(static_cast<uint32_t>(len));
        m.Put32(interface_id < m.interfaces.size() ? interface_id : 0);
        m.Put32(static_cast<uint32_t>(t >> 32));
        m.Put32(static_cast<uint32_t>(t));
        m.Put32(caplen);
        m.Put32(orig);
        m.PutBytes(frame.first(caplen));
        m.PutZeros(Pad4(caplen) - caplen);
        m.Put32(static_cast<uint32_t>(len));
    } else {
        const bool nano = m.cfg.format == FileFormat::kPcapNano;
        m.Put32(static_cast<uint32_t>(t / 1000000000u));
        m.Put32(static_cast<uint32_t>(nano ? t % 1000000000u : (t % 1000000000u) / 1000u));
        m.Put32(caplen);
        m.Put32(orig);
        m.PutBytes(frame.first(caplen));
    }
    if (m.error.empty()) {
        ++m.frames;
    }
    m.MaybeFlush();
}

bool CaptureFileWriter::WriteCustom(uint32_t pen, std::span<const uint8_t> payload) {
    Impl& m = *impl_;
    m.CheckOpen();
    if (m.cfg.format != FileFormat::kPcapng)
        return false;
    const size_t len = 16 + Pad4(payload.size());
    m.Put32(0x00000BADu);
    m.Put32(static_cast<uint32_t>(len));
    m.Put32(pen);
    m.PutBytes(payload);
    m.PutZeros(Pad4(payload.size()) - payload.size());
    m.Put32(static_cast<uint32_t>(len));
    m.MaybeFlush();
    return true;
}

bool CaptureFileWriter::WritePtRecord(const ModbusExchange& exchange) {
    const std::vector<uint8_t> payload = EncodePtRecord(exchange);
    return WriteCustom(kPtRecordPen, payload);
}

void CaptureFileWriter::Flush() {
    impl_->FlushOrThrow();
}

void CaptureFileWriter::Close() {
    Impl& m = *impl_;
    if (!m.to_file || m.closed) {
        return;
    }
    bool failed = !m.FlushToFile();
    // close(2) is where a network file system reports a write-back that failed; it frees the
    // descriptor even when it fails, so it is never retried.
    const int close_errno = ::close(m.fd) == 0 ? 0 : errno;
    if (close_errno != 0 && m.error.empty()) {
        m.Fail("close", close_errno, "what was written may not all be in the file");
        failed = true;
    }
    m.fd = -1;
    m.closed = true;
    if (failed) {
        throw std::runtime_error(m.error);
    }
}

const std::string& CaptureFileWriter::error() const {
    return impl_->error;
}
uint64_t CaptureFileWriter::bytes_lost() const {
    return impl_->bytes_lost;
}
const std::vector<uint8_t>& CaptureFileWriter::bytes() const {
    return impl_->out;
}
uint64_t CaptureFileWriter::frames_written() const {
    return impl_->frames;
}

std::vector<uint8_t> BuildIpv4(uint32_t src,
                               uint32_t dst,
                               uint8_t protocol,
                               uint16_t id,
                               uint16_t flags_fragment,
                               std::span<const uint8_t> payload,
                               uint8_t ttl) {
    uint8_t h[20] = {0x45, 0};
    StoreBe16(h + 2, static_cast<uint16_t>(20 + payload.size()));
    StoreBe16(h + 4, id);
    StoreBe16(h + 6, flags_fragment);
    h[8] = ttl;
    h[9] = protocol;
    StoreBe32(h + 12, src);
    StoreBe32(h + 16, dst);
    StoreBe16(h + 10, static_cast<uint16_t>(~OnesComplementSum(h)));
    return Concat(h, payload);
}

std::vector<uint8_t> BuildTcp(const Endpoint& src,
                              const Endpoint& dst,
                              uint32_t seq,
                              uint32_t ack,
                              uint8_t flags,
                              uint16_t window,
                              std::span<const uint8_t> payload) {
    uint8_t h[20] = {};
    StoreBe16(h, src.port);
    StoreBe16(h + 2, dst.port);
    StoreBe32(h + 4, seq);
    StoreBe32(h + 8, (flags & 0x10u) != 0 ? ack : 0);
    h[12] = 5 << 4;
    h[13] = flags;
    StoreBe16(h + 14, window);
    // The checksum covers the pseudo-header, this header (checksum field 0) and the payload.
    const uint16_t partial = OnesComplementSum(h);  // 20 bytes: an even prefix
    StoreBe16(h + 16,
              PseudoChecksum(src.addr, dst.addr, kProtoTcp, 20 + payload.size(), partial, payload));
    return Concat(h, payload);
}

std::vector<uint8_t> BuildUdp(const Endpoint& src,
                              const Endpoint& dst,
                              std::span<const uint8_t> payload) {
    uint8_t h[8] = {};
    StoreBe16(h, src.port);
    StoreBe16(h + 2, dst.port);
    StoreBe16(h + 4, static_cast<uint16_t>(8 + payload.size()));
    uint16_t sum = PseudoChecksum(src.addr, dst.addr, kProtoUdp, 8 + payload.size(),
                                  OnesComplementSum(h), payload);
    if (sum == 0)
        sum = 0xFFFF;  // 0 means "no checksum" in UDP (RFC 768)
    StoreBe16(h + 6, sum);
    return Concat(h, payload);
}

std::vector<uint8_t> BuildFrame(const LinkFraming& link,
                                const MacAddress& src_mac,
                                const MacAddress& dst_mac,
                                std::span<const uint8_t> ip_packet) {
    uint8_t h[64] = {};
    size_t n = 0;
    switch (link.link_type) {
        case LinkType::kEthernet: {
            std::copy(dst_mac.begin(), dst_mac.end(), h);
            std::copy(src_mac.begin(), src_mac.end(), h + 6);
            n = 12;
            const size_t tags = std::min<size_t>(link.vlan_ids.size(), 8);
            for (size_t i = 0; i < tags; ++i) {
                const uint16_t tpid = (i == 0 && tags > 1) ? 0x88A8 : 0x8100;
                StoreBe16(h + n, tpid);
                StoreBe16(h + n + 2, static_cast<uint16_t>(link.vlan_ids[i] & 0x0FFFu));
                n += 4;
            }
            StoreBe16(h + n, kEtherIpv4);
            n += 2;
            break;
        }
        case LinkType::kLinuxSll:
            StoreBe16(h + 0, 4);  // packet type: sent by us
            StoreBe16(h + 2, 1);  // ARPHRD_ETHER
            StoreBe16(h + 4, 6);
            std::copy(src_mac.begin(), src_mac.end(), h + 6);
            StoreBe16(h + 14, kEtherIpv4);
            n = 16;
            break;
        case LinkType::kLinuxSll2:
            StoreBe16(h, kEtherIpv4);
            StoreBe32(h + 4, 2);  // interface index
            StoreBe16(h + 8, 1);  // ARPHRD_ETHER
            h[10] = 4;            // sent by us
            h[11] = 6;
            std::copy(src_mac.begin(), src_mac.end(), h + 12);
            n = 20;
            break;
        case LinkType::kNull:
            h[0] = 2;  // AF_INET in a little-endian host's order
            n = 4;
            break;
        case LinkType::kLoop:
            h[3] = 2;  // AF_INET in network order
            n = 4;
            break;
        case LinkType::kRaw:
        case LinkType::kIpv4:
            break;
    }
    std::vector<uint8_t> f = Concat(std::span<const uint8_t>(h, n), ip_packet);
    if (link.link_type == LinkType::kEthernet && f.size() < kMinEthernetFrame) {
        f.resize(kMinEthernetFrame, 0);
    }
    return f;
}

TcpStreamWriter::TcpStreamWriter(CaptureFileWriter& out,
                                 const Endpoint& client,
                                 const Endpoint& server,
                                 const LinkFraming& link,
                                 const TcpWriterConfig& config)
    : out_(out),
      client_(client),
      server_(server),
      link_(link),
      cfg_(config),
      server_next_(config.server_isn + 1),
      client_next_(config.client_isn + 1) {
    if (cfg_.mss == 0 || cfg_.mss > 65495)
        throw std::invalid_argument("capture: mss out of range");
    if (cfg_.ack_every_segments == 0) {
        throw std::invalid_argument("capture: ack_every_segments must be > 0");
    }
}

void TcpStreamWriter::WriteSegment(int64_t time_ns,
                                   bool from_server,
                                   uint32_t seq,
                                   uint8_t flags,
                                   std::span<const uint8_t> payload) {
    const Endpoint& src = from_server ? server_ : client_;
    const Endpoint& dst = from_server ? client_ : server_;
    const uint32_t ack = from_server ? client_next_ : server_next_;
    const std::vector<uint8_t> tcp = BuildTcp(src, dst, seq, ack, flags, cfg_.window, payload);
    const std::vector<uint8_t> ip = BuildIpv4(src.addr, dst.addr, kProtoTcp, ip_id_++, 0x4000, tcp);
    out_.WriteFrame(time_ns, BuildFrame(link_, src.mac, dst.mac, ip), 0, interface_id);
}

void TcpStreamWriter::Open(int64_t time_ns) {
    WriteSegment(time_ns, false, cfg_.client_isn, 0x02, {});
    WriteSegment(time_ns, true, cfg_.server_isn, 0x12, {});
    WriteSegment(time_ns, false, client_next_, 0x10, {});
}

void TcpStreamWriter::Send(int64_t time_ns, std::span<const uint8_t> bytes) {
    while (!bytes.empty()) {
        const size_t n = std::min<size_t>(bytes.size(), cfg_.mss);
        const uint8_t flags = n == bytes.size() ? 0x18 : 0x10;  // PSH on the last of a write
        if (lose_server_segment_ && lose_server_segment_(server_next_, n)) {
            ++ip_id_;  // the sender used its id: the capture shows the jump
            ++server_segments_lost_;
        } else {
            WriteSegment(time_ns, true, server_next_, flags, bytes.first(n));
        }
        server_next_ += static_cast<uint32_t>(n);
        bytes = bytes.subspan(n);
        if (++unacked_segments_ >= cfg_.ack_every_segments) {
            WriteSegment(time_ns, false, client_next_, 0x10, {});
            unacked_segments_ = 0;
        }
    }
}

void TcpStreamWriter::SendToServer(int64_t time_ns, std::span<const uint8_t> bytes) {
    while (!bytes.empty()) {
        const size_t n = std::min<size_t>(bytes.size(), cfg_.mss);
        const uint8_t flags = n == bytes.size() ? 0x18 : 0x10;
        WriteSegment(time_ns, false, client_next_, flags, bytes.first(n));
        client_next_ += static_cast<uint32_t>(n);
        bytes = bytes.subspan(n);
        unacked_segments_ = 0;  // the client's segment carries the ACK
    }
}

void TcpStreamWriter::Close(int64_t time_ns) {
    WriteSegment(time_ns, true, server_next_, 0x11, {});
    ++server_next_;
    WriteSegment(time_ns, false, client_next_, 0x11, {});
    ++client_next_;
    WriteSegment(time_ns, true, server_next_, 0x10, {});
}

std::vector<std::vector<uint8_t>> BuildUdpIpv4(const Endpoint& src,
                                               const Endpoint& dst,
                                               std::span<const uint8_t> payload,
                                               uint16_t ip_id,
                                               uint32_t mtu) {
    const std::vector<uint8_t> udp = BuildUdp(src, dst, payload);
    if (mtu < 28)
        throw std::invalid_argument("capture: mtu below 28 bytes");
    std::vector<std::vector<uint8_t>> packets;
    if (udp.size() + 20 <= mtu) {
        packets.push_back(BuildIpv4(src.addr, dst.addr, kProtoUdp, ip_id, 0, udp));
        return packets;
    }
    // Fragments carry multiples of 8 bytes except the last (RFC 791).
    const size_t step = ((mtu - 20) / 8) * 8;
    for (size_t off = 0; off < udp.size(); off += step) {
        const size_t n = std::min(step, udp.size() - off);
        const bool more = off + n < udp.size();
        const auto field = static_cast<uint16_t>((more ? 0x2000u : 0u) | (off / 8));
        packets.push_back(BuildIpv4(src.addr, dst.addr, kProtoUdp, ip_id, field,
                                    std::span<const uint8_t>(udp).subspan(off, n)));
    }
    return packets;
}

void WriteUdp(CaptureFileWriter& out,
              int64_t time_ns,
              const Endpoint& src,
              const Endpoint& dst,
              std::span<const uint8_t> payload,
              uint16_t ip_id,
              uint32_t mtu,
              const LinkFraming& link,
              uint32_t interface_id) {
    for (const std::vector<uint8_t>& ip : BuildUdpIpv4(src, dst, payload, ip_id, mtu)) {
        out.WriteFrame(time_ns, BuildFrame(link, src.mac, dst.mac, ip), 0, interface_id);
    }
}

std::vector<uint8_t> BuildMbap(uint16_t tid, uint8_t unit, std::span<const uint8_t> pdu) {
    uint8_t h[7] = {};
    StoreBe16(h, tid);
    StoreBe16(h + 4, static_cast<uint16_t>(pdu.size() + 1));
    h[6] = unit;
    return Concat(h, pdu);
}

void ModbusTcpWriter::Request(int64_t time_ns,
                              uint16_t tid,
                              uint8_t unit,
                              std::span<const uint8_t> pdu) {
    tcp_.SendToServer(time_ns, BuildMbap(tid, unit, pdu));
}

void ModbusTcpWriter::Response(int64_t time_ns,
                               uint16_t tid,
                               uint8_t unit,
                               std::span<const uint8_t> pdu) {
    tcp_.Send(time_ns, BuildMbap(tid, unit, pdu));
}

void ModbusTcpWriter::Read(int64_t request_ns,
                           int64_t response_ns,
                           uint8_t unit,
                           uint8_t function_code,
                           uint16_t start,
                           std::span<const uint16_t> values) {
    const uint16_t tid =
        ReadRequest(request_ns, unit, function_code, start, static_cast<uint16_t>(values.size()));
    ReadResponse(response_ns, tid, unit, function_code, values);
}

uint16_t ModbusTcpWriter::ReadRequest(
    int64_t request_ns, uint8_t unit, uint8_t function_code, uint16_t start, uint16_t quantity) {
    const uint16_t tid = next_transaction_id++;
    uint8_t req[5] = {function_code, 0, 0, 0, 0};
    StoreBe16(req + 1, start);
    StoreBe16(req + 3, quantity);
    Request(request_ns, tid, unit, req);
    return tid;
}

void ModbusTcpWriter::ReadResponse(int64_t response_ns,
                                   uint16_t tid,
                                   uint8_t unit,
                                   uint8_t function_code,
                                   std::span<const uint16_t> values) {
    std::vector<uint8_t> resp{function_code, static_cast<uint8_t>(2 * values.size())};
    for (const uint16_t v : values)
        PushBe16(resp, v);
    Response(response_ns, tid, unit, resp);
}

void ModbusTcpWriter::ReadException(int64_t request_ns,
                                    int64_t response_ns,
                                    uint8_t unit,
                                    uint8_t function_code,
                                    uint16_t start,
                                    uint16_t quantity,
                                    uint8_t code) {
    const uint16_t tid = ReadRequest(request_ns, unit, function_code, start, quantity);
    const uint8_t resp[2] = {static_cast<uint8_t>(function_code | 0x80u), code};
    Response(response_ns, tid, unit, resp);
}

void ModbusTcpWriter::WriteMultiple(int64_t request_ns,
                                    int64_t response_ns,
                                    uint8_t unit,
                                    uint16_t start,
                                    std::span<const uint16_t> values) {
    const uint16_t tid = next_transaction_id++;
    std::vector<uint8_t> req{16};
    PushBe16(req, start);
    PushBe16(req, static_cast<uint16_t>(values.size()));
    req.push_back(static_cast<uint8_t>(2 * values.size()));
    for (const uint16_t v : values)
        PushBe16(req, v);
    Request(request_ns, tid, unit, req);
    uint8_t resp[5] = {16, 0, 0, 0, 0};
    StoreBe16(resp + 1, start);
    StoreBe16(resp + 3, static_cast<uint16_t>(values.size()));
    Response(response_ns, tid, unit, resp);
}

}  // namespace hatch::capture
