#include "replay.hpp"

#include "debug_images.hpp"
#include "hatch/capture/file_reader.hpp"
#include "hatch/m8/framer.hpp"
#include "hatch/pt/register_map.hpp"
#include "hatch/pt/sample_checks.hpp"

#include <chrono>
#include <filesystem>
#include <map>
#include <memory>
#include <optional>
#include <thread>

namespace hatch::daemon {

capture::CaptureReplayConfig CaptureConfigFrom(const DaemonConfig& c) {
    capture::CaptureReplayConfig r;
    r.select.m8_tcp_port = c.lidar.tcp.port;
    r.select.m8_udp_port = c.lidar.udp.port;
    if (c.pt.poller.link == pt::LinkKind::kTcp) {
        r.select.modbus_port = static_cast<uint16_t>(c.pt.poller.tcp.port);
    }
    return r;
}

void CaptureM8Framing::OnStream(const capture::StreamEvent& ev) {
    using Kind = capture::StreamEvent::Kind;
    switch (ev.kind) {
        case Kind::kOpen:
            if (had_stream_ || ev.mid_stream) {
                on_gap_(0, ev.time_ns);
            }
            had_stream_ = true;
            framers_[ev.stream_id].Reset();
            break;
        case Kind::kData:
            framers_[ev.stream_id].Feed(
                ev.bytes, [&](std::span<const uint8_t> p) { on_packet_(p, ev.time_ns); });
            break;
        case Kind::kHole:
            framers_[ev.stream_id].NoteGap(ev.missing_bytes);
            on_gap_(ev.missing_bytes, ev.time_ns);
            break;
        case Kind::kClose:
            framers_.erase(ev.stream_id);
            break;
    }
}

void CaptureM8Framing::OnDatagram(const capture::Datagram& d) {
    if (datagrams_.Accept(d.payload) == m8::Reject::kNone) {
        on_packet_(d.payload, d.time_ns);
    } else {
        ++datagram_rejects_;
    }
}

namespace {

pt::Table TableOf(uint8_t function_code) {
    return function_code == 4 ? pt::Table::kInput : pt::Table::kHolding;
}

// Where a capture's M8 traffic begins, as the capture reader selects and reassembles it: the
// flow of its first TCP segment or datagram, and for TCP whether the connection opens in the
// file and the sequence number of its first byte.
struct M8Start {
    bool udp = false;
    capture::FlowEnds ends;
    bool handshake = false;
    uint32_t seq = 0;
};

// How a capture begins: what tells whether it continues the file before it.
struct FileStart {
    std::optional<int64_t> time_ns;  // of its first record; nullopt: empty or unreadable
    std::optional<M8Start> m8;       // nullopt: no M8 traffic among its first kPeekRecords
};

// A part of a recording has M8 traffic within its first records (the sensor sends thousands of
// segments a second); one that has none so early shows no flow to compare.
constexpr int kPeekRecords = 2000;

FileStart PeekStart(const std::string& path, const capture::CaptureReplayConfig& config) {
    FileStart start;
    try {
        capture::CaptureFileReader reader = capture::CaptureFileReader::Open(path);
        capture::CaptureSinks sinks;
        sinks.on_m8_stream = [&](const capture::StreamEvent& ev) {
            if (!start.m8 && ev.kind == capture::StreamEvent::Kind::kOpen) {
                start.m8 = M8Start{false, ev.ends, !ev.mid_stream, ev.seq};
            }
        };
        sinks.on_m8_datagram = [&](const capture::Datagram& d) {
            if (!start.m8) {
                start.m8 = M8Start{true, d.ends, false, 0};
            }
        };
        capture::CaptureReplayer replayer(config, std::move(sinks));
        capture::CaptureRecord r;
        for (int n = 0;
             !start.m8 && n < kPeekRecords && reader.Next(r) == capture::ReadStatus::kRecord; ++n) {
            if (!start.time_ns) {
                start.time_ns = r.time_ns;
            }
            if (r.kind == capture::CaptureRecord::Kind::kFrame) {
                replayer.ProcessFrame(r.time_ns, r.link_type, r.data, r.original_length);
            }
        }
    } catch (const std::exception&) {  // Play names the problem
    }
    return start;
}

// One stream: a capture, or the consecutive parts of one recording, through one engine. The
// capture replayer (TCP reassembly, request matching), the framers and the PT sample state go
// on across the parts exactly as in one file, so parts replay as their concatenation does.
class Stream {
  public:
    using OnCycle = std::function<void(const ScanEngine&, const CycleResult&, const CycleContext&)>;

