// Sub-cell refinement of a chosen hatch edge from its own evidence (beyond the paper).
//
// Eq. (7) (§5.3) returns a Hough cell: ρ on the pixel-centre grid, θ on a 0.002 rad grid, and the
// nearest of several candidate lines, so each size comes out short by up to a cell or more
// (§7.3, §6.5: "choosing the closest lines ... prioritizes safety over accuracy"). Here the
// pixels of the image the edge came from, within ± a few cells of the chosen line and along its
// supporting segment, are fitted by least squares to a line with a sub-cell ρ and θ and their
// standard uncertainties. The safety the paper bought through the selection bias is applied
// afterwards, explicitly (PipelineConfig::safety_margin_m).
#pragma once

#include "hatch/bit_grid.hpp"
#include "hatch/bit_image.hpp"
#include "hatch/edges.hpp"
#include "hatch/result.hpp"

#include <Eigen/Core>

#include <array>
#include <cstdint>
#include <vector>

namespace hatch {

/// The widest refinement band, ± cells (2·16 + 1 offsets fit one 64-bit step mask).
inline constexpr int kRefineMaxBand = 16;

struct RefineConfig {
    int band_half_width_cells = 3;  ///< pixels within ± this many cells of the chosen line
    /// A face (a run of across-offsets in the band) must have pixels on at least this fraction
    /// of the segment's walk steps with any pixel, so a short stiffener or a cargo blob inside
    /// the band is not taken for the wall.
    double min_face_fraction = 0.4;
    /// Second pass: pixels farther than max(outlier_sigma · s, 1 cell) from the first fit are
    /// dropped (s: the first fit's residual standard deviation).
    double outlier_sigma = 3.0;
    int min_steps = 8;  ///< fewer walk steps with pixels than this: no refinement

    /// Throws std::invalid_argument naming the field (band 1..16, fraction (0, 1], σ > 0,
    /// min_steps ≥ 3).
    void Validate() const;
};

struct RefinedLine {
    RefineStatus status = RefineStatus::kTooFewPixels;
    Line line;                     ///< the fitted line (Eq. (2) form, same θ window as the input)
    double sigma_rho_m = 0.0;      ///< standard uncertainty of ρ
    double sigma_theta_rad = 0.0;  ///< standard uncertainty of θ
    uint32_t pixels = 0;           ///< pixels in the final fit
    uint32_t steps = 0;            ///< walk steps that contributed at least one pixel
    int face_offset_lo = 0;        ///< the face chosen, as across-offsets from the input line
    int face_offset_hi = 0;
    uint32_t faces = 0;  ///< faces supported in the band (2+ = plate faces, stiffener, ...)
    /// The fitted line at the pixels' centroid, and σ across the line there: at the centroid
    /// the position and the direction of a least-squares line are uncorrelated, which is what
    /// the rectangle fit and the tracker need.
    Eigen::Vector2d centroid_m = Eigen::Vector2d::Zero();
    double sigma_offset_m = 0.0;
    double length_m = 0.0;  ///< extent of the fitted pixels along the walk axis
};

/// Refines one chosen edge. Holds its working buffer, sized once at construction for the
/// longest walk of the image (no allocation per call once constructed).
class EdgeRefiner {
  public:
    /// `max_steps`: the longest walk any call will see (max of the image's two dimensions).
    EdgeRefiner(const RefineConfig& config, uint32_t max_steps);
    EdgeRefiner() : EdgeRefiner(RefineConfig{}, 0) {}

    /// `across_major` is the image as TraceLine takes it (pixel (across, walk)); `chosen` the
    /// candidate Eq. (7) picked (its line and its segment's ends); `inward` +1 when the hatch
    /// interior (the P origin, Assumption 2) lies towards larger ρ, −1 otherwise. Of several
    /// faces in the band the one nearest the interior is kept: the edge is the inner top edge of
    /// the coaming, the opening the crane must clear (docs/frames.md "Edges"). Never throws; reads
    /// the image.
    /// `occupancy` (optional: G, unblurred, with the image's pixel grid) weights each pixel by
    /// the occupied cells of its pillar: a binary pixel only says a face touched that cell, the
    /// count says how much of it did, which is what places a wall parallel to the grid inside
    /// the cell. Without it (or when its size does not match) every pixel weighs one.
    RefinedLine Refine(const BitImage& across_major,
                       const ImageFrame& frame,
                       Family family,
                       const LineCandidate& chosen,
                       int inward,
                       const PillarBitGrid* occupancy = nullptr);

    const RefineConfig& config() const { return config_; }

  private:
    // The steps of Refine (each a stage of the sub-cell fit, docs/beyond-paper.md).
    struct Walk;
    struct FaceBand;
    struct LsqFit;
    bool PrepareWalk(const BitImage& across_major,
                     const ImageFrame& frame,
                     Family family,
                     const LineCandidate& chosen,
                     Walk& walk,
                     RefinedLine& out);
    uint32_t ReadBand(const BitImage& across_major,
                      const Walk& walk,
                      std::array<uint32_t, 2 * kRefineMaxBand + 1>& profile);
    static bool ChooseFace(const std::array<uint32_t, 2 * kRefineMaxBand + 1>& profile,
                           uint32_t steps_with_pixels,
                           int band,
                           double min_face_fraction,
                           int inward,
                           FaceBand& face,
                           RefinedLine& out);
    void CollectFacePixels(const Walk& walk,
                           const FaceBand& face,
                           const PillarBitGrid* occupancy,
                           LsqFit& fit);
    bool FitWithoutOutliers(const Walk& walk, const LsqFit& first, RefinedLine& out);

    struct Pixel {
        double walk_m;    // walk coordinate of the pixel centre in P
        double across_m;  // across distance of the pixel centre from the chosen line
        double weight;
        uint32_t step;
    };
    struct StepBand {   // one walk step's band, from pass 1 for pass 2
        double walk_m;  // walk coordinate of the step's pixel centres in P
        double af;      // the chosen line's across position, in pixel units
        int64_t kc;     // the pixel nearest the line
        uint64_t mask;  // bit o + band: pixel kc + o is set
        bool valid;     // af is finite and near the image
    };
    RefineConfig config_;
    std::vector<Pixel> pixels_;
    std::vector<StepBand> steps_;
};

/// The line moved parallel to itself by `distance_m` towards the side `inward` (+1: larger ρ).
Line OffsetLine(const Line& line, double distance_m, int inward);

}  // namespace hatch
