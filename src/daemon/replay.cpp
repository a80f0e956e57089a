#include "replay.hpp"

#include "debug_images.hpp"
#include "hatch/capture/file_reader.hpp"
#include "hatch/m8/framer.hpp"
#include "hatch/pt/register_map.hpp"
#include "hatch/pt/sample_checks.hpp"

#include <chrono>
#include <map>
#include <thread>

namespace hatch::daemon {

ScanEngineConfig EngineConfigFrom(const DaemonConfig& c) {
    ScanEngineConfig e;
    e.hatch = c.hatch;
    e.mount = c.Mount();
    e.decoder = c.lidar.decoder;
    e.points = c.lidar.points;
    // A time-base change (reboot, GPS lock) is confirmed only after ~0.25 s of packets above the
    // estimate: a loop starved for tens of ms reads a burst whose receive times all lag, which
    // must not pass for a jump (it would mark the scan incomplete). A real jump still marks the
    // scan incomplete; the packets of the confirmation window are in that scan.
    e.clock.jump_confirm_packets = 270;
    e.track = c.pt.track;
    e.segmenter = c.scan.segmenter;
    e.T_W_P = c.PlatformTransform();
    e.platform_source = PlatformSourceName(c.world.platform_source);
    if (c.world.platform_source == PlatformSource::kModbus) {
        e.platform_modbus = c.world.platform_track;
    }
    e.estimator = c.estimator;
    e.loss_policy = c.scan.loss;
    // A track outside the pipeline's own size bounds is no hatch either.
    e.estimator.tracker.max_size_m = Eigen::Vector2d(c.hatch.max_length_x_m, c.hatch.max_width_y_m);
    e.estimator.tracker.min_size_m = Eigen::Vector2d(std::max(c.hatch.min_length_x_m, 0.1),
                                                     std::max(c.hatch.min_width_y_m, 0.1));
    return e;
}

capture::CaptureReplayConfig CaptureConfigFrom(const DaemonConfig& c) {
    capture::CaptureReplayConfig r;
    r.select.m8_tcp_port = c.lidar.tcp.port;
    r.select.m8_udp_port = c.lidar.udp.port;
    if (c.pt.poller.link == pt::LinkKind::kTcp) {
        r.select.modbus_port = static_cast<uint16_t>(c.pt.poller.tcp.port);
    }
    return r;
}

namespace {

pt::Table TableOf(uint8_t function_code) {
    return function_code == 4 ? pt::Table::kInput : pt::Table::kHolding;
}

// One capture file through the engine.
void PlayFile(const std::string& path,
              const DaemonConfig& config,
              const ReplayOptions& options,
              ScanEngine& engine,
              const pt::RegisterMap& map,
              ReplayReport& report) {
    std::map<uint32_t, m8::StreamFramer> framers;
    m8::DatagramFramer datagrams;
    pt::FrozenDetector frozen(config.pt.poller.frozen_polls);
    int64_t latest_ns = INT64_MIN;
    bool had_stream = false;  // a later connection means the data in between was lost
    auto see = [&](int64_t t) { latest_ns = std::max(latest_ns, t); };

    capture::CaptureSinks sinks;
    sinks.on_m8_stream = [&](const capture::StreamEvent& ev) {
        see(ev.time_ns);
        using Kind = capture::StreamEvent::Kind;
        switch (ev.kind) {
            case Kind::kOpen:
                if (had_stream || ev.mid_stream) {
                    engine.OnStreamGap(0, ev.time_ns);  // a new connection: data in between lost
                }
                had_stream = true;
                framers[ev.stream_id].Reset();
                break;
            case Kind::kData:
                framers[ev.stream_id].Feed(
                    ev.bytes, [&](std::span<const uint8_t> p) { engine.OnPacket(p, ev.time_ns); });
                break;
            case Kind::kHole:
                framers[ev.stream_id].NoteGap(ev.missing_bytes);
                engine.OnStreamGap(ev.missing_bytes, ev.time_ns);
                break;
            case Kind::kClose:
                framers.erase(ev.stream_id);
                break;
        }
    };
    sinks.on_m8_datagram = [&](const capture::Datagram& d) {
        see(d.time_ns);
        if (datagrams.Accept(d.payload) == m8::Reject::kNone) {
            engine.OnPacket(d.payload, d.time_ns);
        } else {
            ++report.datagram_rejects;
        }
    };
    sinks.on_modbus = [&](const capture::ModbusExchange& x) {
        see(x.response_time_ns);
        if (x.function_code != 3 && x.function_code != 4) {
            return;  // FC16 writes are commands, not samples
        }
        if (x.IsException()) {
            ++report.modbus_exceptions;
            return;
        }
        pt::PtReading reading;
        (void)map.Decode(TableOf(x.function_code), x.start_address, x.registers, reading);
        // The platform registers may share this read or have their own (live: the same poll).
        const std::optional<Eigen::Vector3d> platform =
            PlatformFromReading(reading, config.world.platform_xyz_m.z());
        if (platform) {
            engine.OnPlatformSample(x.SampleTimeNs(), *platform);
        }
        // The same sample the poller would have made of this exchange (live/replay parity):
        // status bits as flags, the midpoint time, half the round trip as uncertainty.
        std::optional<pt::PtSample> sample = pt::SampleFromReading(
            reading, x.SampleTimeNs(), (x.response_time_ns - x.request_time_ns) / 2);
        if (!sample) {
            if (!platform) {
                ++report.modbus_not_decoded;
            }
            return;
        }
        if (frozen.Update(reading, reading.moving)) {
            sample->flags |= pt::kFlagFrozen;
        }
        const pt::PtSample& s = *sample;
        engine.OnPtSample(s);
    };

    capture::CaptureReplayer replayer(CaptureConfigFrom(config), sinks);
    capture::CaptureFileReader reader = capture::CaptureFileReader::Open(path);
    const auto wall0 = std::chrono::steady_clock::now();
    int64_t first_ns = INT64_MIN;
    while (replayer.Step(reader)) {
        if (options.between_records) {
            options.between_records();
        }
        if (latest_ns == INT64_MIN) {
            continue;
        }
        engine.OnTick(latest_ns);
        if (options.rate > 0.0) {
            if (first_ns == INT64_MIN) {
                first_ns = latest_ns;
            }
            const auto due = wall0 + std::chrono::nanoseconds(static_cast<int64_t>(
                                         static_cast<double>(latest_ns - first_ns) / options.rate));
            std::this_thread::sleep_until(due);
        }
    }
    const capture::ReplaySummary summary = replayer.Finish();
    report.notes.push_back(path + ": " + summary.Describe(CaptureConfigFrom(config).select));
    report.capture = replayer.stats();
    ++report.files;
}

}  // namespace

ReplayReport Replay(const DaemonConfig& config,
                    const std::vector<std::string>& files,
                    const ReplayOptions& options,
                    const std::function<void(const nlohmann::json&)>& emit) {
    ReplayReport report;
    const pt::RegisterMap map(config.pt.registers);
    uint64_t seq = 0;
    for (int loop = 0; options.loops == 0 || loop < options.loops; ++loop) {
        // One engine per pass: a capture's clocks start over when it is played again.
        const ScanEngine* running = nullptr;
        ScanEngine engine(
            EngineConfigFrom(config),
            [&](const CycleResult& r, const CycleContext& c) {
                CycleContext ctx = c;
                ctx.seq = ++seq;
                if (!options.debug_dir.empty() && running != nullptr) {
                    // The pipeline still holds this cycle's grids until the next scan begins.
                    (void)WriteDebugImages(running->pipeline(), r, options.debug_dir,
                                           "cycle_" + std::to_string(ctx.seq));
                }
                ++report.cycles;
                report.cycles_found += r.found ? 1U : 0U;
                const nlohmann::json cycle = CycleToJson(r, ctx);
                emit(cycle);
                if (options.on_cycle && running != nullptr) {
                    options.on_cycle(*running, r, ctx, cycle);
                }
            },
            [] {
                return std::chrono::duration_cast<std::chrono::nanoseconds>(
                           std::chrono::steady_clock::now().time_since_epoch())
                    .count();
            });
        running = &engine;
        for (const std::string& f : files) {
            PlayFile(f, config, options, engine, map, report);
        }
        engine.Flush();
        report.engine = engine.status();
    }
    return report;
}

}  // namespace hatch::daemon
