// The hatch pipeline of one cycle (paper §5, Figure 4): every P-frame point is folded into the
// occupancy bits G, B^x, B^y as it arrives; where a blurred pillar's run first reaches b_e / c the
// pixel of PM^x / PM^y is set and its Hough votes are cast at once. Finish() only has to find
// peaks, check them along the images, and pick the edges (§5.3).
#pragma once

#include "hatch/bit_grid.hpp"
#include "hatch/bit_image.hpp"
#include "hatch/edges.hpp"
#include "hatch/geofence.hpp"
#include "hatch/hough.hpp"
#include "hatch/refine.hpp"
#include "hatch/result.hpp"

#include <Eigen/Core>

#include <array>
#include <cstddef>
#include <optional>
#include <span>
#include <vector>

namespace hatch {

/// "Tracking across cycles": the track narrows the next scan's Hough window.
/// With a confident track, Finish() looks for each wall only in a box of (θ, ρ) around the wall
/// the track predicts; when that does not give a hatch of the track's size, the full search runs
/// in the same cycle (track_window.hpp).
struct TrackWindowConfig {
    bool enabled = true;            ///< hatch.track_window: false = always the full search
    double min_confidence = 0.5;    ///< TrackedHatch::confidence needed to narrow the search
    double sigma_factor = 4.0;      ///< half-widths: this many σ of the predicted wall ...
    int floor_rho_cells = 6;        ///< ... but at least this many cells in ρ ...
    double floor_theta_rad = 0.01;  ///< ... and this in θ (c / a 5 m wall, the θ resolution)
    /// The narrowed result is kept only when its size agrees with the track's within this.
    double size_tolerance_m = 0.15;

    /// Throws std::invalid_argument naming the first impossible field.
    void Validate() const;
};

/// One wall's box in Eq. (2)'s (θ, ρ), P frame, inclusive. An empty box (lo > hi) finds nothing.
struct LineWindow {
    double theta_lo_rad = 0.0, theta_hi_rad = 0.0;
    double rho_lo_m = 0.0, rho_hi_m = 0.0;
};

/// The boxes of the four walls, indexed by Side: x_min / x_max are searched in PM^y's
/// accumulator, y_min / y_max in PM^x's.
struct HoughWindow {
    std::array<LineWindow, 4> sides;
};

/// Parameters of the pipeline, with the paper's values where it gives them (§5.4, §5.3, §6.2).
struct PipelineConfig {
    Geofence geofence;          ///< Eq. (1); default 40 × 30 × 16 m
    double cell_size_m = 0.05;  ///< c
    int blur_cells = 1;         ///< b_b: ±cells of blur along m (B^x) and n (B^y)
    int gap_cells = 3;          ///< b_v: empty cells a pillar run may bridge (≤ 63)
    double wall_depth_m = 0.5;  ///< b_e: minimum vertical extent of a wall pillar
    /// The shallow pair's b_e (WallTier::kShallow); 0, or not a whole cell below wall_depth_m:
    /// no shallow pair.
    /// Searched only when the deep pair gives no hatch: a face this high above the cargo is
    /// still a wall, though the paper's b_e misses it. Six cells: a heap's flank at its angle of
    /// repose, blurred and bridged, gives runs of four or five (docs/beyond-paper.md).
    double shallow_wall_depth_m = 0.3;
    double hough_half_range_deg = 5.0;  ///< δ, in (0, 45)
    double theta_step_rad = 0.002;      ///< Hough θ resolution
    double min_edge_length_x_m = 5.0;   ///< minimum segment of a y_min / y_max edge (runs along x)
    double min_edge_length_y_m = 5.0;   ///< minimum segment of an x_min / x_max edge (runs along y)
    double max_edge_gap_m = 0.5;        ///< longest gap a segment may bridge along its line
    double max_length_x_m = 40.0;       ///< upper bound of the hatch size along x (Assumption 5)
    double max_width_y_m = 30.0;        ///< upper bound along y
    /// Lower bounds of the size: a smaller outline is a line on the cargo or a stiffener, not
    /// the opening (set them a little below the smallest carrier the crane serves).
    double min_length_x_m = 1.0;
    double min_width_y_m = 1.0;
    double hough_min_fill = 0.3;  ///< candidate votes = fill · min length / c
    int nms_theta_bins = 3;       ///< non-maximum suppression half-window in θ bins
    int nms_rho_cells = 1;        ///< and in ρ cells
    int max_candidates = 64;      ///< peaks checked per family at scan end
    /// Drop accepted lines that run within (nms_rho_cells + 1) cells of a stronger one along
    /// their whole segment (see SuppressDuplicates). false = the paper's plain nearest rule.
    bool suppress_duplicate_lines = true;
    /// KNearest is the paper's Eq. (7) line as the edge (bit for bit the old result);
    /// kRefined fits each chosen edge's pixels to a sub-cell line with σ (refine.hpp).
    EdgeMethod edge_method = EdgeMethod::kRefined;
    int refine_band_cells = 3;  ///< refinement band: ± cells around the chosen line, [1, 16]
    /// kRefined: the four walls share one orientation (rectangle.hpp), each weighted by how well
    /// its own pixels and length fix it; false keeps each wall's own θ.
    bool rectangle_fit = true;
    /// How far a wall may depart from a straight line over its segment (plate, weld, grid): its
    /// direction is known no better than this / the segment length, in [0, 1] m.
    double wall_straightness_m = 0.01;
    /// corners_safe: every edge moved inward by safety_margin_m + margin_sigma_factor · σ_ρ.
    /// The margin the paper got implicitly from the nearest rule (§7.3), stated, in [0, 5] m.
    double safety_margin_m = 0.10;
    double margin_sigma_factor = 2.0;                         ///< k, in [0, 10]
    std::size_t memory_budget_bytes = std::size_t{64} << 20;  ///< grids + images + accumulators
    /// The exactly full hatch (full_hatch.hpp): the hatch size from the drawings, for
    /// the known-size fit before a track has measured one (0 × 0: not known), ...
    double known_length_x_m = 0.0;
    double known_width_y_m = 0.0;
    /// ... and, for evaluation, the fit run beside every cycle, not only when it is needed.
    bool full_hatch_every_cycle = false;
    TrackWindowConfig track_window{};  ///< the next scan's search narrowed by the track

