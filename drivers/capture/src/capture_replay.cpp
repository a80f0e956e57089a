#include "hatch/capture/capture_replay.hpp"

#include <algorithm>
#include <cstring>
#include <stdexcept>
#include <unordered_map>
#include <utility>
#include <vector>

#include "hatch/capture/packet_decode.hpp"
#include "hatch/capture/pt_record.hpp"

namespace hatch::capture {

namespace {

constexpr uint8_t kProtoTcp = 6;
constexpr uint8_t kProtoUdp = 17;
constexpr uint8_t kM8Signature[4] = {0x75, 0xBD, 0x7E, 0x97};  // docs/m8-wire.md "Header"

struct FlowHash {
    size_t operator()(const FlowEnds& e) const {
        uint64_t h = (static_cast<uint64_t>(e.src_addr) << 32) | e.dst_addr;
        h ^= ((static_cast<uint64_t>(e.src_port) << 16) | e.dst_port) * 0x9E3779B97F4A7C15ull;
        h ^= h >> 29;
        h *= 0xBF58476D1CE4E5B9ull;
        return static_cast<size_t>(h ^ (h >> 32));
    }
};

FlowEnds Reversed(const FlowEnds& e) {
    return {e.dst_addr, e.src_addr, e.dst_port, e.src_port};
}

/// Offset of the M8 signature in the bytes, or -1.
std::ptrdiff_t FindSignature(std::span<const uint8_t> bytes) {
    const auto it =
        std::search(bytes.begin(), bytes.end(), std::begin(kM8Signature), std::end(kM8Signature));
    return it == bytes.end() ? -1 : it - bytes.begin();
}

// kM8Client: the client's side of an M8 connection (ACKs only); skipped without counting.
enum class Role : uint8_t { kUnknown, kIgnored, kM8, kM8Client, kModbusRequest, kModbusResponse };

}  // namespace

struct CaptureReplayer::Impl {
    struct Flow {
        FlowEnds ends;
        Role role = Role::kUnknown;
        uint32_t inspected = 0;
        int64_t last_time_ns = 0;
        bool syn_seen = false;
        uint32_t syn_seq = 0;
        std::unique_ptr<TcpStreamReassembler> tcp;
        std::unique_ptr<MbapFramer> framer;
        std::shared_ptr<ModbusMatcher> matcher;
        TcpStreamReassembler::Sink sink;  // Modbus flows: stream events into the framer
        MbapFramer::AduSink adu_sink;
    };

    CaptureReplayConfig cfg;
    CaptureSinks sinks;
    CaptureStats stats;
    Ipv4Defragmenter defrag;
    std::unordered_map<FlowEnds, std::unique_ptr<Flow>, FlowHash> flows;
    std::unordered_map<FlowEnds, std::shared_ptr<ModbusMatcher>, FlowHash> matchers;
    Flow* last_flow = nullptr;  // most frames belong to the flow of the frame before
    ModbusMatcher::ExchangeSink exchange_sink;
    uint32_t next_stream_id = 0;
    int64_t last_housekeeping_ns = 0;
    bool any_time = false;
    bool finished = false;
    ReplaySummary summary;

    Impl(const CaptureReplayConfig& c, CaptureSinks s)
        : cfg(c), sinks(std::move(s)), defrag(c.defrag) {
        exchange_sink = [this](const ModbusExchange& ex) {
            summary.has_modbus = true;
            if (sinks.on_modbus)
                sinks.on_modbus(ex);
        };
    }

    bool AddressOk(uint32_t wanted, uint32_t addr) const { return wanted == 0 || wanted == addr; }

    void RemoveFlow(Flow& f, int64_t time_ns) {
        if (f.tcp)
            f.tcp->Finish(time_ns, f.role == Role::kM8 ? sinks.on_m8_stream : f.sink);
        if (f.matcher) {
            const FlowEnds key = f.role == Role::kModbusRequest ? f.ends : Reversed(f.ends);
            f.matcher.reset();
            auto it = matchers.find(key);
            if (it != matchers.end() && it->second.use_count() == 1) {
                it->second->Finish();
                matchers.erase(it);
            }
        }
        if (last_flow == &f)
            last_flow = nullptr;
        const FlowEnds ends = f.ends;  // f dies with its node
        flows.erase(ends);
    }

