// hatch-sim SCENE.yaml --out DIR [--pcap] [--udp] [--points-csv] | --check | --live [...]
// (tools/hatch-sim/README.md). Thin: parse the command line, load the scene, hand over to
// WriteSimulation or to a LiveServer, report.
#include <poll.h>
#include <signal.h>
#include <time.h>
#include <unistd.h>

#include <array>
#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <exception>
#include <fstream>
#include <mutex>
#include <string>
#include <thread>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "hatch/sim/live.hpp"
#include "hatch/sim/output.hpp"
#include "hatch/sim/scene.hpp"

namespace {

std::mutex g_stdout_mutex;

void PrintLine(const std::string& line) {
    std::lock_guard<std::mutex> lock(g_stdout_mutex);
    std::fputs(line.c_str(), stdout);
    std::fputc('\n', stdout);
    std::fflush(stdout);
}

void WriteFile(const std::string& path, const std::string& text) {
    std::ofstream out(path);
    out << text;
    if (!out) {
        throw std::runtime_error("cannot write '" + path + "'");
    }
}

/// Fault commands, one a line on stdin, until EOF or stop (polled, so it never blocks exit).
void ReadCommands(hatch::sim::LiveServer& server, const std::atomic<bool>& stop) {
    std::string line;
    std::array<char, 1024> buf{};
    while (!stop) {
        pollfd p{STDIN_FILENO, POLLIN, 0};
        if (::poll(&p, 1, 100) <= 0) {
            continue;
        }
        const ssize_t n = ::read(STDIN_FILENO, buf.data(), buf.size());
        if (n <= 0) {
            return;  // EOF: keep serving, stop reading
        }
        line.append(buf.data(), static_cast<std::size_t>(n));
        std::size_t eol = 0;
        while ((eol = line.find('\n')) != std::string::npos) {
            const std::string cmd = line.substr(0, eol);
            line.erase(0, eol + 1);
            if (cmd.find_first_not_of(" \t\r") != std::string::npos) {
                PrintLine(server.Command(cmd).reply);
            }
        }
        if (line.size() > 4096) {
            line.clear();  // no command is that long
        }
    }
}

int RunLive(const hatch::sim::Scene& scene,
            const hatch::sim::LiveConfig& config,
            const std::string& truth_out,
            const std::string& config_out) {
    // Block the signals before any thread starts, then wait for one (or for the end).
    sigset_t set;
    sigemptyset(&set);
    sigaddset(&set, SIGINT);
    sigaddset(&set, SIGTERM);
    pthread_sigmask(SIG_BLOCK, &set, nullptr);
    // A reader of stdout that goes away must not kill the sensor (sockets use MSG_NOSIGNAL).
    std::signal(SIGPIPE, SIG_IGN);
    hatch::sim::LiveServer server(scene, config);
    if (!truth_out.empty()) {
        WriteFile(truth_out, server.TruthJson().dump(2) + "\n");
    }
    if (!config_out.empty()) {
        WriteFile(config_out, server.HatchdYaml());
    }
    server.Start();
    PrintLine(server.ReadyLine());
    std::atomic<bool> stop{false};
    std::thread reader([&] { ReadCommands(server, stop); });
    const timespec tick{0, 100'000'000};
    while (!server.finished()) {
        if (sigtimedwait(&set, nullptr, &tick) > 0) {
            break;
        }
    }
    stop = true;
    reader.join();
    server.Stop();
    PrintLine(server.SummaryLine());
    return 0;
}

}  // namespace

