# Ship hatch, nearly empty, deck below the coaming top (the coaming rises 1.5 m above the deck):
# scenario 1 of §4.1 at ship scale, yawed by 2°.
name: ship-s1-empty-low-deck
seed: 21
hatch:
  length_m: 23.75
  width_m: 15.3
  centre_xy_m: [3.0, 1.5]
  yaw_deg: 2.0
  depth_m: 26.0
  wall_thickness_m: 0.3
  wall_depth_m: 15.0
  floor_depth_m: 41.0
surround:
  depth_m: 27.5            # h_o > h_e, deck adjoining the coaming
cargo:
  level_depth_m: 36.0
pt:
  sweep_from_deg: -25   # reaches past x_min (≈ 7.8 m at 26–28 m) with depth to spare
  sweep_to_deg: 45
