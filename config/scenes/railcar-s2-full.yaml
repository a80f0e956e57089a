# Open rail car, loaded above its top edge, ground low: the paper's scenario 2 (§4.1, the green
# car of its Figure 1). Piles along the car rise above h_e against both long walls ('OL').
name: railcar-s2-full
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
  level_depth_m: 7.6
  cell_m: 0.05
  piles:
    - {centre_xy_m: [-3.5, 0.0], peak_depth_m: 6.2, repose_deg: 32}
    - {centre_xy_m: [3.5, 0.0], peak_depth_m: 6.3, repose_deg: 32}
  craters:
    - {centre_xy_m: [0.0, 0.0], radius_m: 1.2, depth_m: 0.6}
pt:
  sweep_from_deg: -50
  sweep_to_deg: 50
cycles:
  period_s: 25