    void MakeM8(Flow& f, bool automatic) {
        f.role = Role::kM8;
        f.tcp = std::make_unique<TcpStreamReassembler>(cfg.tcp, next_stream_id++, f.ends,
                                                       &stats.m8_tcp);
        ++stats.m8_streams;
        if (automatic)
            ++stats.m8_streams_auto;
        summary.has_m8 = true;
    }

    void MakeModbus(Flow& f, bool request) {
        f.role = request ? Role::kModbusRequest : Role::kModbusResponse;
        const FlowEnds key = request ? f.ends : Reversed(f.ends);
        auto& m = matchers[key];
        if (!m) {
            m = std::make_shared<ModbusMatcher>(cfg.modbus, &stats.modbus);
            ++stats.modbus_connections;
        }
        f.matcher = m;
        f.framer = std::make_unique<MbapFramer>(&stats.modbus);
        f.tcp = std::make_unique<TcpStreamReassembler>(cfg.tcp, next_stream_id++, f.ends,
                                                       &stats.modbus_tcp);
        Flow* fp = &f;  // flows are heap nodes: the pointer stays valid while the flow exists
        f.adu_sink = [this, fp](int64_t t, uint16_t tid, uint8_t unit,
                                std::span<const uint8_t> pdu) {
            if (fp->role == Role::kModbusRequest) {
                fp->matcher->OnRequest(t, tid, unit, pdu);
            } else {
                fp->matcher->OnResponse(t, tid, unit, pdu, exchange_sink);
            }
        };
        f.sink = [fp](const StreamEvent& ev) {
            if (ev.kind == StreamEvent::Kind::kData) {
                fp->framer->Add(ev.time_ns, ev.bytes, fp->adu_sink);
            } else if (ev.kind == StreamEvent::Kind::kHole) {
                fp->framer->Hole();
            }
        };
    }

    Flow* FindOrCreate(const FlowEnds& ends, int64_t time_ns) {
        if (last_flow != nullptr && last_flow->ends == ends)
            return last_flow;
        auto it = flows.find(ends);
        if (it != flows.end())
            return last_flow = it->second.get();
        if (flows.size() >= cfg.max_flows) {
            Flow* oldest = nullptr;
            for (auto& [k, f] : flows) {
                if (oldest == nullptr || f->last_time_ns < oldest->last_time_ns)
                    oldest = f.get();
            }
            ++stats.flows_evicted;
            RemoveFlow(*oldest, time_ns);
        }
        auto owned = std::make_unique<Flow>();
        Flow& f = *owned;
        f.ends = ends;
        f.last_time_ns = time_ns;
        const FlowSelectionConfig& s = cfg.select;
        if (ends.src_port == s.m8_tcp_port && AddressOk(s.m8_address, ends.src_addr)) {
            MakeM8(f, false);
        } else if (ends.dst_port == s.modbus_port && AddressOk(s.modbus_address, ends.dst_addr)) {
            MakeModbus(f, true);
        } else if (ends.src_port == s.modbus_port && AddressOk(s.modbus_address, ends.src_addr)) {
            MakeModbus(f, false);
        } else if (ends.dst_port == s.m8_tcp_port && AddressOk(s.m8_address, ends.dst_addr)) {
            f.role = Role::kM8Client;
        } else if (!s.m8_auto_detect) {
            f.role = Role::kIgnored;
        }
        return last_flow = flows.emplace(ends, std::move(owned)).first->second.get();
    }

