# Ship hatch, nearly full, deck below the coaming top: scenario 2 of §4.1 at ship scale. The
# cargo is level just below the coaming top with a pile heaped above it against the y_min wall.
name: ship-s2-full-low-deck
seed: 22
hatch:
  length_m: 23.75
  width_m: 15.3
  centre_xy_m: [3.0, 1.5]
  yaw_deg: -1.0
  depth_m: 26.0
  wall_thickness_m: 0.3
  wall_depth_m: 15.0
  floor_depth_m: 41.0
surround:
  depth_m: 27.5
cargo:
  level_depth_m: 26.6
  piles:
    - {centre_xy_m: [0.0, -6.5], peak_depth_m: 24.8, repose_deg: 37}
pt:
  sweep_from_deg: -25   # reaches past x_min (≈ 7.8 m at 26–28 m) with depth to spare
  sweep_to_deg: 45
