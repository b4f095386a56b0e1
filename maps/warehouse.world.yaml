# Warehouse: a stray low pallet and a person walking up the cross aisle.
# carga world: obstacles in the map frame (metres, radians, m/s)
map: "warehouse.yaml"
obstacles:
  - {name: stray_pallet, shape: box, x: 14.0, y: 11.6, size_m: [1.2, 0.8], yaw: 0.0, height_m: 0.15}
  - {name: walker, shape: circle, x: 10.5, y: 1.0, radius_m: 0.3, height_m: 1.7, velocity_mps: [0.0, 0.5]}
