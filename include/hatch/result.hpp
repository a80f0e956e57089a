// What one cycle produces: edges, corners, size, or why the hatch was not found.
#pragma once

#include "hatch/enum_table.hpp"

#include <Eigen/Core>

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

namespace hatch {

/// Edges by side (docs/frames.md "Edges"): x_min/x_max are lines of near-constant x (from PM^y,
/// θ ≈ 0), y_min/y_max lines of near-constant y (from PM^x, θ ≈ 90°).
enum class Side : uint8_t { kXMin = 0, kXMax = 1, kYMin = 2, kYMax = 3 };
inline constexpr auto kSideNames = std::to_array<EnumName<Side>>({
    {Side::kXMin, "x_min"},
    {Side::kXMax, "x_max"},
    {Side::kYMin, "y_min"},
    {Side::kYMax, "y_max"},
});
constexpr const char* SideName(Side s) {
    return NameOf(kSideNames, s);
}

/// Which image a line came from: PM^x holds the y edges, PM^y the x edges.
enum class Family : uint8_t { kAlongX = 0, kAlongY = 1 };

/// Which pair of images a line was traced in. A wall's face may stand less than b_e above the
/// cargo (a hatch filled to within b_e of its coaming): its pillars never reach b_e / c, so it
/// is missing from PM^x and PM^y. The shallow pair is rasterised at the same time with the
/// lower threshold (PipelineConfig::shallow_wall_depth_m) and searched only when the deep pair
/// gives no hatch (docs/beyond-paper.md "Shallow walls").
enum class WallTier : uint8_t {
    kDeep = 0,  ///< pillars reaching b_e (the paper's Eq. (6))
    kShallow,   ///< pillars reaching shallow_wall_depth_m
};
inline constexpr auto kWallTierNames =
    std::to_array<EnumName<WallTier>>({{WallTier::kDeep, "deep"}, {WallTier::kShallow, "shallow"}});
constexpr const char* WallTierName(WallTier t) {
    return NameOf(kWallTierNames, t);
}

/// How the edges are taken from the candidate lines.
enum class EdgeMethod : uint8_t {
    kNearest = 0,  ///< the paper's Eq. (7): the Hough cell of the nearest accepted line
    kRefined = 1,  ///< that line refined from its own pixels (refine.hpp): sub-cell, with σ
};
/// Also the words of the config key hatch.edge_method.
inline constexpr auto kEdgeMethodNames = std::to_array<EnumName<EdgeMethod>>(
    {{EdgeMethod::kNearest, "nearest"}, {EdgeMethod::kRefined, "refined"}});
constexpr const char* EdgeMethodName(EdgeMethod m) {
    return NameOf(kEdgeMethodNames, m);
}

/// Why an edge kept its Eq. (7) line under EdgeMethod::kRefined (refine.hpp).
enum class RefineStatus : uint8_t {
    kOk = 0,
    kTooFewPixels,  ///< the band holds fewer than min_steps walk steps with pixels
    kNoFace,        ///< no run of across-offsets is supported along enough of the segment
    kDegenerate,    ///< the fit is singular or leaves the Hough window's geometry
    kNotRun,        ///< EdgeMethod::kNearest: no refinement was asked for
};
inline constexpr auto kRefineStatusNames = std::to_array<EnumName<RefineStatus>>({
    {RefineStatus::kOk, "ok"},
    {RefineStatus::kTooFewPixels, "too_few_pixels"},
    {RefineStatus::kNoFace, "no_face"},
    {RefineStatus::kDegenerate, "degenerate"},
    {RefineStatus::kNotRun, "not_run"},
});
constexpr const char* RefineStatusName(RefineStatus s) {
    return NameOf(kRefineStatusNames, s);
}

/// Why a candidate line counts as a wall (§5.3 and its extension, docs/beyond-paper.md).
enum class Acceptance : uint8_t {
    kNone = 0,  ///< not accepted (too short, or a duplicate of a stronger line)
    kAbsolute,  ///< its segment reaches the minimum edge length of its family (§5.3)
    /// A shorter segment at the place and of the length that a confident track, or the known
    /// size with the opposite wall, expects (acceptance.hpp): a wall partly hidden by cargo.
    kExpected,
    /// A shorter segment where the cycle's other three walls expect it: topping out at their
    /// depth (the coaming is level), parallel to its opposite wall, over a fair part of the
    /// span between the walls across it (acceptance.hpp, CheckWallTops).
    kOtherWalls,
};
inline constexpr auto kAcceptanceNames = std::to_array<EnumName<Acceptance>>({
    {Acceptance::kNone, "none"},
    {Acceptance::kAbsolute, "absolute"},
    {Acceptance::kExpected, "expected"},
    {Acceptance::kOtherWalls, "other_walls"},
});
constexpr const char* AcceptanceName(Acceptance a) {
    return NameOf(kAcceptanceNames, a);
}

struct Line {
    double rho_m = 0.0;      ///< signed, Eq. (2)
    double theta_rad = 0.0;  ///< within the family's Hough window
};

/// One Hough peak checked along the image (§5.3).
struct LineCandidate {
    Family family = Family::kAlongX;
    WallTier tier = WallTier::kDeep;  ///< the images it was traced in
    Line line;
    uint32_t votes = 0;         ///< accumulator votes of the peak
    uint32_t segment_hits = 0;  ///< pixels on the longest segment
    double segment_length_m = 0.0;
    Eigen::Vector2d segment_start_m = Eigen::Vector2d::Zero();  ///< P-frame ends of the segment
    Eigen::Vector2d segment_end_m = Eigen::Vector2d::Zero();
    bool accepted = false;   ///< long enough with bounded gaps, and not a duplicate
    bool duplicate = false;  ///< runs along a stronger accepted line's segment
    Acceptance acceptance = Acceptance::kNone;  ///< why accepted (kNone when not)
    /// Refused although long enough: it tops out away from the cycle's other walls (a
    /// surround's face, a cargo ridge), so it is not the coaming.
    bool top_mismatch = false;
    /// Its top's depth, once measured (HatchPipeline::WallTopDepth): kept so that no step
    /// measures a line twice.
    std::optional<double> top_depth_m;
    bool top_measured = false;
};

struct Edge {
    bool valid = false;
    Line line;  ///< the line the corners are built from: refined, or Eq. (7)'s with kNearest
    uint32_t votes = 0;
    double length_m = 0.0;  ///< length of the supporting segment
};

/// How an edge's line was obtained and how well it is known. Kept beside Edge, not in
/// it, so code that builds Edges from its own lines is untouched.
struct EdgeFit {
    Line hough_line;       ///< the line Eq. (7) chose (equal to Edge::line unless refined)
    bool refined = false;  ///< Edge::line comes from the sub-cell fit (status == kOk)
    RefineStatus status = RefineStatus::kNotRun;
    /// Standard uncertainties of Edge::line (refine.hpp). With kNearest they are not estimated
    /// (0); when a refinement fails the Eq. (7) line is kept with σ_ρ = one cell and σ_θ = one
    /// θ step, the resolution of the Hough cell it came from.
    double sigma_rho_m = 0.0;
    double sigma_theta_rad = 0.0;
    uint32_t pixels = 0;         ///< pixels in the fit (refined), or on the segment (Eq. (7))
    double safe_offset_m = 0.0;  ///< how far corners_safe's line lies inside: margin + k·σ_ρ
    Acceptance acceptance = Acceptance::kNone;  ///< how the chosen line was accepted
    /// The wall's own line from its pixels, before the rectangle fit turned it to the shared
    /// orientation (equal to Edge::line when no rectangle fit ran).
    Line own_line;
    /// Where the wall's evidence is centred (on its own line), and σ across the line there: at
    /// that point its position and direction errors are uncorrelated (least squares).
    Eigen::Vector2d centroid_m = Eigen::Vector2d::Zero();
    double sigma_offset_m = 0.0;
    /// σ of the wall's own direction: the fit's, with the wall's straightness over its segment
    /// (PipelineConfig::wall_straightness_m / length) added; it weighs the wall in the
    /// rectangle fit.
    double sigma_own_theta_rad = 0.0;
    /// Depth of the wall's top (HatchPipeline::WallTopDepth), when the wall-top check ran.
    std::optional<double> top_depth_m;
};

struct Corner {
    Eigen::Vector2d p_m = Eigen::Vector2d::Zero();
    Side a = Side::kXMin;  ///< the two edges that meet: its identity (docs/frames.md "Corners")
    Side b = Side::kYMin;
};

enum class NotFound : uint8_t {
    kNone = 0,
    kNoPoints,         ///< nothing inside the geofence
    kMissingEdge,      ///< no accepted line on one side of the origin
    kSizeOutOfBounds,  ///< the edges found make a hatch larger or smaller than the bounds
    kDegenerate,       ///< edges do not intersect into a proper quadrilateral
};

struct PipelineCounters {
    uint64_t points_offered = 0;
    uint64_t points_outside = 0;    ///< outside the geofence (or NaN)
    uint64_t voxels_set = 0;        ///< cells of G that went 0 → 1
    uint64_t pixels_x = 0;          ///< pixels set in PM^x
    uint64_t pixels_y = 0;          ///< pixels set in PM^y
    uint64_t pixels_shallow_x = 0;  ///< pixels of the shallow PM^x (WallTier::kShallow)
    uint64_t pixels_shallow_y = 0;
    uint64_t pillars_touched = 0;
    uint64_t candidates_x = 0, candidates_y = 0;  ///< peaks checked per family
    uint64_t accepted_x = 0, accepted_y = 0;
    uint64_t edges_refined = 0;  ///< edges whose line is the sub-cell fit
    /// Edges that kept their Eq. (7) line under kRefined, by RefineStatus.
    uint64_t refine_too_few_pixels = 0, refine_no_face = 0, refine_degenerate = 0;
    uint64_t safe_degenerate = 0;    ///< found cycles whose safe outline vanished (margin too big)
    uint64_t accepted_expected = 0;  ///< edges accepted from a segment shorter than the minimum
};

struct CycleResult {
    bool found = false;
    NotFound reason_code = NotFound::kNone;
    std::string reason;                ///< human-readable, names the side when one is missing
    std::array<Edge, 4> edges;         ///< indexed by Side
    std::array<EdgeFit, 4> edge_fits;  ///< indexed by Side, for the valid edges
    std::array<Corner, 4> corners;     ///< c0..c3 (docs/frames.md "Corners"): the estimate
    EdgeMethod edge_method = EdgeMethod::kNearest;
    /// The images the edges were traced in: kShallow when the deep pair gave no hatch and the
    /// shallow pair did (FinishWithTrack).
    WallTier wall_tier = WallTier::kDeep;
    /// The estimate's edges each moved inward by safety_margin_m + margin_sigma_factor·σ_ρ and
    /// intersected; corners_safe[i] joins the same two edges as corners[i]. Valid when found and
    /// the shrunk outline is still a proper quadrilateral.
    bool safe_valid = false;
    std::array<Corner, 4> corners_safe;
    double safety_margin_m = 0.0;
    double margin_sigma_factor = 0.0;
    Eigen::Vector2d size_m = Eigen::Vector2d::Zero();  ///< [along x, along y]
    /// The rectangle fit (rectangle.hpp): the four walls share one orientation, each weighted by
    /// how well its own pixels fix it. Set when it ran (kRefined with rectangle_fit).
    bool rectangle_fitted = false;
    double yaw_rad = 0.0;  ///< the shared orientation: x walls' θ; y walls' θ is yaw + π/2
    double sigma_yaw_rad = 0.0;
    /// Standard uncertainty of each corner (√ trace of its covariance), in corners' order; 0
    /// when not estimated (kNearest).
    std::array<double, 4> corner_sigma_m{};
    PipelineCounters counters;
    std::vector<LineCandidate> candidates;  ///< every peak checked, for debug images
    /// What the acceptance steps did (acceptance.hpp), for the reason when not found.
    std::string acceptance_note;
};

/// The depth the chosen walls top out at: the median of their measured tops
/// (EdgeFit::top_depth_m; the mean of the middle two of an even count), when any was measured.
std::optional<double> MedianWallTop(const CycleResult& r);

}  // namespace hatch
