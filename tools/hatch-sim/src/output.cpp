#include "hatch/sim/output.hpp"

#include "hatch/sim/capture_sink.hpp"

#include <memory>

#include <cmath>
#include <fstream>
#include <iomanip>
#include <stdexcept>
#include <system_error>

#include <nlohmann/json.hpp>

namespace hatch::sim {

PointsCsvSink::PointsCsvSink(const Simulator& sim, std::ostream& out) : sim_(sim), out_(out) {
    out_ << "t_s,cycle,laser,x_m,y_m,z_m,distance_m,intensity,pan_deg,tilt_deg\n";
    out_ << std::fixed;
}

void PointsCsvSink::OnFiring(const SimFiring& f) {
    const CycleTruth& c = sim_.truth()[static_cast<std::size_t>(f.cycle)];
    if (f.host_time_ns < c.scan_start_ns || f.host_time_ns > c.scan_end_ns) {
        return;
    }
    for (int l = 0; l < kLasers; ++l) {
        const Eigen::Vector3d p = sim_.PointInP(f, 0, l);
        if (std::isnan(p.x())) {
            continue;
        }
        const auto li = static_cast<std::size_t>(l);
        out_ << std::setprecision(9) << static_cast<double>(f.host_time_ns) * 1e-9 << ',' << f.cycle
             << ',' << l << ',' << std::setprecision(5) << p.x() << ',' << p.y() << ',' << p.z()
             << ',' << f.distance_m[0][li] << ',' << static_cast<int>(f.intensity[0][li]) << ','
             << f.pose.pan_rad * kRadToDeg << ',' << f.pose.tilt_rad * kRadToDeg << '\n';
        ++rows_;
    }
}

OutputSummary WriteSimulation(const Scene& scene,
                              const std::filesystem::path& dir,
                              const OutputOptions& options) {
    Simulator sim(scene);
    std::error_code ec;
    std::filesystem::create_directories(dir, ec);
    if (ec) {
        throw std::runtime_error("cannot create output directory '" + dir.string() +
                                 "': " + ec.message());
    }
    OutputSummary summary;
    // Every sink sees every event: the capture, and the points CSV when asked for.
    struct FanOut : SimSink {
        std::vector<SimSink*> sinks;
        void OnFiring(const SimFiring& f) override {
            for (SimSink* s : sinks)
                s->OnFiring(f);
        }
        void OnPtSample(const PtSample& p) override {
            for (SimSink* s : sinks)
                s->OnPtSample(p);
        }
        void OnCycleEnd(const CycleTruth& t) override {
            for (SimSink* s : sinks)
                s->OnCycleEnd(t);
        }
    } fan;
    std::unique_ptr<CaptureSink> capture;
    const std::filesystem::path capture_path =
        dir / (options.pcap ? "capture.pcap" : "capture.pcapng");
    if (options.capture) {
        CaptureSinkConfig cc;
        cc.pcapng = !options.pcap;
        cc.m8_udp = options.m8_udp;
        capture = std::make_unique<CaptureSink>(sim.scene(), capture_path, cc);
        fan.sinks.push_back(capture.get());
    }
    std::ofstream csv;
    std::unique_ptr<PointsCsvSink> points;
    const std::filesystem::path csv_path = dir / "points.csv";
    if (options.points_csv) {
        csv.open(csv_path);
        if (!csv) {
            throw std::runtime_error("cannot write '" + csv_path.string() + "'");
        }
        points = std::make_unique<PointsCsvSink>(sim, csv);
        fan.sinks.push_back(points.get());
    }
    sim.Run(fan);
    if (capture) {
        capture->Finish(sim.end_ns());
        summary.capture_loss = capture->loss();
        summary.files.push_back(capture_path);
        const std::filesystem::path yaml = dir / "hatchd.yaml";
        std::ofstream y(yaml);
        y << HatchdConfigYaml(sim.scene(), options.m8_udp);
        if (!y.flush()) {
            throw std::runtime_error("error while writing '" + yaml.string() + "'");
        }
        summary.files.push_back(yaml);
    }
    if (points) {
        if (!csv.flush()) {
            throw std::runtime_error("error while writing '" + csv_path.string() + "'");
        }
        summary.files.push_back(csv_path);
    }
    const std::filesystem::path truth = dir / "truth.json";
    nlohmann::json truth_json = TruthToJson(sim.scene(), sim.truth());
    if (capture) {
        // What this capture lost, for the evaluation's per-condition figures.
        const CaptureLossStats& l = summary.capture_loss;
        truth_json["capture"] = {{"m8_transport", options.m8_udp ? "udp" : "tcp"},
                                 {"tcp_segments", l.tcp_segments},
                                 {"tcp_segments_lost", l.tcp_segments_lost},
                                 {"udp_datagrams", l.udp_datagrams},
                                 {"udp_datagrams_lost", l.udp_datagrams_lost},
                                 {"ip_fragments", l.ip_fragments},
                                 {"ip_fragments_lost", l.ip_fragments_lost},
                                 {"datagrams_lost_by_fragment", l.datagrams_lost_by_fragment}};
    }
    WriteJsonFile(truth.string(), truth_json);
    summary.files.push_back(truth);
    summary.stats = sim.stats();
    return summary;
}

}  // namespace hatch::sim
