# stations of warehouse.yaml
# carga stations: x, y in metres and theta in radians, in the map frame
stations:
  dock: {x: 29.0, y: 17.5, theta: 0.0, kind: dock}
  pickup_1: {x: 5.0, y: 4.9, theta: -1.5707963267948966, kind: pickup}
  pickup_2: {x: 15.0, y: 8.4, theta: 1.5707963267948966, kind: pickup}
  pickup_3: {x: 6.0, y: 11.9, theta: -1.5707963267948966, kind: pickup}
  pickup_4: {x: 16.0, y: 4.9, theta: 1.5707963267948966, kind: pickup}
  pickup_5: {x: 8.0, y: 1.5, theta: 1.5707963267948966, kind: pickup}
  pickup_6: {x: 13.0, y: 15.2, theta: -1.5707963267948966, kind: pickup}
  dropoff_1: {x: 23.4, y: 3.0, theta: 0.0, kind: dropoff}
  dropoff_2: {x: 23.4, y: 6.0, theta: 0.0, kind: dropoff}
  dropoff_3: {x: 23.4, y: 9.0, theta: 0.0, kind: dropoff}
  dropoff_office: {x: 3.75, y: 18.5, theta: 1.5707963267948966, kind: dropoff}
