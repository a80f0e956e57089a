# A full ship hold with cargo heaped over 40 % of its 23.75 m y_min coaming ('OL' on part of a
# long wall): two cones centred on that wall's top edge, 1.7 m above it, each
# bury ±2.4 m of it, and their flanks still meet above the coaming between them, so the wall is
# hidden from x ≈ −9.9 to −0.4 m (H): seen over 12.3 m in one piece up to the x_max corner and
# 2 m at the x_min end. The rest of the cargo lies 1 m below the coaming top. Three cycles, a
# little drift.
name: ship-ol-long-wall
seed: 32
hatch:
  length_m: 23.75
  width_m: 15.3
  centre_xy_m: [3.0, 1.5]
  yaw_deg: 1.5
  depth_m: 28.0
  wall_thickness_m: 0.3
  wall_depth_m: 15.0
  floor_depth_m: 43.0
surround:
  depth_m: 29.5
cargo:
  level_depth_m: 29.0
  piles:
    - {centre_xy_m: [-7.5, -7.65], peak_depth_m: 26.3, repose_deg: 35}
    - {centre_xy_m: [-2.8, -7.65], peak_depth_m: 26.3, repose_deg: 35}
pt:
  sweep_from_deg: -25
  sweep_to_deg: 45
cycles:
  count: 3
  period_s: 18
  motion:
    drift_xy_m_per_cycle: [0.02, -0.01]
