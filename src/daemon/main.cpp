// hatchd: the command line (README.md "Commands").
#include "calibrate.hpp"
#include "calibrate_mount.hpp"
#include "config.hpp"
#include "engine_config.hpp"
#include "hatch/capture/capture_replay.hpp"
#include "hatch/capture/file_reader.hpp"
#include "hatch/m8/csv.hpp"
#include "hatch/m8/framer.hpp"
#include "hatch/m8/stream.hpp"
#include "json_server.hpp"
#include "live.hpp"
#include "notify.hpp"
#include "replay.hpp"
#include "version.hpp"
#include "web_wiring.hpp"
#include "yaml_reader.hpp"

#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/sinks/systemd_sink.h>
#include <spdlog/spdlog.h>
#include <utility>  // before Asio: Boost 1.74 with GCC 12 needs it

#include <CLI/CLI.hpp>
#include <boost/asio/io_context.hpp>
#include <boost/asio/signal_set.hpp>

#include <array>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <map>
#include <memory>
#include <optional>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

namespace {

using hatch::daemon::ConfigError;
using hatch::daemon::DaemonConfig;

// Exit codes (docs/deployment.md "Exit codes"; systemd/hatchd.service RestartPreventExitStatus).
constexpr int kExitOk = 0;
constexpr int kExitConfig = 1;   // the config or the command line is wrong: nothing started
constexpr int kExitRuntime = 2;  // a run-time failure (a port in use, a capture unreadable)

void SetUpLogging() {
    auto logger = spdlog::stderr_color_mt("hatchd");
    spdlog::set_default_logger(logger);
    spdlog::set_pattern("%Y-%m-%dT%H:%M:%S.%e %^%l%$ %v");
}

DaemonConfig LoadOrDefault(const std::string& path) {
    if (!path.empty()) {
        return hatch::daemon::LoadConfig(path);
    }
    // decode needs no site config: the geofence is irrelevant there.
    return hatch::daemon::ParseConfig("geofence: {x_m: [-1, 1], y_m: [-1, 1], z_m: [0, 1]}\n",
                                      "(defaults)");
}

// The config's log section: level, and stderr or the journal (systemd), from here on.
void ApplyLogConfig(const DaemonConfig& c) {
    if (c.log.sink == hatch::daemon::LogSink::kJournal) {
        auto logger = std::make_shared<spdlog::logger>(
            "hatchd", std::make_shared<spdlog::sinks::systemd_sink_mt>("hatchd"));
        logger->set_pattern("%v");  // the journal stamps and levels every line itself
        spdlog::set_default_logger(logger);
    }
    spdlog::set_level(spdlog::level::from_str(c.log.level));
}

// SIGHUP (a reload, by convention; its default action would kill the daemon). What is safe to
// change under a running crane is the log level: that is applied. Everything else (sockets,
// the PT's sweep, the geometry) needs a restart; the file is re-read so the log says whether it
// is valid and that a restart is needed. Under systemd the file is a credential copied at start,
// so an edit of /etc/hatchd/hatchd.yaml reaches it only with `systemctl restart hatchd`.
void WaitForHangup(boost::asio::signal_set& hup,
                   const std::string& config_path,
                   const DaemonConfig& running) {
    hup.async_wait([&hup, config_path, &running](const boost::system::error_code& ec, int) {
        if (ec) {
            return;  // cancelled: stopping
        }
        try {
            const DaemonConfig fresh = hatch::daemon::LoadConfig(config_path);
            spdlog::set_level(spdlog::level::from_str(fresh.log.level));
            DaemonConfig same_level = fresh;
            same_level.log.level = running.log.level;
            const bool other_changes =
                hatch::daemon::DescribeConfig(same_level) != hatch::daemon::DescribeConfig(running);
            spdlog::info(
                "SIGHUP: {} re-read and valid; log.level is now {}{}", config_path, fresh.log.level,
                other_changes
                    ? "; other changes need a restart (systemctl restart hatchd) and are not "
                      "applied"
                    : "; nothing else changed");
        } catch (const std::exception& e) {
            spdlog::warn("SIGHUP: {} not applied: {}; running on with the config of the start",
                         config_path, e.what());
        }
        WaitForHangup(hup, config_path, running);
    });
}

// run and record: the live graph until SIGINT or SIGTERM.
int Run(const std::string& config_path, const std::string& record_path) {
    const DaemonConfig c = hatch::daemon::LoadConfig(config_path);
    ApplyLogConfig(c);
    boost::asio::io_context io;
    boost::asio::signal_set hup(io, SIGHUP);
    // systemd (Type=notify): READY once everything listens, STATUS after cycles and link
    // changes, WATCHDOG from the loop's own tick (a stuck loop stops the pings: systemd
    // restarts it), STOPPING on SIGTERM. No-ops outside systemd.
    hatch::daemon::Notifier notify;
    const auto watchdog_every = notify.WatchdogInterval();
    auto last_ping = std::chrono::steady_clock::now();
    hatch::daemon::LiveOptions opt;
    opt.record_path = record_path;
    opt.on_status = [&notify](const std::string& line) { (void)notify.Status(line); };
    opt.on_tick = [&] {
        const auto now = std::chrono::steady_clock::now();
        if (watchdog_every && now - last_ping >= *watchdog_every) {
            (void)notify.Watchdog(now);
            last_ping = now;
        }
    };
    hatch::daemon::LiveDaemon daemon(io, c, opt);
    boost::asio::signal_set signals(io, SIGINT, SIGTERM);
    signals.async_wait([&](const boost::system::error_code& ec, int signo) {
        if (!ec) {
            spdlog::info("signal {}: stopping", signo);
            (void)notify.Stopping("stopping on signal " + std::to_string(signo));
            hup.cancel();
            daemon.Stop();
        }
    });
    WaitForHangup(hup, config_path, c);
    daemon.Start();
    (void)notify.Ready("started; waiting for the M8 and the PT");
    spdlog::info(
        "hatchd run: {} (M8 {} {}, PT {} , JSON {}:{}{}){}", config_path,
        hatch::daemon::LidarTransportName(c.lidar.transport),
        c.lidar.transport == hatch::daemon::LidarTransport::kTcp
            ? c.lidar.tcp.host + ":" + std::to_string(c.lidar.tcp.port)
            : "port " + std::to_string(daemon.m8_udp_port()),
        c.pt.poller.link == hatch::pt::LinkKind::kTcp
            ? c.pt.poller.tcp.host + ":" + std::to_string(c.pt.poller.tcp.port)
            : c.pt.poller.rtu.device,
        c.server.bind, daemon.json_port(),
        c.plc.modbus.enabled
            ? fmt::format(", PLC Modbus {}:{} unit {}{}", c.plc.modbus.bind, daemon.plc_port(),
                          c.plc.modbus.unit_id, c.plc.modbus.allow_control ? " with control" : "")
            : std::string(),
        record_path.empty() ? "" : ", recording to " + record_path);
    spdlog::info("run id {}; hatchd {} ({})", daemon.run_id(), hatch::daemon::Version(),
                 hatch::daemon::Build());
    if (c.http.enabled) {
        spdlog::info(
            "the page: http://{}:{}/ (metrics: /metrics)",
            c.http.bind.find(':') != std::string::npos ? "[" + c.http.bind + "]" : c.http.bind,
            daemon.http_port());
    }
    if (c.record.ring.enabled) {
        spdlog::info("record.ring: the last {} min (at most {} MiB) in {}/ring/",
                     c.record.ring.max_minutes, c.record.ring.max_mib, c.record.ring.dir);
    }
    io.run();
    spdlog::info("hatchd: stopped");
    return kExitOk;
}

int CheckConfig(const std::string& path) {
    const DaemonConfig c = hatch::daemon::LoadConfig(path);
    std::cout << "# " << path << ": valid; resolved values follow\n"
              << hatch::daemon::DescribeConfig(c);
    return kExitOk;
}

int Replay(const std::string& config_path,
           const std::vector<std::string>& files,
           const std::string& rate,
           bool loop,
           bool serve,
           bool keep_going,
           const std::string& debug_dir) {
    const DaemonConfig c = hatch::daemon::LoadConfig(config_path);
    // --serve: the JSON socket and the page run on this thread between capture records, then
    // after the end until SIGINT or SIGTERM, so clients can subscribe during a paced replay and
    // ask for the history afterwards, and a capture from site can be studied at a desk.
    boost::asio::io_context io;
    std::unique_ptr<hatch::daemon::JsonServer> server;
    // The page is what --serve is for: served whatever http.enabled says (on http.bind, port).
    DaemonConfig served = c;
    served.http.enabled = true;
    std::unique_ptr<hatch::daemon::WebWiring> web;
    nlohmann::json last_cycle;
    uint64_t cycles = 0, found = 0, valid = 0;
    const auto valid_of = [](const nlohmann::json& cycle) {
        const auto r = cycle.find("result");
        return r != cycle.end() && r->is_object() && r->value("valid", false);
    };
    if (serve) {
        if (served.http.static_dir.empty()) {
            throw ConfigError(config_path +
                              ": http.static_dir: not set, and the page is not installed beside "
                              "hatchd (<prefix>/share/hatchd/web)");
        }
        server = std::make_unique<hatch::daemon::JsonServer>(io, c.server);
        web =
            std::make_unique<hatch::daemon::WebWiring>(io, served, hatch::daemon::WebMode::kReplay);
        web->SetStatus([&] {
            nlohmann::json p = {{"cycles", cycles},      {"cycles_found", found},
                                {"cycles_valid", valid}, {"last_cycle_seq", 0},
                                {"last_found", false},   {"last_valid", false}};
            if (last_cycle.is_object()) {
                p["last_cycle_seq"] = last_cycle.value("seq", uint64_t{0});
                p["last_found"] = last_cycle.value("found", false);
                p["last_valid"] = valid_of(last_cycle);
                if (last_cycle.contains("reason")) {
                    p["last_reason"] = last_cycle["reason"];
                }
            }
            return nlohmann::json{{"mode", "replay"},
                                  {"version", hatch::daemon::Version()},
                                  {"build", hatch::daemon::Build()},
                                  {"captures", files},
                                  {"pipeline", p},
                                  {"clients", server->ClientsJson()}};
        });
        const auto no_motion = [](const nlohmann::json&) {
            return hatch::daemon::ControlReply{false, "unavailable",
                                               "a replay has no pan-tilt unit to move",
                                               nlohmann::json::object()};
        };
        web->SetCommand("scan", no_motion);
        web->SetCommand("stop", no_motion);
        server->Start();
        web->Start();
        spdlog::info("replay: serving JSON on {}:{} and the page on http://{}:{}/", c.server.bind,
                     server->port(), served.http.bind, web->http_port());
    }
    hatch::daemon::ReplayOptions opt;
    if (server) {
        opt.between_records = [&io] { io.poll(); };
        opt.on_cycle = [&](const hatch::daemon::ScanEngine& engine, const hatch::CycleResult& r,
                           const hatch::daemon::CycleContext& ctx, const nlohmann::json&) {
            // The cycle as served (with its run id), drawn from the pipeline that holds it.
            web->OnCycle(last_cycle, engine.pipeline(), r, ctx, 0);
        };
    }
    if (rate != "max") {
        try {
            opt.rate = std::stod(rate);
        } catch (const std::exception&) {
            opt.rate = -1.0;
        }
        if (!(opt.rate > 0.0)) {
            throw ConfigError("--rate: expected 'max' or a positive factor, got '" + rate + "'");
        }
    }
    opt.loops = loop ? 0 : 1;
    opt.debug_dir = debug_dir;
    opt.keep_going = keep_going;
    // A replay is a run of its own: its cycles carry a run id too (docs/cycle-object.md).
    const auto run_id = static_cast<uint32_t>(std::random_device{}() | 1U);
    const hatch::daemon::ReplayReport report =
        hatch::daemon::Replay(c, files, opt, [&](const nlohmann::json& emitted) {
            nlohmann::json cycle = emitted;
            cycle["run_id"] = run_id;
            ++cycles;
            found += cycle.value("found", false) ? 1U : 0U;
            valid += valid_of(cycle) ? 1U : 0U;
            last_cycle = cycle;
            if (server) {
                server->Publish(cycle);
            }
            std::fputs((cycle.dump() + "\n").c_str(), stdout);
            std::fflush(stdout);
            const nlohmann::json& result = cycle["result"];
            const std::string answer =
                result.value("valid", false)
                    ? std::string("answer valid")
                    : "answer not valid: " + result.value("reason", std::string("?"));
            if (cycle.value("found", false)) {
                spdlog::info("cycle {}: found, size {:.2f} x {:.2f} m, t2 {:.3f} ms; {}",
                             cycle["seq"].get<uint64_t>(), cycle["size_m"][0].get<double>(),
                             cycle["size_m"][1].get<double>(), cycle["t2_ms"].get<double>(),
                             answer);
            } else {
                spdlog::info("cycle {}: not found: {}; {}", cycle["seq"].get<uint64_t>(),
                             cycle.value("reason", std::string("?")), answer);
            }
        });
    for (const std::string& n : report.notes) {
        spdlog::info("{}", n);
    }
    for (const std::string& p : report.problems) {
        spdlog::warn("replay: skipped (--keep-going): {}", p);
    }
    const hatch::daemon::ReplayTotals& t = report.totals;
    spdlog::info(
        "replay: {} file(s) in {} stream(s), {} cycle(s), {} found, {} valid answers; {} scans "
        "not evaluated, {} with some loss; {} packets, {} firings between scans, {} stream gaps "
        "({} bytes), {} scans discarded, modbus: {} exceptions, {} undecodable",
        report.files, t.streams, report.cycles, report.cycles_found, t.cycles_valid,
        t.scans_not_evaluated, t.scans_with_loss, t.packets, t.firings_between_scans, t.stream_gaps,
        t.stream_gap_bytes, t.scans_discarded, report.modbus_exceptions, report.modbus_not_decoded);
    for (const auto& [why, n] : t.firings_dropped_pt) {
        spdlog::warn("replay: {} firings of scans without a PT angle ({})", n, why);
    }
    if (server) {
        spdlog::info("replay: done; still serving the history until SIGINT or SIGTERM");
        boost::asio::signal_set signals(io, SIGINT, SIGTERM);
        signals.async_wait([&](const boost::system::error_code&, int) {
            server->Stop();
            web->Stop(0);
        });
        io.run();
    }
    return kExitOk;
}

int Decode(const std::string& config_path, const std::string& file) {
    const DaemonConfig c = LoadOrDefault(config_path);
    // The receive chain the scan engine runs, with its settings, fed as replay feeds it; the
    // points stop here instead of waiting for their PT angles.
    hatch::m8::DecodeStream chain(hatch::daemon::EngineConfigFrom(c).Stream());
    const hatch::m8::PointProjector projector(c.lidar.points);
    hatch::m8::PointCounters counters;
    std::string out;
    out.reserve(1 << 20);
    out += hatch::m8::DecodeCsvHeader();
    out += '\n';
    auto on_packet = [&](const hatch::m8::DecodedPacket& p) {
        hatch::m8::AppendDecodeCsv(p, projector, out, counters);
        if (out.size() > (1U << 20)) {
            std::fwrite(out.data(), 1, out.size(), stdout);
            out.clear();
        }
    };
    // A raw M8 byte stream (e.g. `nc sensor 4141 > raw.bin`) starts with the packet signature;
    // anything else is read as a capture. Raw streams have no receive times: host time is 0.
    {
        std::ifstream raw(file, std::ios::binary);
        if (!raw) {
            throw std::runtime_error(file + ": cannot open");
        }
        std::array<char, 4> head{};
        raw.read(head.data(), 4);
        if (raw.gcount() == 4 && static_cast<uint8_t>(head[0]) == 0x75 &&
            static_cast<uint8_t>(head[1]) == 0xBD && static_cast<uint8_t>(head[2]) == 0x7E &&
            static_cast<uint8_t>(head[3]) == 0x97) {
            raw.seekg(0);
            hatch::m8::StreamFramer framer;
            std::vector<uint8_t> chunk(1 << 16);
            while (raw.read(reinterpret_cast<char*>(chunk.data()),
                            static_cast<std::streamsize>(chunk.size())) ||
                   raw.gcount() > 0) {
                framer.Feed({chunk.data(), static_cast<std::size_t>(raw.gcount())},
                            [&](std::span<const uint8_t> p) { chain.FeedPacket(p, 0, on_packet); });
            }
            std::fwrite(out.data(), 1, out.size(), stdout);
            std::fflush(stdout);
            spdlog::info(
                "decode: {} (raw M8 stream): {} points; {} invalid, {} out of range, "
                "{} duplicates dropped",
                file, counters.emitted, counters.invalid, counters.out_of_range,
                counters.duplicate);
            return counters.emitted + counters.invalid > 0 ? kExitOk : kExitRuntime;
        }
    }
    hatch::daemon::CaptureM8Framing framing(
        [&](std::span<const uint8_t> p, int64_t t) { chain.FeedPacket(p, t, on_packet); },
        [&](uint64_t, int64_t) { chain.NoteGap(); });
    hatch::capture::CaptureSinks sinks;
    sinks.on_m8_stream = [&](const hatch::capture::StreamEvent& ev) { framing.OnStream(ev); };
    sinks.on_m8_datagram = [&](const hatch::capture::Datagram& d) { framing.OnDatagram(d); };
    hatch::capture::CaptureReplayer replayer(hatch::daemon::CaptureConfigFrom(c), sinks);
    hatch::capture::CaptureFileReader reader = hatch::capture::CaptureFileReader::Open(file);
    const hatch::capture::ReplaySummary summary = replayer.Run(reader);
    std::fwrite(out.data(), 1, out.size(), stdout);
    std::fflush(stdout);
    spdlog::info("{}: {}", file, summary.Describe(hatch::daemon::CaptureConfigFrom(c).select));
    spdlog::info("decode: {} points; {} invalid, {} out of range, {} duplicates dropped",
                 counters.emitted, counters.invalid, counters.out_of_range, counters.duplicate);
    return summary.has_m8 ? kExitOk : kExitRuntime;
}

}  // namespace

