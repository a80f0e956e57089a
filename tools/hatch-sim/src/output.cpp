#include "hatch/sim/output.hpp"

#include <cmath>
#include <fstream>
#include <iomanip>
#include <stdexcept>
#include <system_error>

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
    if (options.points_csv) {
        const std::filesystem::path path = dir / "points.csv";
        std::ofstream out(path);
        if (!out) {
            throw std::runtime_error("cannot write '" + path.string() + "'");
        }
        PointsCsvSink sink(sim, out);
        sim.Run(sink);
        if (!out.flush()) {
            throw std::runtime_error("error while writing '" + path.string() + "'");
        }
        summary.files.push_back(path);
    } else {
        SimSink nothing;
        sim.Run(nothing);
    }
    const std::filesystem::path truth = dir / "truth.json";
    WriteTruthJson(truth.string(), sim.scene(), sim.truth());
    summary.files.push_back(truth);
    summary.stats = sim.stats();
    return summary;
}

}  // namespace hatch::sim
