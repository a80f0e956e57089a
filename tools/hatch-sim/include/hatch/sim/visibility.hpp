// Which parts of the hatch's walls a scan could see, for truth.json (`walls_visible`,
// `walls_visible_fraction`): the evaluation counts a cycle as "four walls in view" only when the
// scene let the sensor see all four, so a wall under 'OL' cargo, or beyond the sweep, is not held
// against the estimator.
#pragma once

#include <array>

#include "hatch/sim/scene.hpp"
#include "hatch/sim/truth.hpp"
#include "hatch/sim/world.hpp"
#include "hatch/transform.hpp"

namespace hatch::sim {

struct VisibilityConfig {
    double sample_spacing_m = 0.05;  ///< along each top edge (the pipeline's default cell)
    double angle_step_deg = 0.1;     ///< scan-axis angles tried over the sweep
    /// A sight line counts as clear when it ends this close to the top face or beyond it.
    double sight_tolerance_m = 0.05;
    /// Beams (of the M8's 8) that must pass over a point for it to be in the sweep. One: how
    /// many scanlines a wall needs depends on its distance and on how much of its face the cargo
    /// leaves (WallVisibility::face_m), which is the estimator's business, not the truth's.
    int min_beams = 1;
};

/// Per side (x_min, x_max, y_min, y_max) for the hatch at `pose`: a point of the top edge is
/// visible when the cargo just inside it lies deeper than h_e, the sweep carries at least
/// `min_beams` beams over the middle of the coaming's top face there (within the range limits),
/// and a ray from the sensor to it meets nothing before it. Also the height of the wall's inner
/// face left above the cargo (the pillar the paper's method needs). Moves `world` to `pose` and
/// hides the grab (it hangs in view only around a scan's start).
std::array<WallVisibility, 4> ComputeWallVisibility(const Scene& scene,
                                                    const PtMount& mount,
                                                    const HatchPose& pose,
                                                    World& world,
                                                    const VisibilityConfig& config = {});

}  // namespace hatch::sim