    Stream(const DaemonConfig& config,
           const ReplayOptions& options,
           const pt::RegisterMap& map,
           ReplayReport& report,
           const OnCycle& on_cycle)
        : config_(config),
          options_(options),
          report_(report),
          polls_(map,
                 config.pt.poller.frozen_polls,
                 [this](const pt::PtReading& reading, const std::optional<pt::PtSample>& sample) {
                     OnPoll(reading, sample);
                 }),
          engine_(
              EngineConfigFrom(config),
              [this, on_cycle](const CycleResult& r, const CycleContext& c) {
                  on_cycle(engine_, r, c);
              },
              [] {
                  return std::chrono::duration_cast<std::chrono::nanoseconds>(
                             std::chrono::steady_clock::now().time_since_epoch())
                      .count();
              }),
          m8_([this](std::span<const uint8_t> p, int64_t t) { engine_.OnPacket(p, t); },
              [this](uint64_t bytes, int64_t t) { engine_.OnStreamGap(bytes, t); }),
          replayer_(CaptureConfigFrom(config), Sinks()) {
        if (options.on_firing) {
            engine_.SetFiringTap(options.on_firing);
        }
    }

    Stream(const Stream&) = delete;
    Stream& operator=(const Stream&) = delete;

    /// The newest record time seen so far (INT64_MIN before any).
    int64_t latest_ns() const { return latest_ns_; }

    /// Whether a capture that begins as `start` is the next part of this stream's recording:
    /// it begins at most kContinuationGapNs after this stream's last record, and its M8 traffic
    /// goes on where this stream's left off. For TCP that is a connection open at the end of
    /// this stream, without a handshake, its sequence number at most `max_seq_jump` from where
    /// the stream got to (the bytes a capture can lose, or repeat, at a boundary); for UDP the
    /// same addresses and ports as this stream's last datagram. When either has no M8 traffic
    /// to compare, the time alone decides.
    bool Continues(const FileStart& start, uint32_t max_seq_jump) const {
        if (!start.time_ns || latest_ns_ == INT64_MIN || *start.time_ns < latest_ns_ ||
            *start.time_ns - latest_ns_ > kContinuationGapNs) {
            return false;
        }
        if (!start.m8 || (!had_m8_tcp_ && !last_datagram_)) {
            return true;
        }
        const M8Start& m8 = *start.m8;
        if (m8.udp) {
            return last_datagram_ && *last_datagram_ == m8.ends;
        }
        if (m8.handshake) {
            return false;  // a new connection: another recording, or the sensor reconnected
        }
        for (const auto& [id, flow] : m8_tcp_) {
            if (flow.ends == m8.ends) {
                const auto jump = static_cast<int32_t>(m8.seq - flow.next_seq);
                return jump >= -static_cast<int64_t>(max_seq_jump) &&
                       jump <= static_cast<int64_t>(max_seq_jump);
            }
        }
        return false;
    }

    /// Plays one file. Throws ReplayInputError when it cannot be read (the stream stays usable).
    void Play(const std::string& path, bool continues) {
        std::error_code ec;
        if (std::filesystem::is_directory(path, ec)) {
            throw ReplayInputError(path, "is a directory, not a capture file");
        }
        std::optional<capture::CaptureFileReader> opened;
        try {
            opened.emplace(capture::CaptureFileReader::Open(path));
        } catch (const std::exception& e) {
            throw ReplayInputError(path, e.what());
        }
        capture::CaptureFileReader& reader = *opened;
        const auto wall0 = std::chrono::steady_clock::now();
        int64_t first_ns = INT64_MIN;
        while (replayer_.Step(reader)) {
            if (options_.between_records) {
                options_.between_records();
            }
            if (latest_ns_ == INT64_MIN) {
                continue;
            }
            engine_.OnTick(latest_ns_);
            if (options_.rate > 0.0) {
                if (first_ns == INT64_MIN) {
                    first_ns = latest_ns_;
                }
                const auto due =
                    wall0 + std::chrono::nanoseconds(static_cast<int64_t>(
                                static_cast<double>(latest_ns_ - first_ns) / options_.rate));
                std::this_thread::sleep_until(due);
            }
        }
        capture::CaptureRecord last;
        const capture::ReadStatus end = reader.Next(last);  // the reader repeats how it ended
        const capture::FileReaderStats& st = reader.stats();
        const uint64_t records = st.frames + st.custom_blocks;
        ++report_.files;
        report_.notes.push_back(path + ": " + capture::EndText(capture::EndOf(end)) +
                                (continues ? " (continues the previous file)" : "") + ", " +
                                std::to_string(records) + " record(s)");
        if (end == capture::ReadStatus::kCorrupt || end == capture::ReadStatus::kIoError) {
            throw ReplayInputError(path, st.end_offset,
                                   end == capture::ReadStatus::kCorrupt
                                       ? "not a pcap or pcapng capture, or corrupt"
                                       : "I/O error reading the capture");
        }
        if (records == 0 && end != capture::ReadStatus::kEnd) {
            throw ReplayInputError(path, st.end_offset,
                                   "not a pcap or pcapng capture (it ends inside the file header)");
        }
        played_ = true;
    }