    void Housekeeping(int64_t now_ns) {
        if (!any_time) {
            any_time = true;
            summary.first_time_ns = now_ns;
            last_housekeeping_ns = now_ns;
        }
        summary.last_time_ns = std::max(summary.last_time_ns, now_ns);
        if (now_ns < last_housekeeping_ns)
            last_housekeeping_ns = now_ns;  // merged captures can step back in time
        if (now_ns - last_housekeeping_ns < cfg.housekeeping_period_ns)
            return;
        last_housekeeping_ns = now_ns;
        defrag.Expire(now_ns);
        for (auto& [k, m] : matchers)
            m->Expire(now_ns);
        std::vector<Flow*> idle;
        for (auto& [k, f] : flows) {
            if (now_ns - f->last_time_ns > cfg.flow_idle_timeout_ns) {
                idle.push_back(f.get());
            } else if (f->tcp) {
                f->tcp->Expire(now_ns, f->role == Role::kM8 ? sinks.on_m8_stream : f->sink);
            }
        }
        for (Flow* f : idle) {
            ++stats.flows_idle_closed;
            RemoveFlow(*f, now_ns);
        }
    }

    void OnTcp(int64_t time_ns, const Ipv4Packet& ip, std::span<const uint8_t> l4) {
        TcpSegment seg;
        if (DecodeTcp(l4, seg) != DecodeStatus::kOk) {
            ++stats.tcp_malformed;
            return;
        }
        const FlowEnds ends{ip.src_addr, ip.dst_addr, seg.src_port, seg.dst_port};
        Flow* f = FindOrCreate(ends, time_ns);
        f->last_time_ns = time_ns;
        if (f->role == Role::kIgnored) {
            ++stats.tcp_other;
            return;
        }
        if (f->role == Role::kM8Client) {
            // The client's ACKs tell which of the sensor's bytes reached it: a hole they cover
            // was the capture's loss, and the data held behind it can go at once.
            if ((seg.flags & TcpSegment::kAck) != 0) {
                const auto it = flows.find(
                    FlowEnds{ends.dst_addr, ends.src_addr, ends.dst_port, ends.src_port});
                if (it != flows.end() && it->second->role == Role::kM8 && it->second->tcp) {
                    it->second->tcp->OnPeerAck(time_ns, seg.ack, sinks.on_m8_stream);
                }
            }
            return;
        }
        if (cfg.verify_transport_checksums &&
            TransportChecksum(ip.src_addr, ip.dst_addr, kProtoTcp, l4) != 0) {
            ++stats.tcp_bad_checksum;  // kept: TX offload leaves outgoing checksums unset
        }
        if (f->role == Role::kUnknown) {
            if ((seg.flags & TcpSegment::kSyn) != 0) {
                f->syn_seen = true;
                f->syn_seq = seg.seq;
            }
            if (seg.payload.empty())
                return;
            const std::ptrdiff_t at = FindSignature(seg.payload);
            if (at < 0) {
                ++stats.tcp_other;
                if (++f->inspected >= cfg.select.m8_auto_detect_segments)
                    f->role = Role::kIgnored;
                return;
            }
            MakeM8(*f, true);
            if (f->syn_seen && f->syn_seq + 1 == seg.seq && f->inspected == 0) {
                f->tcp->Add(time_ns, f->syn_seq, TcpSegment::kSyn, {}, sinks.on_m8_stream);
            } else {
                // Start the stream at the signature: the bytes before it belong to a packet
                // whose beginning the capture never saw.
                const auto skip = static_cast<size_t>(at);
                f->tcp->Add(time_ns, seg.seq + static_cast<uint32_t>(skip),
                            static_cast<uint8_t>(seg.flags & ~TcpSegment::kSyn),
                            seg.payload.subspan(skip), sinks.on_m8_stream);
                return;
            }
        }
        f->tcp->Add(time_ns, seg.seq, seg.flags, seg.payload,
                    f->role == Role::kM8 ? sinks.on_m8_stream : f->sink);
    }

