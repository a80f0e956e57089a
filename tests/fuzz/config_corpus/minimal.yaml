geofence: {x_m: [-20, 20], y_m: [-15, 15], z_m: [20, 36]}
hatch: {cell_size_m: 0.1}
