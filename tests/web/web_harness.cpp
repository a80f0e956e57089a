// A stand-in for `hatchd replay --serve` until the daemon is wired to the web room: simulates a
// scene (hatch-sim), plays its capture through the ScanEngine keeping each cycle's object and
// scan view, and serves them with the page on loopback. On stdin: `next` publishes the next
// cycle (printing `published SEQ`), `quit` stops. The `scan` action publishes one too.
//
//   web_harness --scene FILE --static DIR [--port 0] [--token T] [--cycles N] [--every-ms MS]
//
// Prints `port N` once it listens.
#include "config.hpp"
#include "cycle_history.hpp"
#include "cycle_json.hpp"
#include "hatch/capture/capture_replay.hpp"
#include "hatch/m8/framer.hpp"
#include "hatch/pt/register_map.hpp"
#include "hatch/pt/sample_checks.hpp"
#include "hatch/sim/output.hpp"
#include "hatch/sim/scene.hpp"
#include "http_server.hpp"
#include "metrics.hpp"
#include "replay.hpp"
#include "scan_engine.hpp"
#include "scan_view.hpp"

#include <boost/asio.hpp>

#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <map>
#include <string>
#include <thread>
#include <vector>

namespace {

namespace asio = boost::asio;
namespace fs = std::filesystem;
using nlohmann::json;
using namespace hatch;
using namespace hatch::daemon;

struct Recorded {
    json cycle;
    json view;
};

// The capture through one engine, as replay plays it (replay.cpp), keeping each cycle's view
// while the pipeline still holds its scan.
std::vector<Recorded> PlayCapture(const DaemonConfig& config, const std::string& path) {
    std::vector<Recorded> out;
    const ScanEngine* engine_ptr = nullptr;
    uint64_t seq = 0;
    ScanEngine engine(
        EngineConfigFrom(config),
        [&](const CycleResult& r, const CycleContext& c) {
            CycleContext ctx = c;
            ctx.seq = ++seq;
            web::ScanViewInput in;
            in.pipeline = &engine_ptr->pipeline();
            in.measurement = &r;
            in.result = ctx.result ? &*ctx.result : nullptr;
            in.tracked = ctx.tracked ? &*ctx.tracked : nullptr;
            in.seq = ctx.seq;
            in.scan_end_unix_s = ctx.scan_end_unix_s;
            out.push_back({CycleToJson(r, ctx), web::MakeScanView(in)});
        },
        [] {
            return std::chrono::duration_cast<std::chrono::nanoseconds>(
                       std::chrono::steady_clock::now().time_since_epoch())
                .count();
        });
    engine_ptr = &engine;
    const pt::RegisterMap map(config.pt.registers);
    std::map<uint32_t, m8::StreamFramer> framers;
    int64_t latest = INT64_MIN;
    capture::CaptureSinks sinks;
    sinks.on_m8_stream = [&](const capture::StreamEvent& ev) {
        latest = std::max(latest, ev.time_ns);
        if (ev.kind == capture::StreamEvent::Kind::kData) {
            framers[ev.stream_id].Feed(
                ev.bytes, [&](std::span<const uint8_t> p) { engine.OnPacket(p, ev.time_ns); });
        }
    };
    sinks.on_modbus = [&](const capture::ModbusExchange& x) {
        latest = std::max(latest, x.response_time_ns);
        if (x.IsException() || (x.function_code != 3 && x.function_code != 4)) {
            return;
        }
        pt::PtReading reading;
        (void)map.Decode(x.function_code == 4 ? pt::Table::kInput : pt::Table::kHolding,
                         x.start_address, x.registers, reading);
        if (auto s = pt::SampleFromReading(reading, x.SampleTimeNs(),
                                           (x.response_time_ns - x.request_time_ns) / 2)) {
            engine.OnPtSample(*s);
        }
    };
    capture::CaptureReplayer replayer(CaptureConfigFrom(config), sinks);
    capture::CaptureFileReader reader = capture::CaptureFileReader::Open(path);
    while (replayer.Step(reader)) {
        if (latest != INT64_MIN) {
            engine.OnTick(latest);
        }
    }
    (void)replayer.Finish();
    engine.Flush();
    return out;
}

std::string Arg(int argc, char** argv, const std::string& name, const std::string& fallback) {
    for (int i = 1; i + 1 < argc; ++i) {
        if (argv[i] == name) {
            return argv[i + 1];
        }
    }
    return fallback;
}

}  // namespace