    void OnUdp(int64_t time_ns, const Ipv4Packet& ip, std::span<const uint8_t> l4) {
        UdpDatagram udp;
        if (DecodeUdp(l4, udp) != DecodeStatus::kOk) {
            ++stats.udp_malformed;
            return;
        }
        const FlowSelectionConfig& s = cfg.select;
        const bool by_port = (udp.src_port == s.m8_udp_port || udp.dst_port == s.m8_udp_port) &&
                             AddressOk(s.m8_address, ip.src_addr);
        const bool by_signature = s.m8_auto_detect && udp.payload.size() >= 4 &&
                                  std::memcmp(udp.payload.data(), kM8Signature, 4) == 0;
        if (!by_port && !by_signature) {
            ++stats.udp_other;
            return;
        }
        const std::span<const uint8_t> whole = l4.first(8 + udp.payload.size());
        if (cfg.verify_transport_checksums && (l4[6] != 0 || l4[7] != 0) &&
            TransportChecksum(ip.src_addr, ip.dst_addr, kProtoUdp, whole) != 0) {
            ++stats.udp_bad_checksum;
        }
        ++stats.m8_datagrams;
        summary.has_m8 = true;
        if (sinks.on_m8_datagram) {
            Datagram d;
            d.time_ns = time_ns;
            d.ends = {ip.src_addr, ip.dst_addr, udp.src_port, udp.dst_port};
            d.payload = udp.payload;
            sinks.on_m8_datagram(d);
        }
    }

