// The physics stage of hatch-sim: a time-ordered stream of M8 firings cast against the
// scene with the PT pose of each firing's instant, the PT's reported samples, and per-cycle truth.
// The M8 encoder, the pcap writer and the PT (Modbus) simulator plug in as SimSinks later; this
// stage knows nothing of bytes or sockets.
#pragma once

#include <array>
#include <cstdint>
#include <functional>
#include <limits>
#include <vector>

#include <Eigen/Core>

#include "hatch/sim/rng.hpp"
#include "hatch/sim/scene.hpp"
#include "hatch/sim/truth.hpp"
#include "hatch/sim/world.hpp"
#include "hatch/transform.hpp"

namespace hatch::sim {

inline constexpr int kLasers = 8;
inline constexpr int kReturns = 3;

struct PtPose {
    double pan_rad = 0.0;
    double tilt_rad = 0.0;
};

/// One M8 firing: 8 lasers × 3 returns, filled as docs/m8-wire.md "Geometry" says (inferred):
/// one echo → the same value in all three; dust in front → return 1 (first) = dust, return 2
/// (last) = surface, return 0 (strongest) = the brighter. An encoder builds packets of 50 of these
/// and stamps each packet with its last firing's sensor_stamp_ns (docs/m8-wire.md "Timing").
struct SimFiring {
    std::uint64_t index = 0;           ///< firing number since sim start
    std::int64_t host_time_ns = 0;     ///< true time, host (capture) clock, UNIX ns
    std::int64_t sensor_stamp_ns = 0;  ///< the M8's own clock (GPS UNIX ns, or since boot)
    std::uint16_t position = 0;        ///< encoder count 0..10399 as the sensor reports it
    int cycle = 0;                     ///< which cycle's hatch pose was in force
    PtPose pose;                       ///< the true PT pose at host_time_ns
    std::array<std::array<float, kLasers>, kReturns> distance_m{};  ///< 0 = no echo
    std::array<std::array<std::uint8_t, kLasers>, kReturns> intensity{};
};

/// A PT reading as the poller would see it: the angles were true at host_time_ns − latency.
struct PtSample {
    std::int64_t host_time_ns = 0;
    double pan_deg = 0.0;
    double tilt_deg = 0.0;
};

/// Where the physics stage delivers its output, in time order (PT samples first on a tie,
/// a cycle's truth after the firings of its scan end).
class SimSink {
  public:
    virtual ~SimSink() = default;
    virtual void OnFiring(const SimFiring& firing) { (void)firing; }
    virtual void OnPtSample(const PtSample& sample) { (void)sample; }
    virtual void OnCycleEnd(const CycleTruth& truth) { (void)truth; }
};

struct SimStats {
    std::uint64_t firings = 0;
    std::uint64_t rays = 0;         ///< beams cast
    std::uint64_t hits = 0;         ///< beams with a surface echo reported
    std::uint64_t misses = 0;       ///< nothing within range (or under the minimum range)
    std::uint64_t dropouts = 0;     ///< surface echo lost by the dropout model
    std::uint64_t dust_echoes = 0;  ///< dust echoes reported
    std::uint64_t pt_samples = 0;
    std::uint64_t cycles = 0;
};

/// Unit direction of laser `v_rad` at encoder `position` in L (docs/m8-wire.md "Geometry").
Eigen::Vector3d BeamDirectionL(int position, double v_rad);
/// h(p) = 2π·((p + 5200) mod 10400)/10400 − π.
double EncoderAngleRad(int position);

class Simulator {
  public:
    /// Validates the scene (throws std::invalid_argument naming the field) and prepares the world
    /// and the per-cycle truth.
    explicit Simulator(Scene scene);

    /// Generates, in time order, every event with host time < until_ns not yet generated.
    /// Returns false once the whole timeline has been generated.
    bool Advance(std::int64_t until_ns, SimSink& sink);
    /// The whole timeline at once.
    void Run(SimSink& sink) { Advance(std::numeric_limits<std::int64_t>::max(), sink); }

    const Scene& scene() const { return scene_; }
    const std::vector<CycleTruth>& truth() const { return truth_; }
    const SimStats& stats() const { return stats_; }
    const PtMount& mount() const { return mount_; }
    std::int64_t start_ns() const { return start_ns_; }
    std::int64_t end_ns() const { return end_ns_; }

    /// The true PT pose at host time t_ns: the scene's script (sweeps, returns, holds), or the
    /// pose source when one is set.
    PtPose TruePoseAt(std::int64_t t_ns) const;
    /// Replaces the script by another source of true poses, e.g. a PT simulator that moves as
    /// hatchd commands it (live mode). The per-cycle truth keeps the scripted scan times.
    void SetPoseSource(std::function<PtPose(std::int64_t host_time_ns)> source) {
        pose_source_ = std::move(source);
    }
    /// The hatch pose of cycle i (motion between cycles, paper §6.4).
    HatchPose HatchPoseOfCycle(int i) const;
    /// Which cycle's hatch pose holds at host time t_ns: cycle i from the end of scan i − 1 to
    /// the end of scan i (the hatch moves only while the PT is not sweeping).
    int CycleAt(std::int64_t t_ns) const;
    /// Whether the grab (cycles.grab) hangs in view at host time t_ns.
    bool GrabVisibleAt(std::int64_t t_ns) const;
    /// Return r of laser l of a firing as a point in P (with the firing's true pose), as a
    /// decoder with perfect angles would compute it; NaN when that return is empty.
    Eigen::Vector3d PointInP(const SimFiring& f, int r, int l) const;

  private:
    std::int64_t FiringTimeNs(std::uint64_t k) const;
    std::int64_t SampleTimeNs(std::uint64_t j) const;
    void MakeFiring(std::uint64_t k, SimFiring& f);

    Scene scene_;
    PtMount mount_;
    World world_;
    std::vector<CycleTruth> truth_;
    SimStats stats_;
    std::int64_t start_ns_ = 0, end_ns_ = 0;
    std::uint64_t next_firing_ = 0, next_sample_ = 0;
    std::size_t next_cycle_ = 0;
    int world_cycle_ = -1;
    std::array<double, kLasers> cos_v_{}, sin_v_{};
    std::vector<double> cos_h_, sin_h_;
    Rng rng_;
    std::function<PtPose(std::int64_t)> pose_source_;
};

}  // namespace hatch::sim
