# Ship hatch, nearly (over) full, surround higher than the coaming top: the paper's scenario 4
# (§4.1) and its §6.2 example (23.75 × 15.3 m, edges near x = −7.65 / 15.90, y = −5.45 / 9.90,
# ~28 m below the PT). A pile heaps above the coaming top against the x_max wall ('OL', Table 1).
name: ship-s4-full
seed: 4
hatch:
  length_m: 23.75
  width_m: 15.3
  centre_xy_m: [4.1, 2.2]
  yaw_deg: 0.0
  depth_m: 28.0            # h_e
  wall_thickness_m: 0.25
  wall_depth_m: 14.0
  deck_depth_m: 29.8       # coaming rises 1.8 m above the deck
  floor_depth_m: 44.0
surround:
  depth_m: 27.0            # h_o < h_e: hatch covers / quay stand higher than the coaming
  gap_m: 2.5
cargo:
  level_depth_m: 29.0
  cell_m: 0.1
  piles:
    - {centre_xy_m: [10.5, 1.0], peak_depth_m: 26.5, repose_deg: 35}
    - {centre_xy_m: [-4.0, -2.0], peak_depth_m: 27.5, repose_deg: 35}
  craters:
    - {centre_xy_m: [2.0, 3.0], radius_m: 2.5, depth_m: 1.2}
sensor:
  spin_rate_hz: 20
  range_noise_m: 0.02
pt:
  pattern: swipe
  sweep_from_deg: -25   # reaches past x_min (≈ 7.8 m at 26–28 m) with depth to spare
  sweep_to_deg: 45
  speed_deg_s: 8
  poll_rate_hz: 50
  latency_s: 0.02
cycles:
  count: 3
  period_s: 30
  grab:                    # still over the hatch, where the sweep starts, for 0.5 s of the scan
    enabled: true
    size_m: [3.0, 3.0, 2.5]
    centre_xy_m: [-4.0, 2.0]
    bottom_depth_m: 16.0
    visible_from_s: -3.0
    visible_to_s: 0.5
