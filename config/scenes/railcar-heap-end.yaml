# A loaded open rail car whose x_max end wall is partly under a heap: the
# heap's apex sits on that wall's top edge, 0.7 m above it, so the cone (35°) rises above the
# coaming top within 1.0 m of its centre and buries 1.7 m of the 2.9 m end wall. What is left
# in view is one 1.2 m stretch, less than the 2 m minimum edge length of a rail car; the corner
# of the long wall y_max loses 0.7 m too. Three cycles of a still car.
name: railcar-heap-end
seed: 31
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
  level_depth_m: 7.8       # loaded: 0.8 m below the top edge
  cell_m: 0.05
  piles:
    - {centre_xy_m: [7.0, 0.75], peak_depth_m: 6.3, repose_deg: 35}   # over the x_max wall
    - {centre_xy_m: [-2.0, 0.0], peak_depth_m: 7.2, repose_deg: 35}   # a low ridge inside
pt:
  sweep_from_deg: -50
  sweep_to_deg: 50
cycles:
  count: 3
  period_s: 18
