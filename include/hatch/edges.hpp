// Hatch edge extraction at scan end (paper §5.3): trace each Hough peak along its image, keep
// lines with a long enough segment, take the nearest on each side of the origin (Eq. (7)), and
// intersect them into corners ordered per docs/frames.md "Corners".
#pragma once

#include "hatch/bit_image.hpp"
#include "hatch/result.hpp"

#include <optional>
#include <span>

namespace hatch {

/// Where the image sits in P: pixel (m, n) has its centre at origin + (m + ½, n + ½)·c.
struct ImageFrame {
    double origin_x_m = 0.0;
    double origin_y_m = 0.0;
    double cell_m = 0.05;
};

struct SegmentCheck {
    double min_length_m = 5.0;  ///< minimum edge length for this family
    double max_gap_m = 0.5;     ///< longest run of missing pixels a segment may bridge
};

/// Walks the line along the image and returns the longest segment of pixels on it (within the
/// 2-pixel band whose centres bracket the line) whose gaps are bounded. `across_major` holds the
/// image with the walk axis contiguous: pixel (across, walk) = across_major.Test(across, walk).
/// For Family::kAlongX (walk m, across n) that is the transposed PM^x; for kAlongY (walk n,
/// across m) PM^y as it is. Works a word (64 pixels) at a time along each row.
LineCandidate TraceLine(const BitImage& across_major,
                        const ImageFrame& frame,
                        Family family,
                        const Line& line,
                        const SegmentCheck& check);

/// Among the accepted candidates of one family, a weaker line whose segment lies within
/// `tolerance_m` of a stronger accepted line along its whole length supports the same pixels:
/// a short wall collects votes over many θ bins (θ is only known to about c / length). It is
/// marked a duplicate and no longer accepted, so Eq. (7) picks between distinct lines only.
void SuppressDuplicates(std::span<LineCandidate> candidates, double tolerance_m);

/// Eq. (7): among accepted candidates of one family, the largest ρ < 0 and the smallest ρ > 0.
/// Returns the candidate indices (into `candidates`) for the negative and the positive side.
struct NearestPair {
    std::optional<std::size_t> negative;
    std::optional<std::size_t> positive;
};
NearestPair SelectNearest(std::span<const LineCandidate> candidates, Family family);

/// Intersection of two lines in (ρ, θ) form; nullopt when they are (nearly) parallel.
std::optional<Eigen::Vector2d> Intersect(const Line& a, const Line& b);

/// Corners from the four edges, ordered per docs/frames.md "Corners": c0 nearest the P origin,
/// then increasing atan2 about the hatch centre. nullopt when two edges do not meet.
std::optional<std::array<Corner, 4>> CornersFromEdges(const std::array<Edge, 4>& edges);

/// The outline's size along x and y: the mean length of its two sides along each axis (x_min to
/// x_max, y_min to y_max), by the corners' edge pairs. Not the box around the corners, which a
/// hatch turned by ψ overfills by length · sin ψ across (0.9 m on a 17 m rail car at 3°).
Eigen::Vector2d OutlineSize(const std::array<Corner, 4>& corners);

/// The outline with every edge (indexed by Side) moved `inward_m[side]` towards the hatch's
/// interior (x_min, y_min to larger ρ; x_max, y_max to smaller), its corners listed in the order
/// of `order` (the same edge pair at each index). nullopt when the shrunk outline vanishes.
std::optional<std::array<Corner, 4>> ShrunkOutline(const std::array<Line, 4>& lines,
                                                   const std::array<double, 4>& inward_m,
                                                   const std::array<Corner, 4>& order);

}  // namespace hatch
