// hatch-sim SCENE.yaml --out DIR [--pcap] [--udp] [--points-csv] | --check (design.md).
// Thin: parse the command line, load the scene, hand over to WriteSimulation, report.
#include <chrono>
#include <cstdio>
#include <exception>
#include <string>

#include <CLI/CLI.hpp>

#include "hatch/sim/output.hpp"
#include "hatch/sim/scene.hpp"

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
    CLI11_PARSE(app, argc, argv);

    try {
        const hatch::sim::Scene scene = hatch::sim::LoadSceneFile(scene_path);
        if (check_only) {
            std::printf("%s: ok (%d cycles, %.1f s sweep)\n", scene_path.c_str(),
                        scene.cycles.count, hatch::sim::SweepDurationS(scene.pt));
            return 0;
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
        for (const auto& f : s.files) {
            std::fprintf(stderr, "hatch-sim: wrote %s\n", f.string().c_str());
        }
    } catch (const std::exception& e) {
        std::fprintf(stderr, "hatch-sim: %s\n", e.what());
        return 1;
    }
    return 0;
}
