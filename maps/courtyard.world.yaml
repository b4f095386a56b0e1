# Courtyard: the three obstacles in the room that courtyard.yaml lacks.
# carga world: obstacles in the map frame (metres, radians, m/s)
map: "courtyard.yaml"
obstacles:
  - {name: box, shape: box, x: 2.0, y: 3.1, size_m: [0.4, 0.4], yaw: 0.0, height_m: 0.45}
  - {name: bin, shape: circle, x: 4.1, y: 2.85, radius_m: 0.2, height_m: 0.6}
  - {name: crate, shape: box, x: 6.1, y: 3.2, size_m: [0.5, 0.3], yaw: 0.0, height_m: 0.35}
