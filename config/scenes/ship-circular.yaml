# Circular scanning (§6.1.1): pan 180° at 15 deg/s with tilt 0 (12 s), the M8's spin axis
# horizontal on the swipe mount, so each revolution draws a vertical fan that the pan turns.
name: ship-circular
seed: 61
hatch:
  length_m: 23.75
  width_m: 15.3
  centre_xy_m: [4.1, 2.2]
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
pt:
  pattern: circular
  sweep_from_deg: -90
  sweep_to_deg: 90
  speed_deg_s: 15
  return_speed_deg_s: 30
  fixed_deg: 0
cycles:
  period_s: 30
