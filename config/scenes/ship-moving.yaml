# Tracking over sequential scans (§6.4): 20 cycles, the hatch drifts slowly in x and steps by
# 0.6 m after the tenth cycle; 3° yaw; dust, dropouts, PT latency and a free-running sensor clock.
name: ship-moving
seed: 64
hatch:
  length_m: 23.75
  width_m: 15.3
  centre_xy_m: [4.1, 2.2]
  yaw_deg: 3.0
  depth_m: 28.0
  wall_thickness_m: 0.25
  wall_depth_m: 14.0
  deck_depth_m: 29.8
  floor_depth_m: 44.0
surround:
  depth_m: 27.0
  gap_m: 2.5
cargo:
  level_depth_m: 30.5
  piles:
    - {centre_xy_m: [6.0, -3.0], peak_depth_m: 27.8, repose_deg: 35}
sensor:
  range_noise_m: 0.03
  dropout_probability: 0.02
  dust_probability: 0.05
  dust_range_m: [2.0, 15.0]
  clock: free_running
  uptime_at_start_s: 86400
  drift_ppm: 40
pt:
  sweep_from_deg: -25   # reaches past x_min (≈ 7.8 m at 28 m) with depth to spare
  sweep_to_deg: 45
  latency_s: 0.08
cycles:
  count: 20
  period_s: 30
  motion:
    step_at_cycle: 10
    step_xy_m: [0.6, 0.0]
    drift_xy_m_per_cycle: [0.02, 0.0]