int main(int argc, char** argv) {
    const std::string scene_path = Arg(argc, argv, "--scene", "");
    const std::string static_dir = Arg(argc, argv, "--static", "");
    if (scene_path.empty() || static_dir.empty()) {
        std::cerr << "usage: web_harness --scene FILE --static DIR [--port 0] [--token T] "
                     "[--cycles N] [--every-ms MS]\n";
        return 2;
    }
    sim::Scene scene = sim::LoadSceneFile(scene_path);
    scene.cycles.count = std::stoi(Arg(argc, argv, "--cycles", "3"));
    const fs::path tmp =
        fs::temp_directory_path() / ("hatch_web_harness_" + std::to_string(::getpid()));
    (void)sim::WriteSimulation(scene, tmp, {});
    const DaemonConfig config = LoadConfig((tmp / "hatchd.yaml").string());
    const std::vector<Recorded> cycles = PlayCapture(config, (tmp / "capture.pcapng").string());
    fs::remove_all(tmp);
    if (cycles.empty()) {
        std::cerr << "web_harness: the scene gave no cycle\n";
        return 1;
    }

    asio::io_context io;
    web::HttpConfig hc;
    hc.port = static_cast<uint16_t>(std::stoi(Arg(argc, argv, "--port", "0")));
    hc.static_dir = static_dir;
    hc.control_token = Arg(argc, argv, "--token", "");
    web::HttpServer server(io, hc);
    web::CycleHistory history;
    web::CycleMetrics cycle_metrics;
    json last_cycle, last_view;
    uint64_t served = 0;
    const auto started = std::chrono::steady_clock::now();

    const auto status = [&] {
        const double up =
            std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
        json s = {{"run_id", 1},
                  {"uptime_s", up},
                  {"source", "web_harness: " + fs::path(scene_path).filename().string()},
                  {"m8", {{"connected", true}, {"packets", 0}, {"packets_per_s", 1076.7}}},
                  {"pt", {{"connected", true}, {"state", "connected"}, {"polls", 0}}},
                  {"scan", {{"state", "idle"}}},
                  {"pipeline", {{"cycles", served}, {"last_cycle_seq", served}}},
                  {"http", server.StatsJson()}};
        if (!last_cycle.is_null() && !last_cycle.value("found", false)) {
            s["pipeline"]["last_reason"] = last_cycle.value("reason", "");
        }
        return s;
    };
    const auto publish_next = [&] {
        const Recorded& r = cycles[served % cycles.size()];
        ++served;
        json c = r.cycle;
        json v = r.view;
        c["seq"] = served;
        v["seq"] = served;
        history.Add(c);
        cycle_metrics.Account(c);
        last_cycle = c;
        last_view = v;
        server.Publish("cycle", c);
        server.Publish("view", v);
        std::printf("published %llu\n", static_cast<unsigned long long>(served));
        std::fflush(stdout);
    };
    server.SetJsonProvider("status", status);
    server.SetJsonProvider("config", [&] { return json{{"yaml", DescribeConfig(config)}}; });
    server.SetJsonProvider("history", [&] { return history.Json(); });
    server.SetJsonProvider("cycle", [&] { return last_cycle; });
    server.SetJsonProvider("view", [&] { return last_view; });
    server.SetMetricsProvider([&] {
        web::MetricsSnapshot m;
        m.version = "0.1.0";
        m.build = "web_harness";
        cycle_metrics.Fill(m);
        web::FillFromStatus(status(), m);
        return web::RenderMetrics(m);
    });
    server.SetAction("scan", [&](const json&) {
        publish_next();
        return web::ActionReply{true, "", "", {{"accepted", true}}};
    });
    server.SetAction("stop", [&](const json&) {
        return web::ActionReply{true, "", "", {{"stopped", true}, {"parking", true}}};
    });
    server.Start();
    publish_next();

    asio::steady_timer every(io);
    const int every_ms = std::stoi(Arg(argc, argv, "--every-ms", "0"));
    std::function<void()> tick = [&] {
        every.expires_after(std::chrono::milliseconds(every_ms));
        every.async_wait([&](const boost::system::error_code& ec) {
            if (!ec) {
                publish_next();
                tick();
            }
        });
    };
    if (every_ms > 0) {
        tick();
    }
    std::printf("port %u\n", static_cast<unsigned>(server.port()));
    std::fflush(stdout);
    // Commands on stdin, handed to the loop; the end of stdin stops the harness.
    std::thread input([&] {
        std::string line;
        while (std::getline(std::cin, line) && line != "quit") {
            if (line == "next") {
                asio::post(io, publish_next);
            }
        }
        asio::post(io, [&] {
            server.Stop();
            every.cancel();
            io.stop();
        });
    });
    io.run();
    input.join();
    return 0;
}
