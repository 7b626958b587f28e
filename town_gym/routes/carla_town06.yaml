# CarlaTown06 (source town): routes R0-R5, read and checked against the town by
# town_gym.routes.load_routes (rules: docs/routes.md). Metres and degrees, heading
# counter-clockwise from east. lanes: highway-env (from, to, index) ids, each starting
# where the previous one ends. waypoints: the lanes' centre line every 10 m from
# start to goal, for reading; after editing lanes, start or goal, refresh them with
#   python -m town_gym.routes --write-waypoints CarlaTown06
town: CarlaTown06
routes:
  R0:
    description: Northbound, a right turn at the cross junction, eastbound.
    tags: [highway, cross_junction, right_turn]
    start: {x: 9.41, y: -101.92, heading_deg: 90.49}
    goal: {x: 60.25, y: -52.34}
    lanes:
    - [1.1R, 65.0L, 2]
    - [65.0L, 434.3L, 0]
    - [434.3L, 434.2L, 0]
    - [434.2L, 434.1L, 0]
    - [434.1L, 14.0R, 0]
    - [14.0R, 14.1R, 3]
    - [14.1R, 15.1R, 4]
    waypoints:
    - [9.32, -91.92]
    - [9.24, -81.92]
    - [9.15, -71.92]
    - [9.07, -61.92]
    - [12.88, -53.34]
    - [22.72, -52.38]
    - [32.72, -52.37]
    - [42.72, -52.36]
    - [52.72, -52.35]
  R1:
    description: Eastbound, a left turn at the T junction, a 77 deg left curve, westbound.
    tags: [highway, t_junction, left_turn, curve]
    start: {x: 615.0, y: -38.18, heading_deg: 0.03}
    goal: {x: 563.76, y: 10.23}
    lanes:
    - [35.1R, 36.1R, 0]
    - [36.1R, 4.1L, 4]
    - [4.1L, 4.0L, 0]
    - [4.0L, 53.1R, 0]
    waypoints:
    - [625.0, -38.17]
    - [635.0, -38.17]
    - [645.0, -38.16]
    - [654.82, -37.49]
    - [653.58, -27.93]
    - [650.53, -18.41]
    - [646.47, -9.29]
    - [640.33, -1.42]
    - [632.41, 4.63]
    - [623.21, 8.47]
    - [613.33, 9.87]
    - [603.33, 9.94]
    - [593.33, 10.02]
    - [583.33, 10.09]
    - [573.33, 10.16]
  R2:
    description: Eastbound, a 115 deg left curve, a left turn at the T junction, westbound.
    tags: [highway, curve, t_junction, left_turn]
    start: {x: 465.09, y: -38.25, heading_deg: 0.03}
    goal: {x: 463.06, y: 10.53}
    lanes:
    - [32.1R, 33.1R, 0]
    - [33.1R, 30.1L, 0]
    - [30.1L, 30.0L, 0]
    - [30.0L, 715.1L, 0]
    - [715.1L, 54.0R, 0]
    - [54.0R, 54.1R, 0]
    - [54.1R, 55.1R, 0]
    waypoints:
    - [475.09, -38.25]
    - [485.09, -38.23]
    - [494.91, -36.53]
    - [504.01, -32.42]
    - [512.03, -26.49]
    - [518.06, -18.6]
    - [520.32, -8.94]
    - [518.3, 0.76]
    - [511.66, 8.09]
    - [502.06, 10.4]
    - [492.06, 10.46]
    - [482.06, 10.49]
    - [472.06, 10.51]
  R3:
    description: Eastbound, a left turn at the T junction, a 37 deg left curve, a left turn at the T junction, westbound.
    tags: [highway, t_junction, left_turn, curve]
    start: {x: 100.31, y: -38.14, heading_deg: -0.35}
    goal: {x: 86.5, y: 16.25}
    lanes:
    - [14.1R, 15.1R, 0]
    - [15.1R, 47.0R, 0]
    - [47.0R, 37.1L, 1]
    - [37.1L, 37.0L, 1]
    - [37.0L, 57.0R, 3]
    - [57.0R, 57.1R, 1]
    waypoints:
    - [110.31, -38.2]
    - [120.31, -38.24]
    - [130.29, -37.92]
    - [139.15, -33.89]
    - [143.94, -25.17]
    - [145.66, -15.36]
    - [145.04, -5.39]
    - [142.84, 4.35]
    - [138.08, 12.94]
    - [128.93, 16.4]
    - [118.93, 16.37]
    - [108.93, 16.33]
    - [98.93, 16.3]
  R4:
    description: Eastbound, a right turn at the cross junction, southbound.
    tags: [highway, cross_junction, right_turn]
    start: {x: -57.02, y: -250.19, heading_deg: 0.2}
    goal: {x: -8.92, y: -297.28}
    lanes:
    - [20.0R, 20.1R, 3]
    - [20.1R, 524.1R, 0]
    - [524.1R, 524.2R, 0]
    - [524.2R, 524.3R, 0]
    - [524.3R, 524.4R, 0]
    - [524.4R, 524.5R, 0]
    - [524.5R, 524.6R, 0]
    - [524.6R, 39.1L, 0]
    - [39.1L, 39.0L, 2]
    waypoints:
    - [-47.02, -250.15]
    - [-37.02, -250.12]
    - [-27.02, -250.08]
    - [-17.02, -250.05]
    - [-9.6, -254.77]
    - [-9.41, -264.77]
    - [-9.25, -274.76]
    - [-9.1, -284.76]
  R5:
    description: Westbound, a left turn at the T junction, a 43 deg left curve, a left turn at the T junction, eastbound.
    tags: [highway, t_junction, left_turn, curve]
    start: {x: -100.62, y: 8.57, heading_deg: -179.79}
    goal: {x: -92.88, y: -48.94}
    lanes:
    - [58.1R, 59.1R, 0]
    - [59.1R, 66.0R, 0]
    - [66.0R, 66.1R, 1]
    - [66.1R, 76.0L, 1]
    - [76.0L, 13.0R, 1]
    - [13.0R, 13.1R, 2]
    waypoints:
    - [-110.62, 8.53]
    - [-120.62, 8.5]
    - [-130.62, 8.46]
    - [-140.61, 8.14]
    - [-148.42, 2.38]
    - [-153.37, -6.27]
    - [-155.09, -16.07]
    - [-153.94, -25.97]
    - [-150.09, -35.16]
    - [-144.02, -43.07]
    - [-135.44, -48.04]
    - [-125.53, -48.95]
    - [-115.53, -48.95]
    - [-105.53, -48.94]
