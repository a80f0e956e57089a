// Writing a simulation to a directory: what `hatch-sim SCENE.yaml --out DIR` does. truth.json
// always; capture.pcapng (or .pcap) with the M8 and Modbus/TCP traffic and the hatchd.yaml that
// replays it (capture_sink.hpp); points.csv (return 0 of every echo, in P) on request, for quick
// looks and for checks against a decoder.
#pragma once

#include <cstdint>
#include <filesystem>
#include <ostream>
#include <string>
#include <vector>

#include "hatch/sim/capture_sink.hpp"
#include "hatch/sim/simulator.hpp"

namespace hatch::sim {

/// Streams return 0 of every echo fired during a scan (between a cycle's scan start and end) as
/// CSV in P: `t_s,cycle,laser,x_m,y_m,z_m,distance_m,intensity,pan_deg,tilt_deg` (t_s: host
/// UNIX seconds). Echoes between scans are left out: they are not part of any cycle's cloud.
class PointsCsvSink : public SimSink {
  public:
    PointsCsvSink(const Simulator& sim, std::ostream& out);
    void OnFiring(const SimFiring& f) override;
    std::uint64_t rows() const { return rows_; }

  private:
    const Simulator& sim_;
    std::ostream& out_;
    std::uint64_t rows_ = 0;
};

struct OutputOptions {
    bool points_csv = false;
    bool capture = true;  ///< capture.pcapng (or .pcap) and hatchd.yaml
    bool pcap = false;    ///< classic pcap (ns) instead of pcapng
    bool m8_udp = false;  ///< the M8 as UDP datagrams (IPv4-fragmented) instead of TCP
};

struct OutputSummary {
    SimStats stats;
    CaptureLossStats capture_loss;             ///< zero without a capture
    std::vector<std::filesystem::path> files;  ///< what was written
};

/// Runs the whole scene and writes into `dir` (created if missing). Throws std::runtime_error on
/// any file error; the scene is validated by the Simulator (std::invalid_argument).
OutputSummary WriteSimulation(const Scene& scene,
                              const std::filesystem::path& dir,
                              const OutputOptions& options = {});

}  // namespace hatch::sim
