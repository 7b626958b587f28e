# CarlaTown07 (held-out town): routes R0-R5, read and checked against the town by
# town_gym.routes.load_routes (rules: docs/routes.md). Metres and degrees, heading
# counter-clockwise from east. lanes: highway-env (from, to, index) ids, each starting
# where the previous one ends. waypoints: the lanes' centre line every 10 m from
# start to goal, for reading; after editing lanes, start or goal, refresh them with
#   python -m town_gym.routes --write-waypoints CarlaTown07
town: CarlaTown07
routes:
  R0:
    description: Southbound, a left turn at the T junction, a right turn at the cross junction, southbound.
    tags: [t_junction, left_turn, cross_junction, right_turn]
    start: {x: -201.56, y: 75.9, heading_deg: -90.02}
    goal: {x: -152.46, y: -15.69}
    lanes:
    - [58.0R, 58.1R, 0]
    - [58.1R, 418.3L, 0]
    - [418.3L, 418.2L, 0]
    - [418.2L, 418.1L, 0]
    - [418.1L, 46.0R, 0]
    - [46.0R, 46.1R, 0]
    - [46.1R, 222.1L, 0]
    - [222.1L, 37.0R, 0]
    - [37.0R, 37.1R, 0]
    waypoints:
    - [-201.57, 65.9]
    - [-201.57, 55.9]
    - [-201.61, 45.9]
    - [-200.0, 36.31]
    - [-190.73, 33.77]
    - [-180.73, 33.69]
    - [-170.73, 33.61]
    - [-160.73, 33.54]
    - [-152.44, 29.53]
    - [-152.04, 19.6]
    - [-152.16, 9.6]
    - [-152.28, -0.4]
    - [-152.4, -10.4]
  R1:
    description: Eastbound, a left turn at the T junction, a right turn at the T junction, eastbound.
    tags: [t_junction, left_turn, right_turn]
    start: {x: -138.97, y: 33.37, heading_deg: -0.44}
    goal: {x: -56.88, y: 62.2}
    lanes:
    - [47.0R, 47.1R, 0]
    - [47.1R, 42.1L, 0]
    - [42.1L, 42.0L, 0]
    - [42.0L, 18.1L, 0]
    - [18.1L, 17.1L, 0]
    - [17.1L, 16.1L, 0]
    waypoints:
    - [-128.97, 33.29]
    - [-118.97, 33.21]
    - [-108.97, 33.14]
    - [-100.12, 36.55]
    - [-99.02, 46.34]
    - [-98.86, 56.33]
    - [-91.38, 61.87]
    - [-81.38, 61.98]
    - [-71.38, 62.07]
  R2:
    description: Eastbound, a right turn at the T junction, a right turn at the T junction, westbound.
    tags: [t_junction, right_turn]
    start: {x: -38.91, y: 105.51, heading_deg: -0.18}
    goal: {x: -44.85, y: 65.82}
    lanes:
    - [52.1L, 52.0L, 0]
    - [52.0L, 325.8L, 0]
    - [325.8L, 325.7L, 0]
    - [325.7L, 325.2L, 0]
    - [325.2L, 325.1L, 0]
    - [325.1L, 51.1L, 0]
    - [51.1L, 51.0L, 0]
    - [51.0L, 13.0R, 0]
    - [13.0R, 13.1R, 0]
    - [13.1R, 405.1R, 0]
    - [405.1R, 16.0R, 0]
    - [16.0R, 16.1R, 0]
    - [16.1R, 17.1R, 0]
    waypoints:
    - [-28.91, 105.48]
    - [-18.91, 105.45]
    - [-8.99, 104.86]
    - [-4.67, 96.63]
    - [-4.75, 86.63]
    - [-4.84, 76.63]
    - [-7.7, 67.53]
    - [-17.4, 66.07]
    - [-27.4, 65.98]
    - [-37.4, 65.88]
  R3:
    description: Westbound, a left turn at the cross junction, a right turn at the T junction, westbound.
    tags: [cross_junction, left_turn, t_junction, right_turn]
    start: {x: 28.56, y: 3.61, heading_deg: -179.87}
    goal: {x: -58.15, y: -55.41}
    lanes:
    - [25.1R, 26.1R, 0]
    - [26.1R, 660.4L, 0]
    - [660.4L, 660.3L, 0]
    - [660.3L, 660.2L, 0]
    - [660.2L, 660.1L, 0]
    - [660.1L, 15.0R, 0]
    - [15.0R, 15.1R, 0]
    - [15.1R, 55.1L, 0]
    - [55.1L, 55.0L, 0]
    waypoints:
    - [18.56, 3.52]
    - [8.56, 3.43]
    - [-1.28, 2.42]
    - [-5.53, -6.07]
    - [-5.61, -16.07]
    - [-5.7, -26.07]
    - [-5.78, -36.07]
    - [-5.86, -46.07]
    - [-7.76, -55.61]
    - [-17.08, -57.76]
    - [-27.06, -57.19]
    - [-37.04, -56.62]
    - [-47.03, -56.05]
  R4:
    description: North-westbound, a 42 deg left curve, a 57 deg left curve, rising to 7 m above the town's low roads, southbound.
    tags: [curve, elevated]
    start: {x: -137.88, y: 238.27, heading_deg: 145.92}
    goal: {x: -201.54, y: 134.02}
    lanes:
    - [21.0R, 21.1R, 0]
    - [21.1R, 39.1R, 0]
    - [39.1R, 57.1R, 0]
    - [57.1R, 537.2L, 0]
    - [537.2L, 537.1L, 0]
    - [537.1L, 58.0R, 0]
    - [58.0R, 58.1R, 0]
    waypoints:
    - [-146.7, 242.93]
    - [-156.33, 245.58]
    - [-166.2, 247.16]
    - [-176.08, 248.74]
    - [-185.94, 247.87]
    - [-194.6, 242.99]
    - [-200.29, 234.9]
    - [-201.5, 225.04]
    - [-201.51, 215.04]
    - [-201.51, 205.04]
    - [-201.52, 195.04]
    - [-201.52, 185.04]
    - [-201.52, 175.04]
    - [-201.53, 165.04]
    - [-201.53, 155.04]
    - [-201.54, 145.04]
  R5:
    description: Westbound, a left turn at the cross junction, a right turn at the T junction, westbound.
    tags: [cross_junction, left_turn, t_junction, right_turn]
    start: {x: -54.02, y: -55.65, heading_deg: 176.74}
    goal: {x: -148.87, y: -111.05}
    lanes:
    - [55.1L, 55.0L, 0]
    - [55.0L, 115.3L, 0]
    - [115.3L, 115.2L, 0]
    - [115.2L, 115.1L, 0]
    - [115.1L, 45.0R, 0]
    - [45.0R, 45.1R, 0]
    - [45.1R, 61.1L, 0]
    - [61.1L, 61.0L, 0]
    waypoints:
    - [-64.0, -55.08]
    - [-73.99, -54.51]
    - [-83.97, -53.94]
    - [-93.96, -53.37]
    - [-102.79, -56.91]
    - [-104.52, -66.65]
    - [-105.6, -76.59]
    - [-106.95, -86.5]
    - [-108.41, -96.39]
    - [-109.81, -106.29]
    - [-114.36, -114.4]
    - [-124.28, -113.7]
    - [-134.22, -112.62]