    /// The end of the stream: held bytes delivered, the open scan finished (reported incomplete
    /// when the data ended inside it), the counters added to the report. Idempotent.
    void Close() {
        if (closed_) {
            return;
        }
        closed_ = true;
        const capture::ReplaySummary summary = replayer_.Finish();
        report_.datagram_rejects += m8_.datagram_rejects();  // a file read in part counts too
        has_m8_ = summary.has_m8;
        traffic_ = summary.DescribeTraffic(CaptureConfigFrom(config_).select);
        if (!played_) {
            return;  // its only file could not be read: no stream to count
        }
        if (!summary.has_m8) {
            report_.notes.push_back("stream " + std::to_string(report_.totals.streams + 1) + ": " +
                                    traffic_);
        }
        polls_.Flush();
        engine_.Flush();
        report_.capture = replayer_.stats();
        report_.engine = engine_.status();
        const ScanEngineStatus& e = report_.engine;
        ReplayTotals& t = report_.totals;
        ++t.streams;
        t.cycles_valid += e.cycles_valid;
        t.scans_not_evaluated += e.scans_not_evaluated;
        t.scans_with_loss += e.scans_with_loss;
        t.scans_discarded += e.scans_discarded;
        t.packets += e.packets;
        t.firings_between_scans += e.firings_between_scans;
        t.stream_gaps += e.stream_gaps;
        t.stream_gap_bytes += e.stream_gap_bytes;
        for (const auto& [why, n] : e.firings_dropped_pt) {
            t.firings_dropped_pt[why] += n;
        }
    }

    bool has_m8() const { return has_m8_; }
    /// After Close: "" when there was M8 traffic, else why none was found.
    const std::string& traffic() const { return traffic_; }

  private:
    void See(int64_t t) { latest_ns_ = std::max(latest_ns_, t); }

    capture::CaptureSinks Sinks() {
        capture::CaptureSinks sinks;
        sinks.on_m8_stream = [this](const capture::StreamEvent& ev) {
            See(ev.time_ns);
            Follow(ev);
            m8_.OnStream(ev);
        };
        sinks.on_m8_datagram = [this](const capture::Datagram& d) {
            See(d.time_ns);
            last_datagram_ = d.ends;
            m8_.OnDatagram(d);
        };
        sinks.on_modbus = [this](const capture::ModbusExchange& x) { OnModbus(x); };
        return sinks;
    }

    // Where each open M8 connection's stream has got to, for Continues.
    void Follow(const capture::StreamEvent& ev) {
        using Kind = capture::StreamEvent::Kind;
        had_m8_tcp_ = true;
        switch (ev.kind) {
            case Kind::kOpen:
                m8_tcp_[ev.stream_id] = {ev.ends, ev.seq};
                break;
            case Kind::kData:
                m8_tcp_[ev.stream_id] = {ev.ends, ev.seq + static_cast<uint32_t>(ev.bytes.size())};
                break;
            case Kind::kHole:
                m8_tcp_[ev.stream_id] = {ev.ends, ev.seq + static_cast<uint32_t>(ev.missing_bytes)};
                break;
            case Kind::kClose:
                m8_tcp_.erase(ev.stream_id);
                break;
        }
    }