int main(int argc, char** argv) {
    CLI::App app{"hatch-sim: simulated M8 + PT scans of a hatch scene, with ground truth"};
    std::string scene_path;
    std::string out_dir;
    bool check_only = false;
    hatch::sim::OutputOptions options;
    app.add_option("scene", scene_path, "scene YAML (config/scenes/README.md)")->required();
    app.add_option("--out", out_dir, "output directory (capture, truth.json, hatchd.yaml)");
    app.add_flag("--points-csv", options.points_csv, "also write return-0 points in P as CSV");
    app.add_flag("--check", check_only, "validate the scene and exit");
    bool no_capture = false;
    app.add_flag("--pcap", options.pcap, "classic pcap (ns) instead of pcapng");
    app.add_flag("--udp", options.m8_udp, "the M8 as UDP datagrams (IPv4-fragmented at MTU 1500)");
    app.add_flag("--no-capture", no_capture, "truth.json only (no capture, no hatchd.yaml)");
    bool live = false;
    hatch::sim::LiveConfig live_cfg;
    std::string m8_udp, truth_out, config_out;
    double client_buffer_kib = static_cast<double>(live_cfg.client_buffer_bytes) / 1024.0;
    app.add_flag("--live", live, "serve the scene on loopback in real time (README --live)");
    app.add_option("--m8-port", live_cfg.m8_port, "live: M8 TCP port (0: ephemeral)")
        ->capture_default_str();
    app.add_option("--m8-udp", m8_udp, "live: send the M8 packets as UDP to 127.x.y.z:PORT");
    app.add_option("--device-info-port", live_cfg.device_info_port,
                   "live: deviceInfo HTTP port (0: ephemeral, -1: off)")
        ->capture_default_str();
    app.add_option("--pt-port", live_cfg.pt_port, "live: PT Modbus/TCP port (0: ephemeral)")
        ->capture_default_str();
    app.add_flag("--pt-rtu-pty", live_cfg.pt_rtu_pty, "live: PT as Modbus RTU on a pty");
    app.add_option("--pt-rtu-baud", live_cfg.pt_rtu_baud, "live: the pty's nominal baud rate")
        ->capture_default_str();
    app.add_option("--duration-s", live_cfg.duration_s, "live: stop after this long (0: never)");
    app.add_option("--chunk-ms", live_cfg.chunk_ms, "live: generate and send every this often")
        ->capture_default_str();
    app.add_option("--live-motion", live_cfg.live_motion_period_s,
                   "live: step through the cycles' hatch poses, one every this many seconds");
    app.add_option("--client-buffer-kib", client_buffer_kib,
                   "live: unsent KiB per M8 client before it is dropped")
        ->capture_default_str();
    app.add_option("--truth-out", truth_out, "live: the served hatch's truth (JSON)");
    app.add_option("--config-out", config_out, "live: the hatchd.yaml for this run");
    CLI11_PARSE(app, argc, argv);

    try {
        const hatch::sim::Scene scene = hatch::sim::LoadSceneFile(scene_path);
        if (check_only) {
            std::printf("%s: ok (%d cycles, %.1f s sweep)\n", scene_path.c_str(),
                        scene.cycles.count, hatch::sim::SweepDurationS(scene.pt));
            return 0;
        }
        if (live) {
            if (!out_dir.empty()) {
                std::fprintf(stderr, "hatch-sim: --live and --out exclude each other\n");
                return 2;
            }
            if (!m8_udp.empty()) {
                live_cfg.m8_udp = true;
                hatch::sim::ParseLoopbackEndpoint(m8_udp, live_cfg.m8_udp_host,
                                                  live_cfg.m8_udp_port);
            }
            if (!(client_buffer_kib > 0.0 && client_buffer_kib < 65536.0)) {
                std::fprintf(stderr, "hatch-sim: --client-buffer-kib must be in (0, 65536)\n");
                return 2;
            }
            live_cfg.client_buffer_bytes = static_cast<std::size_t>(client_buffer_kib * 1024.0);
            return RunLive(scene, live_cfg, truth_out, config_out);
        }
        if (out_dir.empty()) {
            std::fprintf(stderr, "hatch-sim: --out DIR is required (or --check)\n");
            return 2;
        }
        options.capture = !no_capture;
        const auto t0 = std::chrono::steady_clock::now();
        const hatch::sim::OutputSummary s = hatch::sim::WriteSimulation(scene, out_dir, options);
        const std::chrono::duration<double> wall = std::chrono::steady_clock::now() - t0;
        std::fprintf(stderr,
                     "hatch-sim: %llu firings, %llu rays (%llu hits, %llu misses, %llu dropouts, "
                     "%llu dust), %llu PT samples, %llu cycles in %.2f s\n",
                     static_cast<unsigned long long>(s.stats.firings),
                     static_cast<unsigned long long>(s.stats.rays),
                     static_cast<unsigned long long>(s.stats.hits),
                     static_cast<unsigned long long>(s.stats.misses),
                     static_cast<unsigned long long>(s.stats.dropouts),
                     static_cast<unsigned long long>(s.stats.dust_echoes),
                     static_cast<unsigned long long>(s.stats.pt_samples),
                     static_cast<unsigned long long>(s.stats.cycles), wall.count());
        const hatch::sim::CaptureLossStats& l = s.capture_loss;
        if (l.tcp_segments_lost + l.udp_datagrams_lost + l.ip_fragments_lost > 0) {
            std::fprintf(stderr,
                         "hatch-sim: the capture lost %llu of %llu M8 TCP segments, %llu of %llu "
                         "datagrams whole and %llu of %llu fragments (%llu datagrams)\n",
                         static_cast<unsigned long long>(l.tcp_segments_lost),
                         static_cast<unsigned long long>(l.tcp_segments),
                         static_cast<unsigned long long>(l.udp_datagrams_lost),
                         static_cast<unsigned long long>(l.udp_datagrams),
                         static_cast<unsigned long long>(l.ip_fragments_lost),
                         static_cast<unsigned long long>(l.ip_fragments),
                         static_cast<unsigned long long>(l.datagrams_lost_by_fragment));
        }
        for (const auto& f : s.files) {
            std::fprintf(stderr, "hatch-sim: wrote %s\n", f.string().c_str());
        }
    } catch (const std::exception& e) {
        std::fprintf(stderr, "hatch-sim: %s\n", e.what());
        return 1;
    }
    return 0;
}
