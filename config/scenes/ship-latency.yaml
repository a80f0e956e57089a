# PT latency calibration (paper §6.5): the paper's ship hatch (as ship-s3-empty), the PT
# sweeping tilt back and forth (pt.bidirectional: forward on even cycles, backward on odd ones,
# no return leg), and a PT whose reported angles are 60 ms old. The hatchd.yaml hatch-sim writes
# carries the true 60 ms; `hatchd calibrate` is meant to start from a wrong value (0 or 20 ms)
# and find it again from the forward/backward wall shift.
name: ship-latency
seed: 5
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
  sweep_from_deg: -25
  sweep_to_deg: 45
  speed_deg_s: 8
  bidirectional: true
  latency_s: 0.06
cycles:
  count: 10
  period_s: 10      # 8.75 s sweep, then 1.25 s at rest before sweeping back
