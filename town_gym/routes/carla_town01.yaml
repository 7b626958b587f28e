# CarlaTown01 (held-out town): routes R0-R5, read and checked against the town by
# town_gym.routes.load_routes (rules: docs/routes.md). Metres and degrees, heading
# counter-clockwise from east. lanes: highway-env (from, to, index) ids, each starting
# where the previous one ends. waypoints: the lanes' centre line every 10 m from
# start to goal, for reading; after editing lanes, start or goal, refresh them with
#   python -m town_gym.routes --write-waypoints CarlaTown01
town: CarlaTown01
routes:
  R0:
    description: Southbound, a 90 deg right curve, a right turn at the T junction, northbound.
    tags: [curve, t_junction, right_turn]
    start: {x: 392.34, y: -294.01, heading_deg: -89.98}
    goal: {x: 338.73, y: -275.79}
    lanes:
    - [8.1L, 8.0L, 0]
    - [8.0L, 7.1L, 0]
    - [7.1L, 7.0L, 0]
    - [7.0L, 19.1L, 0]
    - [19.1L, 19.0L, 0]
    waypoints:
    - [392.34, -304.01]
    - [392.35, -314.01]
    - [390.97, -323.7]
    - [381.85, -326.61]
    - [371.85, -326.61]
    - [361.85, -326.61]
    - [351.85, -326.61]
    - [342.05, -325.55]
    - [338.71, -316.68]
    - [338.71, -306.68]
    - [338.72, -296.68]
    - [338.73, -286.68]
  R1:
    description: Westbound, a right turn at the T junction, a left turn at the T junction, westbound.
    tags: [t_junction, right_turn, left_turn]
    start: {x: 198.59, y: -55.49, heading_deg: -179.99}
    goal: {x: 113.55, y: 2.05}
    lanes:
    - [10.1L, 10.0L, 0]
    - [10.0L, 172.1L, 0]
    - [172.1L, 25.1L, 0]
    - [25.1L, 25.0L, 0]
    - [25.0L, 2.0R, 0]
    - [2.0R, 2.1R, 0]
    waypoints:
    - [188.59, -55.49]
    - [178.59, -55.49]
    - [168.59, -55.49]
    - [159.35, -52.94]
    - [158.03, -43.25]
    - [158.04, -33.25]
    - [158.05, -23.25]
    - [158.06, -13.25]
    - [157.13, -3.39]
    - [149.18, 1.98]
    - [139.18, 2.05]
    - [129.18, 2.05]
    - [119.18, 2.05]
  R2:
    description: Northbound, a right turn at the T junction, a 90 deg right curve, southbound.
    tags: [t_junction, right_turn, curve]
    start: {x: 338.87, y: -43.92, heading_deg: 89.97}
    goal: {x: 392.33, y: -47.83}
    lanes:
    - [16.1L, 16.0L, 0]
    - [16.0L, 58.1R, 0]
    - [58.1R, 0.1L, 0]
    - [0.1L, 0.0L, 0]
    - [0.0L, 8.1L, 0]
    - [8.1L, 8.0L, 0]
    waypoints:
    - [338.88, -33.92]
    - [338.89, -23.92]
    - [338.89, -13.92]
    - [340.0, -4.18]
    - [349.38, -2.0]
    - [359.38, -2.01]
    - [369.38, -2.01]
    - [379.38, -2.02]
    - [389.19, -3.06]
    - [392.38, -11.97]
    - [392.37, -21.97]
    - [392.35, -31.97]
    - [392.34, -41.97]
  R3:
    description: Eastbound, a right turn at the T junction, a left turn at the T junction, eastbound.
    tags: [t_junction, right_turn, left_turn]
    start: {x: 49.13, y: -1.97, heading_deg: 0.02}
    goal: {x: 134.31, y: -59.49}
    lanes:
    - [3.1L, 3.0L, 0]
    - [3.0L, 21.0R, 0]
    - [21.0R, 21.1R, 0]
    - [21.1R, 9.0R, 0]
    - [9.0R, 9.1R, 0]
    waypoints:
    - [59.13, -1.96]
    - [69.13, -1.96]
    - [79.13, -1.96]
    - [87.93, -5.13]
    - [88.37, -15.07]
    - [88.37, -25.07]
    - [88.38, -35.07]
    - [88.38, -45.07]
    - [90.03, -54.76]
    - [98.35, -59.49]
    - [108.35, -59.5]
    - [118.35, -59.5]
    - [128.35, -59.5]
  R4:
    description: Westbound, a right turn at the T junction, a right turn at the T junction, eastbound.
    tags: [t_junction, right_turn]
    start: {x: 134.9, y: -195.14, heading_deg: 180.0}
    goal: {x: 136.19, y: -133.43}
    lanes:
    - [12.1L, 12.0L, 0]
    - [12.0L, 23.1L, 0]
    - [23.1L, 23.0L, 0]
    - [23.0L, 4.0R, 0]
    - [4.0R, 4.1R, 0]
    waypoints:
    - [124.9, -195.14]
    - [114.9, -195.14]
    - [104.9, -195.14]
    - [95.1, -194.04]
    - [92.4, -185.05]
    - [92.4, -175.05]
    - [92.4, -165.05]
    - [92.39, -155.05]
    - [92.39, -145.05]
    - [93.78, -135.4]
    - [103.22, -133.42]
    - [113.22, -133.42]
    - [123.22, -133.42]
  R5:
    description: Eastbound, a right turn at the T junction, a right turn at the T junction, westbound.
    tags: [t_junction, right_turn]
    start: {x: 108.81, y: -1.95, heading_deg: -0.01}
    goal: {x: 114.65, y: -55.5}
    lanes:
    - [2.1L, 2.0L, 0]
    - [2.0L, 25.0R, 0]
    - [25.0R, 25.1R, 0]
    - [25.1R, 9.1L, 0]
    - [9.1L, 9.0L, 0]
    waypoints:
    - [118.81, -1.95]
    - [128.81, -1.95]
    - [138.81, -1.95]
    - [148.81, -1.96]
    - [154.07, -8.89]
    - [154.06, -18.89]
    - [154.04, -28.89]
    - [154.03, -38.89]
    - [154.02, -48.89]
    - [147.95, -55.49]
    - [137.95, -55.49]
    - [127.95, -55.5]
