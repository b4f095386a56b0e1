# stations of courtyard.yaml
# carga stations: x, y in metres and theta in radians, in the map frame
stations:
  home: {x: 0.35, y: 3.05, theta: 0.0, kind: home}
  goal: {x: 7.87, y: 2.98, theta: 0.0, kind: goal}