    /// Throws std::invalid_argument naming the first impossible field.
    void Validate() const;
};

class HatchPipeline {
  public:
    /// Validates the config and allocates every structure once (nothing is allocated per point).
    explicit HatchPipeline(const PipelineConfig& config);

    /// Starts a new cycle. Clears only the pillars the last cycle touched (or everything when
    /// most of the grid was touched, which is then cheaper).
    void Reset();

    /// Folds P-frame points in (Eq. (4) → §5.1 bits → §5.2 runs → §5.3 votes). Points outside
    /// the geofence, or NaN, are counted and skipped.
    void AddPoints(std::span<const Eigen::Vector3f> points_P);
    void AddPoint(const Eigen::Vector3f& p_P) { AddPoints({&p_P, 1}); }

    /// Scan end: lines → edges (Eq. (7), then refined, then one rectangle) → corners and safe
    /// corners. The grids, images and accumulators stay readable until the next Reset(). Uses
    /// the refiner's buffer: not for concurrent calls on one pipeline (the pipeline is
    /// single-threaded: it runs on the daemon's one loop thread).
    CycleResult Finish() const { return Finish(nullptr); }
    /// The same, with the line search restricted to `window` (nullptr: the whole accumulator).
    /// Only peaks inside a wall's box are checked, so lines elsewhere (cargo, the grab, the
    /// deck) can be neither chosen nor counted as candidates.
    CycleResult Finish(const HoughWindow* window) const {
        return EdgesFromLines(FindLines(window));
    }

    /// Finish() in its two halves, so that the estimator (estimator.hpp) can accept short walls
    /// where they are expected in between. §5.3: the Hough peaks (inside `window` when given)
    /// traced along their image; accepted when the segment reaches the minimum edge length;
    /// weaker lines along a stronger one marked duplicates. Empty without points.
    /// `tier` picks the pair of images (WallTier); candidates carry it.
    std::vector<LineCandidate> FindLines(const HoughWindow* window,
                                         WallTier tier = WallTier::kDeep) const;
    /// Eq. (7) among the accepted candidates, each chosen edge refined (in the images of its
    /// candidate's tier), the rectangle fit, corners, size bounds and the safe outline.
    /// `explain` false: a side without an edge gets its reason_code but no reason text, for a
    /// caller that drops a result not found (formatting it is the slow part of such a result).
    CycleResult EdgesFromLines(std::vector<LineCandidate> candidates, bool explain = true) const;
    /// Whether the shallow pair is rasterised (shallow_wall_depth_m > 0).
    bool has_shallow_tier() const { return tiers_[1].threshold_cells > 0; }

