// The exactly full hatch (the paper's §7.2 'OL' and the case it leaves open in §8):
// when cargo heaps against or over a wall, that wall's pillars no longer reach b_e, its line is
// cut short (a rejected candidate) or gone, and the nearest-line rule (Eq. (7)) may take a line
// on the cargo instead. With the hatch size known (from earlier cycles or config), the walls that
// are visible fix the hatch: among the cycle's candidate lines, accepted or not, find the pairs
// of opposite walls the known size apart, prefer lines that look like steel (a coaming plate is a
// straight, continuous, thin line in PM^x / PM^y; heaped ore a ragged, thick band), and place a
// wall that was not seen from its opposite wall and the size, flagged as not observed.
#pragma once

#include "hatch/bit_image.hpp"
#include "hatch/edges.hpp"
#include "hatch/enum_table.hpp"
#include "hatch/result.hpp"
#include "hatch/tracker.hpp"

#include <Eigen/Core>

#include <array>
#include <optional>
#include <string>

namespace hatch {

struct FullHatchConfig {
    /// The hatch size [along x, along y] (m) from the ship's or rail car's drawings; optional:
    /// without it, only a size from the track can be used.
    std::optional<Eigen::Vector2d> known_size_m;
    double size_tolerance_m = 0.15;        ///< two walls match the size within this
    double parallel_tolerance_rad = 0.01;  ///< and are parallel within this
    double min_segment_m = 1.0;            ///< shortest partly covered wall considered
    double reference_length_m = 5.0;       ///< a wall this long gets the full length weight
    double min_fill = 0.6;                 ///< steel: pixels on the segment / its length in cells
    double band_half_width_m = 0.5;        ///< window across a line for its band thickness
    double steel_max_band_m = 0.2;         ///< steel: the band across the line is this thin
    double inferred_penalty = 0.25;        ///< score cost of a wall placed from the size alone

    /// Throws std::invalid_argument naming the first impossible field.
    void Validate() const;
};

/// The size to fit with, and where it came from (for the notes).
struct KnownSize {
    Eigen::Vector2d size_m = Eigen::Vector2d::Zero();
    std::array<std::string, 2> source;  ///< per axis: "the track (size 15.30 m, 3 cycles old)"
};
KnownSize KnownSizeFromTrack(const SizePrior& prior);
KnownSize KnownSizeFromConfig(const Eigen::Vector2d& size_m);

/// PM^x and PM^y as the pipeline holds them (image_x(), image_y(), image_frame()), for the band
/// thickness across a line. Optional: without them the thickness comes from the other candidate
/// lines running beside a line (a thick band yields many).
struct FullHatchImages {
    const BitImage* image_x = nullptr;  ///< PM^x: pixel (m, n) = Test(m, n)
    const BitImage* image_y = nullptr;  ///< PM^y
    ImageFrame frame;
};

enum class WallSource : uint8_t {
    kNone = 0,  ///< no wall for this side: the fit failed on this axis
    kAccepted,  ///< an accepted line of the cycle
    kPartial,   ///< a line the pipeline rejected as too short (covered in part), matching the size
    kInferred,  ///< not seen: placed from the opposite wall and the known size
};
inline constexpr auto kWallSourceNames = std::to_array<EnumName<WallSource>>({
    {WallSource::kNone, "none"},
    {WallSource::kAccepted, "accepted"},
    {WallSource::kPartial, "partial"},
    {WallSource::kInferred, "inferred"},
});
constexpr const char* WallSourceName(WallSource s) {
    return NameOf(kWallSourceNames, s);
}

/// How a candidate line looks along its length (surface shape of the wall, §8).
struct LineShape {
    double fill = 0.0;    ///< pixels on the segment / its length in cells, in [0, 1]
    double band_m = 0.0;  ///< thickness of the occupied band across the line
    bool steel = false;   ///< fill ≥ min_fill and band ≤ steel_max_band_m
};

struct FullHatchWall {
    Side side = Side::kXMin;
    WallSource source = WallSource::kNone;
    bool observed = false;  ///< kAccepted or kPartial: seen in this cycle
    int candidate = -1;     ///< index into CycleResult::candidates when observed
    Line line;
    double length_m = 0.0;
    LineShape shape;
    std::string note;
};

struct FullHatchFit {
    bool found = false;
    std::string reason;                  ///< when not found: which axis and why
    std::array<FullHatchWall, 4> walls;  ///< indexed by Side
    std::array<Corner, 4> corners;       ///< c0..c3 (docs/frames.md "Corners") when found
    Eigen::Vector2d size_m = Eigen::Vector2d::Zero();
    uint32_t walls_observed = 0;
    bool differs_from_cycle = false;  ///< a wall other than the cycle's own edge (or none there)
    int candidates_rejected_as_cargo = 0;  ///< lines the shape test called ragged or thick
};

/// Shape of one candidate line: from the images when given, else from its neighbours.
LineShape MeasureLineShape(const CycleResult& cycle,
                           std::size_t candidate,
                           const FullHatchConfig& config,
                           const FullHatchImages* images);

/// Fits the four walls of the cycle's candidates to the known size (see the file comment).
/// Pure; never throws on bad input (an axis without a fitting wall is reported in `reason`).
FullHatchFit FitFullHatch(const CycleResult& cycle,
                          const KnownSize& size,
                          const FullHatchConfig& config,
                          const FullHatchImages* images = nullptr);

/// The walls of a fit that were seen, for the tracker (inferred walls are left out: the tracker
/// carries them itself, from its own size).
EdgeObservations ObservationsFromFit(const FullHatchFit& fit, const CycleResult& cycle);

}  // namespace hatch