    void OnModbus(const capture::ModbusExchange& x) {
        See(x.response_time_ns);
        if (x.function_code != 3 && x.function_code != 4) {
            return;  // FC16 writes are commands, not samples
        }
        if (x.IsException()) {
            ++report_.modbus_exceptions;
            return;
        }
        polls_.AddRead(TableOf(x.function_code), x.start_address, x.registers, x.request_time_ns,
                       x.response_time_ns);
    }

    // A poll of the captured reads becomes a platform sample and a PT sample, as the poller's
    // does.
    void OnPoll(const pt::PtReading& reading, const std::optional<pt::PtSample>& sample) {
        // The platform registers may share a read with pan and tilt or have their own.
        const PollFed fed = FeedPoll(engine_, config_, reading, sample);
        if (!fed.platform && !fed.sample) {
            ++report_.modbus_not_decoded;
        }
    }

    const DaemonConfig& config_;
    const ReplayOptions& options_;
    ReplayReport& report_;
    pt::RecordedPolls polls_;  // its polls go to the engine
    int64_t latest_ns_ = INT64_MIN;
    struct M8Flow {
        capture::FlowEnds ends;
        uint32_t next_seq = 0;  // the sequence number of the stream's next byte
    };
    std::map<uint32_t, M8Flow> m8_tcp_;  // the open M8 connections, by stream id
    bool had_m8_tcp_ = false;            // any M8 connection, open or closed since
    std::optional<capture::FlowEnds> last_datagram_;
    bool closed_ = false;
    bool has_m8_ = false;
    bool played_ = false;  // a file of this stream was read without error
    std::string traffic_;
    ScanEngine engine_;  // after the state its sinks use; the replayer's sinks call it
    CaptureM8Framing m8_;
    capture::CaptureReplayer replayer_;
};

}  // namespace

ReplayReport Replay(const DaemonConfig& config,
                    const std::vector<std::string>& files,
                    const ReplayOptions& options,
                    const std::function<void(const nlohmann::json&)>& emit) {
    ReplayReport report;
    const pt::RegisterMap map(config.pt.registers);
    const capture::CaptureReplayConfig capture_config = CaptureConfigFrom(config);
    // What the reassembler holds waiting for a late segment is what a boundary may skip or
    // repeat: about half a second of the sensor's stream.
    const uint32_t max_seq_jump = capture_config.tcp.max_held_bytes;
    uint64_t seq = 0;
    const Stream::OnCycle on_cycle = [&](const ScanEngine& engine, const CycleResult& r,
                                         const CycleContext& c) {
        CycleContext ctx = c;
        ctx.seq = ++seq;
        if (!options.debug_dir.empty()) {
            // The pipeline still holds this cycle's grids until the next scan begins.
            (void)WriteDebugImages(engine.pipeline(), r, options.debug_dir,
                                   "cycle_" + std::to_string(ctx.seq));
        }
        ++report.cycles;
        report.cycles_found += r.found ? 1U : 0U;
        const nlohmann::json cycle = CycleToJson(r, ctx);
        emit(cycle);
        if (options.on_cycle) {
            options.on_cycle(engine, r, ctx, cycle);
        }
    };
    for (int loop = 0; options.loops == 0 || loop < options.loops; ++loop) {
        // Every pass starts a stream of its own: a capture's clocks start over when it is
        // played again.
        std::unique_ptr<Stream> stream;
        bool any_m8 = false;
        std::string no_m8;  // why the last stream without M8 traffic had none
        const auto close = [&] {
            if (stream) {
                stream->Close();
                any_m8 = any_m8 || stream->has_m8();
                if (!stream->has_m8()) {
                    no_m8 = stream->traffic();
                }
                stream.reset();
            }
        };
        for (const std::string& f : files) {
            const bool continues =
                stream && stream->Continues(PeekStart(f, capture_config), max_seq_jump);
            if (!continues) {
                close();
                stream = std::make_unique<Stream>(config, options, map, report, on_cycle);
            }
            try {
                stream->Play(f, continues);
            } catch (const ReplayInputError& e) {
                if (!options.keep_going) {
                    close();
                    throw;
                }
                report.problems.push_back(e.what());
            }
        }
        close();
        if (options.loops == 0 && !any_m8) {
            throw std::runtime_error("replay --loop: " + no_m8 + ", in any of the " +
                                     std::to_string(files.size()) +
                                     " capture(s): looping would replay nothing forever");
        }
    }
    return report;
}

}  // namespace hatch::daemon
