// Tracking the hatch across cycles (the paper's §7.3: "the
// results could be filtered across time … to reduce variation, estimate motion, and remove
// outlier measurements"). An extended Kalman filter on the hatch state in P, fed by the four
// edges of each cycle, each edge gated on its own innovation (χ², 2 dof in ρ and θ).
//
// State x = [c_x, c_y, v_x, v_y, ψ, L, W]: the centre (m) and its velocity (m/s) with a
// constant-velocity model (the ship drifts, the rail car creeps), the yaw ψ (rad) and the size
// L × W (m) as slow random walks (nearly constant). Each edge measures (docs/frames.md "Edges"):
//   x_min / x_max: θ = ψ,        ρ = c_x cos ψ + c_y sin ψ ∓ L/2
//   y_min / y_max: θ = ψ + π/2,  ρ = −c_x sin ψ + c_y cos ψ ∓ W/2
// A wall that this cycle did not see (missing, or gated out) is carried from the track and is
// always flagged `observed = false` with a note saying from what; the cycle's raw result is
// never changed.
#pragma once

#include "hatch/enum_table.hpp"
#include "hatch/result.hpp"

#include <Eigen/Core>

#include <array>
#include <cstdint>
#include <optional>
#include <string>

namespace hatch {

/// One edge measurement handed to the tracker.
struct EdgeObservation {
    bool present = false;
    Line line;
    /// σ of the wall's position across the line at its segment's midpoint (m); ≤ 0 means the
    /// tracker's default (TrackerConfig::edge_sigma_m). Sub-cell refinement may supply its own.
    double sigma_m = 0.0;
    /// σ of its direction (rad); ≤ 0: from the segment length (TrackerConfig::theta_sigma_*).
    double sigma_theta_rad = 0.0;
    double length_m = 0.0;  ///< supporting segment (sets σ_θ)
    /// Where the segment's midpoint is in P: ρ and θ errors are correlated through it.
    bool has_midpoint = false;
    Eigen::Vector2d midpoint_m = Eigen::Vector2d::Zero();
};

/// The four edges of one cycle, indexed by Side.
struct EdgeObservations {
    std::array<EdgeObservation, 4> edges;
    int Count() const;
};

/// The valid edges of a cycle (found or not: a cycle missing one wall still carries the other
/// three), with each edge's segment midpoint taken from its candidate line, and the σ's of the
/// sub-cell refinement (CycleResult::edge_fits) when the pipeline estimated them.
EdgeObservations ObservationsFromCycle(const CycleResult& cycle);

struct TrackerConfig {
    // Measurement model.
    double edge_sigma_m = 0.03;  ///< default σ of an edge's position (cell c, noise)
    /// Floors on a σ the cycle supplies (refinement): a least-squares σ from many pixels leaves
    /// out what the pixels share (voxel grid, wall roughness, PT angle error).
    double edge_sigma_floor_m = 0.01;
    double theta_sigma_supplied_floor_rad = 0.0005;
    double theta_sigma_floor_rad = 0.003;  ///< σ_θ floor (Hough θ step 0.002 rad, walls bend)
    double theta_sigma_cell_m = 0.05;      ///< σ_θ also ≥ this / segment length (cell size c)
    // Process model (per √ of time: the noise grows with the time between scans).
    /// White acceleration of the centre. Small: at 30 s a cycle it lets the velocity change by
    /// 0.03 mm/s a cycle, so the tracked edges average over ~10 cycles (PSTD ≤ raw / 2); moves
    /// faster than that are caught by the gate and restart the track (move_confirm_cycles).
    double accel_sigma_m_s2 = 1e-6;
    double yaw_rate_sigma_rad_s = 1e-5;     ///< random walk of ψ
    double size_rate_sigma_m_s = 5e-6;      ///< random walk of L and W (a hatch does not grow)
    double init_velocity_sigma_m_s = 0.01;  ///< prior on the velocity of a new track
    double init_sigma_m = 10.0;             ///< prior on anything a new track's edges do not fix
    // Gate: an edge whose innovation has d² = νᵀ S⁻¹ ν above this is an outlier.
    double gate_chi2 = 11.62;  ///< χ²(2 dof), p = 0.997
    // Re-initialisation.
    double max_gap_s = 600.0;   ///< a longer gap between scans starts a new track
    int max_coast_cycles = 10;  ///< cycles without any used edge before the track is lost
    /// A rejected cycle whose gated walls moved together (both walls of an axis off the track
    /// by the same amount: the size agrees within rigid_move_sigmas) is the same hatch moved
    /// (a ship's step on its moorings, §6.4): the track restarts from it at once.
    bool restart_on_rigid_move = true;
    double rigid_move_sigmas = 3.0;
    int move_confirm_cycles = 2;  ///< otherwise: rejected cycles in a row that agree
    int max_rejected_cycles = 5;  ///< rejected cycles in a row, agreeing or not
    /// Optional known hatch size [along x, along y] (m): a track can start from three walls,
    /// and a wall not seen yet is carried from it.
    std::optional<Eigen::Vector2d> known_size_m;
    double known_size_sigma_m = 0.03;
    /// A track only starts from edges making a hatch within these bounds (Assumption 5).
    Eigen::Vector2d min_size_m{1.0, 1.0};
    Eigen::Vector2d max_size_m{40.0, 30.0};
    // Confidence = exp(−σ_max / confidence_sigma_m) · 0.5^(cycles since full / half life).
    double confidence_sigma_m = 0.05;
    double confidence_half_life_cycles = 3.0;

