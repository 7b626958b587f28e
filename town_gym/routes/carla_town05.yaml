# CarlaTown05 (source town): routes R0-R5, read and checked against the town by
# town_gym.routes.load_routes (rules: docs/routes.md). Metres and degrees, heading
# counter-clockwise from east. lanes: highway-env (from, to, index) ids, each starting
# where the previous one ends. waypoints: the lanes' centre line every 10 m from
# start to goal, for reading; after editing lanes, start or goal, refresh them with
#   python -m town_gym.routes --write-waypoints CarlaTown05
town: CarlaTown05
routes:
  R0:
    description: Southbound, a right turn at the cross junction, a right turn at the cross junction, northbound.
    tags: [cross_junction, right_turn]
    start: {x: -131.9, y: 42.65, heading_deg: -90.39}
    goal: {x: -184.58, y: 41.74}
    lanes:
    - [5.0R, 5.1R, 1]
    - [5.1R, 49.1R, 1]
    - [49.1R, 2.0R, 0]
    - [2.0R, 2.1R, 1]
    - [2.1R, 458.1R, 0]
    - [458.1R, 458.2R, 0]
    - [458.2R, 458.3R, 0]
    - [458.3R, 44.0R, 0]
    - [44.0R, 44.1R, 1]
    waypoints:
    - [-131.96, 32.65]
    - [-132.03, 22.65]
    - [-132.06, 12.65]
    - [-136.97, 4.75]
    - [-146.89, 4.09]
    - [-156.89, 4.07]
    - [-166.89, 4.04]
    - [-176.89, 4.02]
    - [-184.3, 9.38]
    - [-184.58, 19.35]
    - [-184.58, 29.35]
  R1:
    description: Northbound, a left turn at the cross junction, a left turn at the cross junction, southbound.
    tags: [cross_junction, left_turn]
    start: {x: 31.59, y: -47.11, heading_deg: 89.98}
    goal: {x: -50.65, y: -48.4}
    lanes:
    - [29.0R, 26.1L, 0]
    - [26.1L, 26.0L, 0]
    - [26.0L, 830.3L, 0]
    - [830.3L, 830.2L, 0]
    - [830.2L, 830.1L, 0]
    - [830.1L, 0.0R, 0]
    - [0.0R, 0.1R, 0]
    - [0.1R, 1000.1R, 0]
    - [1000.1R, 1000.2R, 0]
    - [1000.2R, 1000.3R, 0]
    - [1000.3R, 1000.4R, 0]
    - [1000.4R, 18.0R, 0]
    - [18.0R, 18.1R, 0]
    - [18.1R, 40.1R, 0]
    waypoints:
    - [31.6, -37.11]
    - [31.6, -27.11]
    - [31.61, -17.11]
    - [30.58, -7.24]
    - [23.78, -0.24]
    - [13.95, 0.98]
    - [3.95, 0.96]
    - [-6.05, 0.94]
    - [-16.05, 0.91]
    - [-26.05, 0.89]
    - [-36.05, 0.86]
    - [-45.41, -1.98]
    - [-50.39, -10.39]
    - [-50.51, -20.38]
    - [-50.53, -30.38]
    - [-50.6, -40.38]
  R2:
    description: Westbound, a right turn at the cross junction, a right turn at the cross junction, eastbound.
    tags: [cross_junction, right_turn]
    start: {x: -10.92, y: -84.55, heading_deg: 179.93}
    goal: {x: -6.04, y: -6.06}
    lanes:
    - [21.0R, 21.1R, 1]
    - [21.1R, 40.1L, 0]
    - [40.1L, 18.1L, 1]
    - [18.1L, 18.0L, 1]
    - [18.0L, 0.1L, 0]
    - [0.1L, 0.0L, 1]
    waypoints:
    - [-20.92, -84.54]
    - [-30.92, -84.53]
    - [-40.64, -83.18]
    - [-43.82, -74.22]
    - [-43.75, -64.22]
    - [-43.69, -54.22]
    - [-43.62, -44.22]
    - [-43.56, -34.22]
    - [-43.5, -24.22]
    - [-43.58, -14.22]
    - [-38.84, -6.38]
    - [-28.86, -6.12]
    - [-18.86, -6.1]
  R3:
    description: Southbound, a right turn at the cross junction, a right turn at the cross junction, northbound.
    tags: [cross_junction, right_turn]
    start: {x: -54.17, y: -50.79, heading_deg: -90.38}
    goal: {x: -120.88, y: -38.18}
    lanes:
    - [18.1R, 40.1R, 1]
    - [40.1R, 217.6L, 0]
    - [217.6L, 217.5L, 0]
    - [217.5L, 217.4L, 0]
    - [217.4L, 217.3L, 0]
    - [217.3L, 217.2L, 0]
    - [217.2L, 217.1L, 0]
    - [217.1L, 22.0R, 0]
    - [22.0R, 22.1R, 1]
    - [22.1R, 1230.3L, 0]
    - [1230.3L, 1230.2L, 0]
    - [1230.2L, 1230.1L, 0]
    - [1230.1L, 52.0R, 0]
    - [52.0R, 50.1L, 1]
    waypoints:
    - [-54.23, -60.79]
    - [-54.3, -70.79]
    - [-55.39, -80.59]
    - [-64.12, -84.49]
    - [-74.12, -84.48]
    - [-84.12, -84.47]
    - [-94.12, -84.46]
    - [-104.12, -84.45]
    - [-114.04, -83.76]
    - [-120.5, -76.89]
    - [-120.63, -66.89]
    - [-120.72, -56.9]
    - [-120.81, -46.9]
  R4:
    description: Southbound, a right turn at the t junction, a 90 deg right curve, northbound.
    tags: [t_junction, right_turn, curve]
    start: {x: -130.78, y: -105.76, heading_deg: -89.49}
    goal: {x: -184.55, y: -66.8}
    lanes:
    - [51.1L, 51.0L, 1]
    - [51.0L, 1066.3L, 0]
    - [1066.3L, 1066.2L, 0]
    - [1066.2L, 1066.1L, 0]
    - [1066.1L, 42.0R, 0]
    - [42.0R, 42.1R, 1]
    - [42.1R, 412.1R, 1]
    - [412.1R, 412.2R, 1]
    - [412.2R, 412.3R, 1]
    - [412.3R, 412.4R, 1]
    - [412.4R, 412.5R, 1]
    - [412.5R, 412.6R, 1]
    - [412.6R, 412.7R, 1]
    - [412.7R, 43.0R, 1]
    - [43.0R, 43.1R, 1]
    waypoints:
    - [-130.69, -115.76]
    - [-130.6, -125.76]
    - [-130.51, -135.76]
    - [-134.54, -144.02]
    - [-144.53, -144.03]
    - [-154.53, -143.99]
    - [-164.47, -143.22]
    - [-173.51, -139.09]
    - [-180.37, -131.89]
    - [-184.06, -122.66]
    - [-184.54, -112.69]
    - [-184.54, -102.69]
    - [-184.55, -92.69]
    - [-184.55, -82.69]
    - [-184.55, -72.69]
  R5:
    description: Eastbound, a right turn at the cross junction, southbound.
    tags: [cross_junction, right_turn]
    start: {x: -101.98, y: 84.55, heading_deg: -0.09}
    goal: {x: -54.68, y: 35.9}
    lanes:
    - [7.1L, 7.0L, 1]
    - [7.0L, 667.1R, 0]
    - [667.1R, 667.2R, 0]
    - [667.2R, 667.3R, 0]
    - [667.3R, 667.4R, 0]
    - [667.4R, 667.5R, 0]
    - [667.5R, 667.6R, 0]
    - [667.6R, 47.0R, 0]
    - [47.0R, 17.0R, 1]
    waypoints:
    - [-91.98, 84.53]
    - [-81.98, 84.52]
    - [-71.98, 84.5]
    - [-61.98, 84.47]
    - [-55.0, 78.41]
    - [-54.87, 68.41]
    - [-54.81, 58.41]
    - [-54.75, 48.41]
