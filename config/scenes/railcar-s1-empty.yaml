# Open rail car, nearly empty, ground well below the car's top edge: the paper's scenario 1
# (§4.1, the red car of its Figure 1). 14 × 2.9 m opening, top edge 7 m below the PT.
name: railcar-s1-empty
seed: 11
hatch:
  length_m: 14.0
  width_m: 2.9
  centre_xy_m: [1.0, 0.3]
  depth_m: 7.0
  wall_thickness_m: 0.08   # top chord
  wall_depth_m: 3.5        # side plates down past the ground line: no slot under them
  floor_depth_m: 9.4       # car floor
surround:
  depth_m: 10.5            # ground, h_o > h_e
cargo:
  level_depth_m: 9.2       # a thin layer left on the floor
  cell_m: 0.05
pt:
  sweep_from_deg: -50
  sweep_to_deg: 50
  speed_deg_s: 8
cycles:
  period_s: 25