    /// Throws std::invalid_argument naming the first impossible field.
    void Validate() const;
};

enum class TrackStatus : uint8_t {
    kNoTrack = 0,  ///< no track, and this cycle could not start one
    kStarted,      ///< this cycle started a (new) track: see TrackedHatch::note
    kUpdated,      ///< at least one edge of this cycle was used
    kCoasting,     ///< no edge used: the state is the prediction
};
inline constexpr auto kTrackStatusNames = std::to_array<EnumName<TrackStatus>>({
    {TrackStatus::kNoTrack, "no_track"},
    {TrackStatus::kStarted, "started"},
    {TrackStatus::kUpdated, "updated"},
    {TrackStatus::kCoasting, "coasting"},
});
constexpr const char* TrackStatusName(TrackStatus s) {
    return NameOf(kTrackStatusNames, s);
}

enum class EdgeUse : uint8_t {
    kObserved = 0,  ///< measured this cycle and used
    kGated,         ///< measured, but rejected by the gate: carried from the track
    kMissing,       ///< not measured this cycle: carried from the track
};
inline constexpr auto kEdgeUseNames = std::to_array<EnumName<EdgeUse>>(
    {{EdgeUse::kObserved, "observed"}, {EdgeUse::kGated, "gated"}, {EdgeUse::kMissing, "missing"}});
constexpr const char* EdgeUseName(EdgeUse u) {
    return NameOf(kEdgeUseNames, u);
}

struct TrackedEdge {
    Side side = Side::kXMin;
    Line line;              ///< the tracked edge (after this cycle's update)
    double sigma_m = 0.0;   ///< σ of its position (ρ)
    bool observed = false;  ///< true only when this cycle's measurement was used
    EdgeUse use = EdgeUse::kMissing;
    bool measured = false;  ///< this cycle had a line for this side (used or gated)
    Line measured_line;
    double innovation_m = 0.0;    ///< measured − predicted, across the line at its midpoint
    double mahalanobis_sq = 0.0;  ///< d² of the innovation (ρ, θ)
    uint32_t cycles_since_observed = 0;
    /// Seen in some cycle of this track (false: only ever placed from the size, never seen).
    bool ever_observed = false;
    double last_observed_s = 0.0;  ///< scan time when it was last used (when ever_observed)
    std::string note;              ///< "y_max carried from the track (size 15.30 m, 3 cycles old)"
};

struct TrackedHatch {
    bool valid = false;  ///< a track exists (started now or earlier)
    TrackStatus status = TrackStatus::kNoTrack;
    std::string note;           ///< why a track started or why there is none
    uint64_t track_id = 0;      ///< increases by one per started track
    uint32_t track_cycles = 0;  ///< cycles in this track, this one included
    double time_s = 0.0;
    Eigen::Vector2d centre_m = Eigen::Vector2d::Zero();
    double yaw_rad = 0.0;
    Eigen::Vector2d size_m = Eigen::Vector2d::Zero();  ///< [along x, along y]
    Eigen::Vector2d velocity_m_s = Eigen::Vector2d::Zero();
    Eigen::Vector2d centre_sigma_m = Eigen::Vector2d::Zero();
    double yaw_sigma_rad = 0.0;
    Eigen::Vector2d size_sigma_m = Eigen::Vector2d::Zero();
    Eigen::Vector2d velocity_sigma_m_s = Eigen::Vector2d::Zero();
    std::array<TrackedEdge, 4> edges;  ///< indexed by Side
    /// This cycle's walls disagreed with the track (two or more gated, or every one measured)
    /// and the track did not restart from them: the state is the prediction, and this scan
    /// says something else is there.
    bool rejected = false;
    bool corners_valid = false;
    std::array<Corner, 4> corners;  ///< c0..c3 (docs/frames.md "Corners"), from the tracked edges
    /// σ of each corner (√ trace of its 2 × 2 covariance, from the state's covariance).
    std::array<double, 4> corner_sigma_m{};
    double confidence = 0.0;                     ///< in [0, 1]
    uint32_t edges_observed = 0;                 ///< used this cycle
    uint32_t cycles_since_full_observation = 0;  ///< 0: all four walls were used this cycle
};

/// Why tracks started or cycles were rejected: every decision is counted.
struct TrackerCounters {
    uint64_t cycles = 0;
    uint64_t updated = 0;
    uint64_t coasted = 0;
    uint64_t no_track = 0;  ///< cycles with no track that could not start one
    uint64_t rejected = 0;  ///< cycles with two or more edges gated, or all measured
    std::array<uint64_t, 4> edges_used{};
    std::array<uint64_t, 4> edges_gated{};
    std::array<uint64_t, 4> edges_missing{};
    uint64_t started_first = 0;           ///< first track
    uint64_t started_gap = 0;             ///< after max_gap_s without a scan
    uint64_t started_time_backwards = 0;  ///< scan time went back (a replay loop)
    uint64_t started_lost = 0;            ///< after max_coast_cycles without a used edge
    uint64_t started_moved = 0;           ///< rejected cycles that agree with each other: it moved
    uint64_t started_persistent = 0;      ///< max_rejected_cycles rejected in a row
};

/// The size the track holds, for the exactly-full-hatch fit (full_hatch.hpp).
struct SizePrior {
    Eigen::Vector2d size_m = Eigen::Vector2d::Zero();
    Eigen::Vector2d sigma_m = Eigen::Vector2d::Zero();
    std::array<uint32_t, 2> cycles_old{};  ///< since both walls of that axis were seen
    std::array<bool, 2> from_config{};     ///< never measured: the configured size
};

/// The track predicted to a later scan (that scan's Hough window, track_window.hpp).
struct PredictedWalls {
    double time_s = 0.0;
    std::array<Line, 4> lines;            ///< indexed by Side, Eq. (2)'s form
    std::array<double, 4> sigma_rho_m{};  ///< σ of each line's ρ (through the origin)
    std::array<double, 4> sigma_theta_rad{};
    /// ∂ρ/∂θ of each wall at its midpoint (the midpoint's along-line coordinate): how far ρ
    /// moves when the Hough peak's θ is off.
    std::array<double, 4> along_m{};
    Eigen::Vector2d size_m = Eigen::Vector2d::Zero();
    double confidence = 0.0;  ///< as TrackedHatch::confidence, with the predicted σ
};

class HatchTracker {
  public:
    /// Validates the config (throws std::invalid_argument naming the field).
    explicit HatchTracker(const TrackerConfig& config);