    void OnCustom(const CaptureRecord& r) {
        if (r.custom_pen != kPtRecordPen) {
            ++stats.custom_other;
            return;
        }
        ModbusExchange ex;
        if (!DecodePtRecord(r.data, ex)) {
            ++stats.pt_records_bad;
            return;
        }
        ++stats.pt_records;
        exchange_sink(ex);
    }
};

CaptureReplayer::CaptureReplayer(const CaptureReplayConfig& config, CaptureSinks sinks) {
    if (config.max_flows == 0)
        throw std::invalid_argument("capture: max_flows must be > 0");
    if (config.flow_idle_timeout_ns <= 0) {
        throw std::invalid_argument("capture: flow_idle_timeout_ns must be > 0");
    }
    if (config.housekeeping_period_ns <= 0) {
        throw std::invalid_argument("capture: housekeeping_period_ns must be > 0");
    }
    if (config.tcp.max_hold_ns <= 0)
        throw std::invalid_argument("capture: tcp.max_hold_ns must be > 0");
    if (config.defrag.timeout_ns <= 0 || config.defrag.max_datagrams == 0) {
        throw std::invalid_argument(
            "capture: defrag.timeout_ns and defrag.max_datagrams must be > 0");
    }
    if (config.modbus.request_timeout_ns <= 0 || config.modbus.max_pending == 0) {
        throw std::invalid_argument(
            "capture: modbus.request_timeout_ns and modbus.max_pending must be > 0");
    }
    impl_ = std::make_unique<Impl>(config, std::move(sinks));
}

CaptureReplayer::~CaptureReplayer() = default;

void CaptureReplayer::ProcessFrame(int64_t time_ns,
                                   uint32_t link_type,
                                   std::span<const uint8_t> frame,
                                   uint32_t original_length) {
    Impl& m = *impl_;
    CaptureStats& st = m.stats;
    ++st.frames;
    m.Housekeeping(time_ns);
    if (frame.size() < original_length) {
        // Part of the frame was never captured: dropped whole, so the TCP stream reports the
        // missing bytes as a hole instead of handing over a cut segment.
        ++st.frames_truncated;
        return;
    }
    std::span<const uint8_t> network;
    uint16_t ethertype = 0;
    switch (DecodeLink(link_type, frame, network, ethertype)) {
        case DecodeStatus::kOk:
            break;
        case DecodeStatus::kIpv6:
            ++st.ipv6;
            return;
        case DecodeStatus::kUnsupportedLink:
            ++st.unsupported_link;
            return;
        case DecodeStatus::kTruncated:
            ++st.link_truncated;
            return;
        default:
            ++st.foreign;
            return;
    }
    Ipv4Packet ip;
    switch (DecodeIpv4(network, ip)) {
        case DecodeStatus::kOk:
            break;
        case DecodeStatus::kTruncated:
            ++st.link_truncated;
            return;
        case DecodeStatus::kBadChecksum:
            ++st.ip_bad_checksum;
            return;
        default:
            ++st.ip_malformed;
            return;
    }
    if (ip.total_length_zero)
        ++st.ip_length_zero;
    std::span<const uint8_t> l4 = ip.payload;
    if (ip.IsFragment()) {
        if (!m.defrag.Add(time_ns, ip, l4))
            return;
    }
    if (ip.protocol == kProtoTcp) {
        m.OnTcp(time_ns, ip, l4);
    } else if (ip.protocol == kProtoUdp) {
        m.OnUdp(time_ns, ip, l4);
    } else {
        ++st.ip_other_protocol;
    }
}

bool CaptureReplayer::Step(CaptureFileReader& reader) {
    Impl& m = *impl_;
    if (m.finished)
        return false;
    CaptureRecord r;
    const ReadStatus s = reader.Next(r);
    if (s == ReadStatus::kRecord) {
        if (r.kind == CaptureRecord::Kind::kFrame) {
            ProcessFrame(r.time_ns, r.link_type, r.data, r.original_length);
        } else {
            m.OnCustom(r);
        }
        return true;
    }
    m.stats.file = reader.stats();
    m.summary.end = EndOf(s);
    return false;
}

ReplaySummary CaptureReplayer::Finish() {
    Impl& m = *impl_;
    if (m.finished)
        return m.summary;
    m.finished = true;
    const int64_t t = m.summary.last_time_ns;
    for (auto& [k, f] : m.flows) {
        if (f->tcp)
            f->tcp->Finish(t, f->role == Role::kM8 ? m.sinks.on_m8_stream : f->sink);
    }
    for (auto& [k, mt] : m.matchers)
        mt->Finish();
    m.stats.defrag = m.defrag.stats();
    // A flow on the M8 port that never carried a byte (a refused connect) is not M8 traffic.
    m.summary.has_m8 = m.stats.m8_tcp.bytes_delivered > 0 || m.stats.m8_datagrams > 0;
    return m.summary;
}

ReplaySummary CaptureReplayer::Run(CaptureFileReader& reader) {
    while (Step(reader)) {
    }
    return Finish();
}

const CaptureStats& CaptureReplayer::stats() const {
    impl_->stats.defrag = impl_->defrag.stats();
    return impl_->stats;
}

ReplayEnd EndOf(ReadStatus status) {
    switch (status) {
        case ReadStatus::kRecord:
        case ReadStatus::kEnd:
            return ReplayEnd::kEnd;
        case ReadStatus::kTruncated:
            return ReplayEnd::kTruncated;
        case ReadStatus::kCorrupt:
            return ReplayEnd::kCorrupt;
        case ReadStatus::kIoError:
            return ReplayEnd::kIoError;
    }
    return ReplayEnd::kIoError;
}

std::string EndText(ReplayEnd end) {
    switch (end) {
        case ReplayEnd::kEnd:
            return "capture read to its end";
        case ReplayEnd::kTruncated:
            return "capture truncated inside a record (read up to the cut)";
        case ReplayEnd::kCorrupt:
            return "capture corrupt (read up to the bad header)";
        case ReplayEnd::kIoError:
            return "I/O error reading the capture";
    }
    return "?";
}

std::string ReplaySummary::Describe(const FlowSelectionConfig& select) const {
    std::string s = EndText(end);
    if (!has_m8) {
        s += "; " + DescribeTraffic(select);
    }
    return s;
}

std::string ReplaySummary::DescribeTraffic(const FlowSelectionConfig& select) const {
    if (has_m8) {
        return {};
    }
    return "no M8 traffic: no TCP stream from port " + std::to_string(select.m8_tcp_port) +
           ", no UDP on port " + std::to_string(select.m8_udp_port) +
           (select.m8_auto_detect ? ", no payload starting with 75 BD 7E 97" : "");
}

}  // namespace hatch::capture