int main(int argc, char** argv) {
    SetUpLogging();
    CLI::App app{"hatchd: hatch corners from a Quanergy M8 on a pan-tilt unit"};
    app.set_version_flag("--version", std::string("hatchd ") + hatch::daemon::Version() +
                                          " (build " + hatch::daemon::Build() + ")");
    app.require_subcommand(1);
    std::string config_path;

    auto* run = app.add_subcommand("run", "the live daemon (systemd runs this)");
    run->add_option("--config", config_path, "YAML config")->required();
    std::string run_record_path;
    run->add_option("--record", run_record_path, "also record what replay needs (pcapng)");
    auto* replay =
        app.add_subcommand("replay", "captures through the same graph; cycles on stdout");
    std::vector<std::string> captures;
    std::string rate = "max";
    bool loop = false, serve = false;
    replay->add_option("--config", config_path, "YAML config")->required();
    replay->add_option("captures", captures, "pcap or pcapng files")->required();
    replay->add_option("--rate", rate, "max, or a factor of real time");
    replay->add_flag("--loop", loop, "play the captures again and again");
    bool keep_going = false;
    replay->add_flag("--keep-going", keep_going,
                     "a capture that cannot be read is a warning and the next one is played "
                     "(without it: exit 2 naming the file and the offset)");
    replay->add_flag("--serve", serve,
                     "also open the JSON socket and serve the page (http.bind, http.port); "
                     "keeps serving after the end until SIGTERM");
    std::string debug_dir;
    replay->add_option(
        "--debug-dir", debug_dir,
        "write PM^x/PM^y and Hough images (PNG) and the voxel cloud (PLY) per cycle");
    auto* record = app.add_subcommand("record", "what replay needs to reproduce a live run");
    std::string out_path;
    record->add_option("--config", config_path, "YAML config")->required();
    record->add_option("--out", out_path, "output pcapng")->required();
    auto* calibrate = app.add_subcommand(
        "calibrate",
        "estimate the PT latency from captures with sweeps in both directions, or with --mount "
        "the M8's mount angles from sweeps over a level surface");
    std::vector<std::string> calibrate_files;
    double start_latency_ms = -1.0;
    bool calibrate_mount = false;
    std::optional<double> mount_min_depth_m, mount_max_depth_m;
    calibrate->add_flag("--mount", calibrate_mount,
                        "fit lidar.mount.rpy_deg so that the surface the sweeps saw most is level");
    calibrate->add_option("--min-depth-m", mount_min_depth_m,
                          "--mount: the level surface lies below this depth (P z, metres)");
    calibrate->add_option("--max-depth-m", mount_max_depth_m, "--mount: ... and above this one");
    bool mount_sloped = false;
    calibrate->add_flag("--sloped-surface", mount_sloped,
                        "--mount: the surface may slope; fit its slope too (needs sweeps from "
                        "pans 180° apart)");
    calibrate->add_option("--config", config_path, "YAML config")->required();
    calibrate->add_option("captures", calibrate_files, "pcap or pcapng files")->required();
    calibrate->add_option("--start-latency-ms", start_latency_ms,
                          "first trial (default: the config's pt.latency_ms)");
    auto* check = app.add_subcommand("check-config", "validate and print the resolved values");
    check->add_option("--config", config_path, "YAML config")->required();
    auto* decode = app.add_subcommand("decode", "decoded M8 points of a capture as CSV");
    std::string decode_file;
    decode->add_option("--config", config_path, "YAML config (return selection, angles)");
    decode->add_option("capture", decode_file, "pcap or pcapng file")->required();

    try {
        app.parse(argc, argv);
    } catch (const CLI::ParseError& e) {
        // --help and --version print and exit 0; every other usage error is the command line's
        // fault, like a config error: 1 (CLI11's own codes, 106 and up, would make systemd
        // restart a unit whose ExecStart= can never work).
        const int code = app.exit(e);
        return code == 0 ? kExitOk : kExitConfig;
    }
    try {
        if (*check) {
            return CheckConfig(config_path);
        }
        if (*replay) {
            return Replay(config_path, captures, rate, loop, serve, keep_going, debug_dir);
        }
        if (*calibrate && calibrate_mount) {
            hatch::daemon::MountCalibrateOptions mo;
            mo.fit.min_depth_m = mount_min_depth_m;
            mo.fit.max_depth_m = mount_max_depth_m;
            mo.fit.fit_slope = mount_sloped;
            return hatch::daemon::RunCalibrateMountCommand(config_path, calibrate_files, mo);
        }
        if (*calibrate) {
            hatch::daemon::CalibrateOptions co;
            if (start_latency_ms >= 0.0) {
                co.start_latency_ms = start_latency_ms;
            }
            co.progress = [](const std::string& line) { spdlog::info("calibrate: {}", line); };
            return hatch::daemon::RunCalibrateCommand(config_path, calibrate_files, co);
        }
        if (*decode) {
            return Decode(config_path, decode_file);
        }
        if (*run) {
            return Run(config_path, run_record_path);
        }
        if (*record) {
            return Run(config_path, out_path);
        }
    } catch (const ConfigError& e) {
        spdlog::error("config: {}", e.what());
        return kExitConfig;
    } catch (const std::invalid_argument& e) {
        // A module's own check of its config field (the message names the key), second to the
        // loader's: still the config's fault.
        spdlog::error("config: {}", e.what());
        return kExitConfig;
    } catch (const std::exception& e) {
        spdlog::error("{}", e.what());
        return kExitRuntime;
    }
    return kExitOk;
}