    /// How deep a candidate wall's top lies (m below the PT): over the steps of its segment with
    /// a pixel on the line, the shallowest occupied cell in G of that pixel's pillar and of the
    /// two beyond it, away from the PT (the wall's top face: a face crossed by one or two
    /// firings per scanline does not hold its own top), the median. A hatch's coaming (a rail
    /// car's top chord) is level, so its four walls top out at one depth; a surround's face or
    /// a cargo ridge does not. nullopt without a pixel.
    std::optional<double> WallTopDepth(const LineCandidate& c) const;
    /// The same, measured once per candidate (kept in it).
    std::optional<double> MeasuredTop(LineCandidate& c) const;

    const PipelineConfig& config() const { return config_; }
    const PillarBitGrid& occupancy() const { return g_; }
    /// B^x pillars are stored n-major: pillar (m, n) is blurred_x().Pillar(PillarIndex(n, m)).
    const PillarBitGrid& blurred_x() const { return bx_; }
    const uint64_t* BlurredXPillar(uint32_t m, uint32_t n) const {
        return bx_.Pillar(bx_.PillarIndex(n, m));
    }
    const PillarBitGrid& blurred_y() const { return by_; }
    /// PM^x: candidates for y edges (of `tier`)
    const BitImage& image_x(WallTier tier = WallTier::kDeep) const { return Tier(tier).pmx; }
    /// PM^y: candidates for x edges
    const BitImage& image_y(WallTier tier = WallTier::kDeep) const { return Tier(tier).pmy; }
    const HoughAccumulator& hough_x(WallTier tier = WallTier::kDeep) const {
        return Tier(tier).hough_x;
    }
    const HoughAccumulator& hough_y(WallTier tier = WallTier::kDeep) const {
        return Tier(tier).hough_y;
    }
    ImageFrame image_frame() const;
    const PipelineCounters& counters() const { return counters_; }
    uint32_t run_threshold_cells() const { return tiers_[0].threshold_cells; }
    std::size_t memory_bytes() const;

    /// Bytes the structures for this config would take (used by the budget check).
    static std::size_t MemoryFor(const PipelineConfig& config);

  private:
    /// One pair of images with their accumulators, rasterised at one threshold (Eq. (6)).
    struct TierImages {
        BitImage pmx, pmy;
        BitImage pmx_rows;  // PM^x transposed (n-major) for tracing lines along x
        HoughAccumulator hough_x, hough_y;
        uint32_t threshold_cells = 0;  // b_e / c; 0: the pair is not kept
    };
    const TierImages& Tier(WallTier t) const { return tiers_[static_cast<std::size_t>(t)]; }

    // The steps of EdgesFromLines.
    bool SelectEdges(CycleResult& r, std::array<std::size_t, 4>& chosen, bool explain) const;
    void RefineEdges(CycleResult& r, const std::array<std::size_t, 4>& chosen) const;
    void FitRectangleToEdges(CycleResult& r) const;
    bool OutlineFromEdges(CycleResult& r) const;
    void SafeOutline(CycleResult& r) const;

    void OnNewVoxel(uint32_t m, uint32_t n, uint32_t q, std::size_t pillar);
    void Rasterise(PillarBitGrid& grid,
                   std::size_t grid_pillar,
                   Family family,
                   uint32_t m,
                   uint32_t n,
                   uint32_t q);
    void SetPixel(TierImages& tier, Family family, uint32_t m, uint32_t n, uint64_t& counter);

    PipelineConfig config_;
    uint32_t nx_ = 0, ny_ = 0, nz_ = 0;
    float lo_x_ = 0, lo_y_ = 0, lo_z_ = 0, inv_c_ = 0;
    float ext_x_ = 0, ext_y_ = 0, ext_z_ = 0;  // geofence extent in cells (float)
    uint32_t blur_ = 0, gap_ = 0;

    PillarBitGrid g_, bx_, by_;
    std::array<TierImages, 2> tiers_;  // by WallTier
    BitImage touched_;                 // pillars of G touched this cycle
    std::vector<uint32_t> touched_list_;
    PipelineCounters counters_;
    mutable EdgeRefiner refiner_;  // its buffer is reused by every Finish()
};

}  // namespace hatch
