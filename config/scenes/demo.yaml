# The README demo: the paper's ship hatch (23.75 × 15.3 m, top edge 28 m below the PT, §6.2),
# three crane cycles; the hatch yawed 1.5°, drifting 5 cm a cycle, with range noise, dust,
# dropouts, 40 ms of PT latency and a free-running sensor clock. A few seconds to simulate.
name: demo
seed: 2022
hatch:
  length_m: 23.75
  width_m: 15.3
  centre_xy_m: [4.1, 2.2]
  yaw_deg: 1.5
  depth_m: 28.0
  wall_thickness_m: 0.25
  wall_depth_m: 14.0
  deck_depth_m: 29.8
  floor_depth_m: 44.0
surround:
  depth_m: 27.0
  gap_m: 2.5
cargo:
  level_depth_m: 33.0
  piles:
    - {centre_xy_m: [3.0, -2.0], peak_depth_m: 30.0, repose_deg: 35}
sensor:
  range_noise_m: 0.03
  dropout_probability: 0.01
  dust_probability: 0.02
  dust_range_m: [2.0, 15.0]
  clock: free_running
  uptime_at_start_s: 86400
  drift_ppm: 40
pt:
  sweep_from_deg: -25
  sweep_to_deg: 45
  latency_s: 0.04
cycles:
  count: 3
  period_s: 20
  motion:
    drift_xy_m_per_cycle: [0.05, 0.0]
