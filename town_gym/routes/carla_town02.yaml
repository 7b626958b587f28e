# CarlaTown02 (held-out town): routes R0-R5, read and checked against the town by
# town_gym.routes.load_routes (rules: docs/routes.md). Metres and degrees, heading
# counter-clockwise from east. lanes: highway-env (from, to, index) ids, each starting
# where the previous one ends. waypoints: the lanes' centre line every 10 m from
# start to goal, for reading; after editing lanes, start or goal, refresh them with
#   python -m town_gym.routes --write-waypoints CarlaTown02
town: CarlaTown02
routes:
  R0:
    description: Northbound, a right turn at the T junction, a left turn at the T junction, northbound.
    tags: [t_junction, right_turn, left_turn]
    start: {x: 136.13, y: -219.57, heading_deg: 89.94}
    goal: {x: 193.7, y: -144.33}
    lanes:
    - [9.0R, 9.1R, 0]
    - [9.1R, 294.3L, 0]
    - [294.3L, 294.2L, 0]
    - [294.2L, 294.1L, 0]
    - [294.1L, 6.0R, 0]
    - [6.0R, 6.1R, 0]
    - [6.1R, 184.1R, 0]
    - [184.1R, 184.2R, 0]
    - [184.2R, 184.3R, 0]
    - [184.3R, 184.4R, 0]
    - [184.4R, 184.5R, 0]
    - [184.5R, 184.6R, 0]
    - [184.6R, 15.0R, 0]
    - [15.0R, 3.1L, 0]
    waypoints:
    - [136.14, -209.57]
    - [136.15, -199.57]
    - [140.36, -191.63]
    - [150.36, -191.62]
    - [160.36, -191.63]
    - [170.36, -191.63]
    - [180.36, -191.63]
    - [190.19, -190.53]
    - [193.68, -181.91]
    - [193.68, -171.91]
    - [193.68, -161.91]
    - [193.69, -151.91]
  R1:
    description: Southbound, a right turn at the T junction, a 90 deg right curve, northbound.
    tags: [t_junction, right_turn, curve]
    start: {x: 41.86, y: -261.7, heading_deg: -90.0}
    goal: {x: -3.43, y: -260.06}
    lanes:
    - [7.1L, 7.0L, 0]
    - [7.0L, 196.1R, 0]
    - [196.1R, 196.2R, 0]
    - [196.2R, 18.1L, 0]
    - [18.1L, 2.0R, 0]
    - [2.0R, 0.0R, 0]
    - [0.0R, 0.1R, 0]
    waypoints:
    - [41.86, -271.7]
    - [41.86, -281.7]
    - [41.86, -291.7]
    - [40.83, -301.43]
    - [31.13, -302.54]
    - [21.13, -302.55]
    - [11.13, -302.56]
    - [1.17, -302.18]
    - [-3.37, -294.3]
    - [-3.39, -284.3]
    - [-3.4, -274.3]
  R2:
    description: Westbound, a left turn at the T junction, a right turn at the T junction, westbound.
    tags: [t_junction, left_turn, right_turn]
    start: {x: 165.92, y: -187.63, heading_deg: 179.97}
    goal: {x: 84.76, y: -236.9}
    lanes:
    - [6.1L, 6.0L, 0]
    - [6.0L, 298.1R, 0]
    - [298.1R, 9.1L, 0]
    - [9.1L, 9.0L, 0]
    - [9.0L, 11.0R, 0]
    - [11.0R, 11.1R, 0]
    waypoints:
    - [155.92, -187.62]
    - [145.92, -187.62]
    - [136.18, -188.92]
    - [132.15, -197.6]
    - [132.14, -207.6]
    - [132.13, -217.6]
    - [132.12, -227.6]
    - [129.45, -236.52]
    - [119.5, -236.92]
    - [109.5, -236.91]
    - [99.5, -236.9]
  R3:
    description: Westbound, a right turn at the T junction, a 90 deg right curve, eastbound.
    tags: [t_junction, right_turn, curve]
    start: {x: 27.07, y: -187.56, heading_deg: 179.97}
    goal: {x: 39.25, y: -109.43}
    lanes:
    - [4.1L, 4.0L, 0]
    - [4.0L, 262.2L, 0]
    - [262.2L, 262.1L, 0]
    - [262.1L, 1.0R, 0]
    - [1.0R, 1.1R, 0]
    - [1.1R, 12.1L, 0]
    - [12.1L, 3.0R, 0]
    waypoints:
    - [17.07, -187.56]
    - [7.07, -187.56]
    - [-2.56, -186.15]
    - [-3.46, -176.38]
    - [-3.46, -166.38]
    - [-3.45, -156.38]
    - [-3.42, -146.38]
    - [-3.4, -136.38]
    - [-3.38, -126.38]
    - [-3.35, -116.39]
    - [3.1, -109.73]
    - [13.08, -109.52]
    - [23.08, -109.48]
    - [33.08, -109.45]
  R4:
    description: Eastbound, a 90 deg right curve, a right turn at the T junction, westbound.
    tags: [curve, t_junction, right_turn]
    start: {x: 150.07, y: -109.44, heading_deg: 0.04}
    goal: {x: 153.49, y: -187.62}
    lanes:
    - [12.1L, 3.0R, 0]
    - [3.0R, 3.1R, 0]
    - [3.1R, 15.0L, 0]
    - [15.0L, 191.3L, 0]
    - [191.3L, 191.2L, 0]
    - [191.2L, 191.1L, 0]
    - [191.1L, 6.1L, 0]
    - [6.1L, 6.0L, 0]
    waypoints:
    - [160.07, -109.43]
    - [170.07, -109.43]
    - [180.07, -109.42]
    - [188.64, -113.43]
    - [189.73, -123.23]
    - [189.72, -133.23]
    - [189.71, -143.23]
    - [189.69, -153.23]
    - [189.68, -163.23]
    - [189.68, -173.23]
    - [189.68, -183.23]
    - [182.63, -187.64]
    - [172.63, -187.63]
    - [162.63, -187.63]
  R5:
    description: Eastbound, a left turn at the T junction, a left turn at the T junction, westbound.
    tags: [t_junction, left_turn]
    start: {x: 95.18, y: -240.9, heading_deg: -0.03}
    goal: {x: 93.37, y: -187.6}
    lanes:
    - [11.1L, 11.0L, 0]
    - [11.0L, 119.4L, 0]
    - [119.4L, 119.3L, 0]
    - [119.3L, 119.2L, 0]
    - [119.2L, 119.1L, 0]
    - [119.1L, 9.0R, 0]
    - [9.0R, 9.1R, 0]
    - [9.1R, 288.5L, 0]
    - [288.5L, 288.4L, 0]
    - [288.4L, 288.3L, 0]
    - [288.3L, 288.2L, 0]
    - [288.2L, 288.1L, 0]
    - [288.1L, 5.1L, 0]
    - [5.1L, 5.0L, 0]
    waypoints:
    - [105.18, -240.91]
    - [115.18, -240.91]
    - [125.18, -240.92]
    - [134.24, -237.73]
    - [136.12, -228.17]
    - [136.13, -218.17]
    - [136.14, -208.17]
    - [136.15, -198.17]
    - [132.59, -189.24]
    - [122.95, -187.61]
    - [112.95, -187.6]
    - [102.95, -187.6]
