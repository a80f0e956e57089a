// What the page draws of one scan, from the pipeline's images after the scan and the cycle's
// estimate: pure (core types in, JSON out), called once per cycle before the next scan resets the
// pipeline.
//
// Every raster is a small grey PNG (base64), rows top first, x to the right and y downwards: the
// hatch as seen from above, P's z pointing into the screen (docs/frames.md "Frames").
//   top       the occupancy grid G seen from above: each pixel the shallowest occupied cell of
//             the k × k pillars it covers (0 empty; 1 the geofence's top, 255 its bottom)
//   side_x    G seen along y: occupied cells over x (columns) and depth (rows, shallow on top),
//             as a count scaled to 1..255; side_y the same seen along x
//   pmx, pmy  PM^x and PM^y, one bit a pixel, at the grid's own resolution unless too large
// Lines are those of §5.3 (every candidate checked, with why it was or was not accepted), the
// chosen edge of each side, the scan's own outline, the answer for the PLC and the track.
#pragma once

#include "hatch/estimator.hpp"
#include "hatch/pipeline.hpp"
#include "hatch/tracker.hpp"

#include <nlohmann/json.hpp>

#include <cstddef>
#include <cstdint>

namespace hatch::daemon::web {

/// The `http.view` part of the config: how much detail a live update may carry.
struct ScanViewConfig {
    std::size_t max_top_pixels = 40000;     ///< the top raster is decimated to at most this
    std::size_t max_side_pixels = 16000;    ///< each side view likewise
    std::size_t max_image_pixels = 500000;  ///< PM^x / PM^y, OR-decimated beyond this
    /// The whole view, serialised, stays under this: the rasters are decimated further until it
    /// does (the page's update budget).
    std::size_t max_bytes = 100 * 1024;

    void Validate() const;  ///< throws std::invalid_argument naming the field
};

/// What the cycle adds to the pipeline's images. Pointers may be null (no answer, no track).
struct ScanViewInput {
    const HatchPipeline* pipeline = nullptr;
    const CycleResult* measurement = nullptr;
    const HatchResult* result = nullptr;
    const TrackedHatch* tracked = nullptr;
    uint64_t seq = 0;
    double scan_end_unix_s = 0.0;
};

/// The view as JSON ({"type": "view", "seq", "frame", "geofence", "top", "side_x", "side_y",
/// "pmx", "pmy", "candidates", "chosen", "measured", "answer", "track", "depth_band"}).
/// Without a pipeline or a measurement: {"type": "view", "seq", "empty": true}.
nlohmann::json MakeScanView(const ScanViewInput& input, const ScanViewConfig& config = {});

}  // namespace hatch::daemon::web
