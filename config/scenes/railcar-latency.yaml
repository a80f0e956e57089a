# A short PT latency calibration run on the open rail car (as railcar-s1-empty): tilt swept back
# and forth at 15 deg/s (pt.bidirectional), 40 ms PT latency, 4 cycles (3 forward/backward
# pairs). tests/daemon/calibrate_test.cpp generates it and calibrates from a config latency of 0.
name: railcar-latency
seed: 12
hatch:
  length_m: 14.0
  width_m: 2.9
  centre_xy_m: [1.0, 0.3]
  depth_m: 7.0
  wall_thickness_m: 0.08
  wall_depth_m: 3.5
  floor_depth_m: 9.4
surround:
  depth_m: 10.5
cargo:
  level_depth_m: 9.2
  cell_m: 0.05
pt:
  sweep_from_deg: -50
  sweep_to_deg: 50
  speed_deg_s: 15
  bidirectional: true
  latency_s: 0.04
cycles:
  count: 4
  period_s: 7.5
