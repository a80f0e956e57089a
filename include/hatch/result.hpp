// What one cycle produces: edges, corners, size, or why the hatch was not found.
#pragma once

#include <Eigen/Core>

#include <array>
#include <cstdint>
#include <string>
#include <vector>

namespace hatch {

/// Edges by side (frames.md): x_min/x_max are lines of near-constant x (from PM^y, θ ≈ 0),
/// y_min/y_max lines of near-constant y (from PM^x, θ ≈ 90°).
enum class Side : uint8_t { kXMin = 0, kXMax = 1, kYMin = 2, kYMax = 3 };
const char* SideName(Side s);

/// Which image a line came from: PM^x holds the y edges, PM^y the x edges.
enum class Family : uint8_t { kAlongX = 0, kAlongY = 1 };

struct Line {
    double rho_m = 0.0;      ///< signed, Eq. (2)
    double theta_rad = 0.0;  ///< within the family's Hough window
};

/// One Hough peak checked along the image (§5.3).
struct LineCandidate {
    Family family = Family::kAlongX;
    Line line;
    uint32_t votes = 0;         ///< accumulator votes of the peak
    uint32_t segment_hits = 0;  ///< pixels on the longest segment
    double segment_length_m = 0.0;
    Eigen::Vector2d segment_start_m = Eigen::Vector2d::Zero();  ///< P-frame ends of the segment
    Eigen::Vector2d segment_end_m = Eigen::Vector2d::Zero();
    bool accepted = false;   ///< long enough with bounded gaps, and not a duplicate
    bool duplicate = false;  ///< runs along a stronger accepted line's segment
};

struct Edge {
    bool valid = false;
    Line line;
    uint32_t votes = 0;
    double length_m = 0.0;  ///< length of the supporting segment
};

struct Corner {
    Eigen::Vector2d p_m = Eigen::Vector2d::Zero();
    Side a = Side::kXMin;  ///< the two edges that meet here: its identity (frames.md)
    Side b = Side::kYMin;
};

enum class NotFound : uint8_t {
    kNone = 0,
    kNoPoints,         ///< nothing inside the geofence
    kMissingEdge,      ///< no accepted line on one side of the origin
    kSizeOutOfBounds,  ///< the edges found make a hatch larger than the configured bound
    kDegenerate,       ///< edges do not intersect into a proper quadrilateral
};

struct PipelineCounters {
    uint64_t points_offered = 0;
    uint64_t points_outside = 0;  ///< outside the geofence (or NaN)
    uint64_t voxels_set = 0;      ///< cells of G that went 0 → 1
    uint64_t pixels_x = 0;        ///< pixels set in PM^x
    uint64_t pixels_y = 0;        ///< pixels set in PM^y
    uint64_t pillars_touched = 0;
    uint64_t candidates_x = 0, candidates_y = 0;  ///< peaks checked per family
    uint64_t accepted_x = 0, accepted_y = 0;
};

struct CycleResult {
    bool found = false;
    NotFound reason_code = NotFound::kNone;
    std::string reason;             ///< human-readable, names the side when one is missing
    std::array<Edge, 4> edges;      ///< indexed by Side
    std::array<Corner, 4> corners;  ///< c0..c3 (frames.md)
    Eigen::Vector2d size_m = Eigen::Vector2d::Zero();  ///< [along x, along y]
    PipelineCounters counters;
    std::vector<LineCandidate> candidates;  ///< every peak checked, for debug images
};

}  // namespace hatch
