// Ground truth per cycle ("Outputs"): the inner top edge of the coaming as four edges
// (ρ, θ) and four corners c0..c3 in P, named and ordered exactly as docs/frames.md "Edges" and
// "Corners" say, plus the scene itself, written as truth.json.
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <nlohmann/json_fwd.hpp>

#include "hatch/enum_table.hpp"
#include "hatch/sim/scene.hpp"
#include "hatch/sim/world.hpp"

namespace hatch::sim {

enum class EdgeName { kXMin, kXMax, kYMin, kYMax };
/// The same words as hatchd's sides (docs/frames.md), kept in a table of the simulator's own: the
/// truth never takes its words from the pipeline it is the check of.
inline constexpr auto kEdgeNameNames = std::to_array<EnumName<EdgeName>>({
    {EdgeName::kXMin, "x_min"},
    {EdgeName::kXMax, "x_max"},
    {EdgeName::kYMin, "y_min"},
    {EdgeName::kYMax, "y_max"},
});
constexpr const char* EdgeNameString(EdgeName e) {
    return NameOf(kEdgeNameNames, e, "x_min");
}

/// A line ρ = x cos θ + y sin θ in P; θ near 0 for x edges, near π/2 for y edges (docs/frames.md).
struct EdgeTruth {
    EdgeName name = EdgeName::kXMin;
    double rho_m = 0.0;
    double theta_rad = 0.0;
    double length_m = 0.0;  ///< the edge's length between its two corners
};

struct CornerTruth {
    Eigen::Vector2d xy_m = Eigen::Vector2d::Zero();
    EdgeName edge_a = EdgeName::kXMin;  ///< the x edge meeting here
    EdgeName edge_b = EdgeName::kYMin;  ///< the y edge meeting here
};

/// How much of one wall's top edge (the inner top edge of the coaming) a scan could see: the
/// points of it that no cargo covers, that enough beams of the sweep pass over (within the range
/// limits), and that the sensor sees without anything in the way.
struct WallVisibility {
    double fraction = 0.0;   ///< of the edge's length
    double longest_m = 0.0;  ///< the longest visible stretch in one piece
    bool in_view = false;    ///< longest_m ≥ kWallInViewMinLengthM
    /// The median height of the wall's inner face above the cargo (or the floor) along the part
    /// of the edge not buried, capped at the plate's depth: what a pillar at the wall can hold.
    double face_m = 0.0;
};

/// A wall counts as in view (truth.json `walls_visible`) when at least this much of its top edge
/// is visible in one piece: enough for a line to be drawn through it, well short of any
/// configured minimum edge length (a rail car's 2.6 m end wall half under a heap still counts).
inline constexpr double kWallInViewMinLengthM = 1.0;

struct CycleTruth {
    int index = 0;
    std::int64_t scan_start_ns = 0;  ///< host clock (UNIX ns), sweep begins
    std::int64_t scan_end_ns = 0;    ///< host clock (UNIX ns), sweep ends
    int direction = 1;  ///< sign of the scan-axis angle change during the sweep (SweepDirection)
    HatchPose pose;
    std::array<EdgeTruth, 4> edges{};      ///< x_min, x_max, y_min, y_max, in that order
    std::array<CornerTruth, 4> corners{};  ///< c0..c3
    Eigen::Vector2d size_m = Eigen::Vector2d::Zero();  ///< [along x, along y]
    /// Per side, in `edges` order; the Simulator fills it, ComputeHatchTruth leaves it empty.
    std::optional<std::array<WallVisibility, 4>> walls;
};

/// Edges and corners of the opening for one hatch pose (timing left zero).
CycleTruth ComputeHatchTruth(const HatchConfig& hatch, const HatchPose& pose);

/// docs/frames.md "Corners": c0 nearest the P origin, then increasing atan2 about `centre`.
std::array<CornerTruth, 4> OrderCorners(const std::array<CornerTruth, 4>& corners,
                                        const Eigen::Vector2d& centre);

/// Every scene parameter, degrees and metres as in the YAML.
nlohmann::json SceneToJson(const Scene& scene);
/// {"scene": ..., "cycles": [...]} with times as UNIX seconds and angles in degrees.
nlohmann::json TruthToJson(const Scene& scene, const std::vector<CycleTruth>& cycles);
/// Writes `j` (indented) to `path`. Throws std::runtime_error when the file cannot be written.
void WriteJsonFile(const std::string& path, const nlohmann::json& j);
/// Writes TruthToJson to `path`. Throws std::runtime_error when the file cannot be written.
void WriteTruthJson(const std::string& path,
                    const Scene& scene,
                    const std::vector<CycleTruth>& cycles);

}  // namespace hatch::sim
