# Ship hatch, nearly empty, surround higher than the coaming top: the paper's scenario 3 (§4.1),
# with a hatch–cargo gap of about 10 m (Table 1 spans OL to ~12 m).
name: ship-s3-empty
seed: 3
hatch:
  length_m: 23.75
  width_m: 15.3
  centre_xy_m: [4.1, 2.2]
  depth_m: 28.0
  wall_thickness_m: 0.25
  wall_depth_m: 14.0
  deck_depth_m: 29.8
  floor_depth_m: 42.0
surround:
  depth_m: 27.0
  gap_m: 2.5
cargo:
  level_depth_m: 38.0
  piles:
    - {centre_xy_m: [0.0, 0.0], peak_depth_m: 35.0, repose_deg: 35}
pt:
  sweep_from_deg: -25   # reaches past x_min (≈ 7.8 m at 26–28 m) with depth to spare
  sweep_to_deg: 45