    /// One cycle: the raw result (never changed) and its scan time (s, any monotonic clock).
    TrackedHatch Update(const CycleResult& cycle, double time_s);
    TrackedHatch Update(const EdgeObservations& observations, double time_s);

    /// The current track predicted to `time_s` (not changed: Update still predicts itself);
    /// nullopt without a track. Pure: no state changes.
    std::optional<PredictedWalls> PredictWalls(double time_s) const;

    /// Forgets the track (the next initialisable cycle starts a new one).
    void Reset();

    bool has_track() const { return has_track_; }
    std::optional<SizePrior> Size() const;
    const TrackerCounters& counters() const { return counters_; }
    const TrackerConfig& config() const { return config_; }

    static constexpr int kStateSize = 7;
    using State = Eigen::Matrix<double, kStateSize, 1>;
    using Covariance = Eigen::Matrix<double, kStateSize, kStateSize>;

  private:
    struct Track {
        State x = State::Zero();
        Covariance p = Covariance::Zero();
        double time_s = 0.0;
        std::array<uint32_t, 4> cycles_since_observed{};
        std::array<bool, 4> ever_observed{};
        std::array<double, 4> last_observed_s{};
        std::array<uint32_t, 2> axis_cycles_old{};  // since both walls of an axis were used
        std::array<bool, 2> axis_from_config{};
        uint32_t cycles_since_full = 0;
        uint32_t cycles_since_used = 0;
        uint32_t cycles = 0;
    };
    std::optional<Track> StartTrack(const EdgeObservations& obs,
                                    double time_s,
                                    const Track* velocity_from) const;
    void Predict(Track& t, double time_s) const;
    TrackedHatch Report(const Track& t,
                        TrackStatus status,
                        const std::array<TrackedEdge, 4>& edges) const;

    // The steps of Update (see tracker.cpp).
    struct Gating;
    EdgeObservations UsableObservations(const EdgeObservations& in);
    void DropStaleTrack(double time_s, uint64_t*& start_counter, std::string& start_note);
    TrackedHatch StartNew(const Track& t,
                          uint64_t* counter,
                          const std::string& note,
                          std::array<TrackedEdge, 4>& edges);
    Gating GateEdges(const Track& prior,
                     const EdgeObservations& obs,
                     std::array<TrackedEdge, 4>& edges);
    std::optional<TrackedHatch> RestartOnMove(const Track& prior,
                                              const EdgeObservations& obs,
                                              double time_s,
                                              const Gating& gating,
                                              std::array<TrackedEdge, 4>& edges);
    std::optional<TrackedHatch> RestartOnPersistentGating(const EdgeObservations& obs,
                                                          double time_s,
                                                          std::array<TrackedEdge, 4>& edges);
    TrackedHatch ApplyEdges(const Track& prior,
                            const EdgeObservations& obs,
                            bool rejected,
                            std::array<TrackedEdge, 4>& edges);

    TrackerConfig config_;
    bool has_track_ = false;
    Track track_;
    std::optional<Track> pending_;  // the hypothesis of the last rejected cycle (a move?)
    int pending_cycles_ = 0;
    int rejected_in_row_ = 0;
    std::array<int, 4> gated_in_row_{};
    uint64_t track_id_ = 0;
    TrackerCounters counters_;
};

}  // namespace hatch
