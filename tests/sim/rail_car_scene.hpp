// Shared test scene: an open rail car (14 × 2.9 m opening, top edge 7 m below the PT, ground at
// 10.5 m, yawed 2°) with one pile, swept −55° → 55° in 2 s so that a test runs in well under a
// second yet sees every surface, both end walls included.
#pragma once

#include "hatch/sim/scene.hpp"

namespace hatch::sim {

inline Scene RailCarScene() {
    Scene s;
    s.name = "railcar";
    s.hatch.length_m = 14.0;
    s.hatch.width_m = 2.9;
    s.hatch.centre_xy_m = {1.0, 0.3};
    s.hatch.yaw_deg = 2.0;
    s.hatch.depth_m = 7.0;
    s.hatch.wall_thickness_m = 0.08;
    s.hatch.wall_depth_m = 3.5;
    s.hatch.floor_depth_m = 9.4;
    s.surround.depth_m = 10.5;
    s.cargo.level_depth_m = 8.5;
    s.cargo.cell_m = 0.05;
    s.cargo.piles = {{{2.0, 0.0}, 7.4, 33.0}};
    s.sensor.range_noise_m = 0.0;
    s.pt.sweep_from_deg = -55.0;
    s.pt.sweep_to_deg = 55.0;
    s.pt.speed_deg_s = 55.0;
    s.pt.return_speed_deg_s = 110.0;
    s.cycles.count = 1;
    s.cycles.period_s = 4.0;
    s.cycles.lead_in_s = 0.1;
    s.cycles.lead_out_s = 0.1;
    return s;
}

}  // namespace hatch::sim
