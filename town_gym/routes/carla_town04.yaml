# CarlaTown04 (held-out town): routes R0-R5, read and checked against the town by
# town_gym.routes.load_routes (rules: docs/routes.md). Metres and degrees, heading
# counter-clockwise from east. lanes: highway-env (from, to, index) ids, each starting
# where the previous one ends. waypoints: the lanes' centre line every 10 m from
# start to goal, for reading; after editing lanes, start or goal, refresh them with
#   python -m town_gym.routes --write-waypoints CarlaTown04
town: CarlaTown04
routes:
  R0:
    description: Southbound, a left turn at the cross junction, a right turn at the cross junction, southbound.
    tags: [cross_junction, left_turn, right_turn]
    start: {x: 201.17, y: 282.0, heading_deg: -91.31}
    goal: {x: 255.04, y: 207.52}
    lanes:
    - [16.0R, 16.1R, 0]
    - [16.1R, 743.2L, 0]
    - [743.2L, 743.1L, 0]
    - [743.1L, 27.1L, 0]
    - [27.1L, 27.0L, 0]
    - [27.0L, 54.1L, 0]
    - [54.1L, 29.1L, 0]
    - [29.1L, 29.0L, 0]
    waypoints:
    - [200.94, 272.0]
    - [200.71, 262.01]
    - [201.24, 252.09]
    - [208.78, 246.15]
    - [218.77, 245.96]
    - [228.77, 246.03]
    - [238.77, 246.1]
    - [248.75, 245.95]
    - [255.11, 239.12]
    - [255.11, 229.12]
    - [255.08, 219.12]
  R1:
    description: Southbound, a right turn at the cross junction, a left turn at the cross junction, southbound.
    tags: [cross_junction, right_turn, left_turn]
    start: {x: 255.27, y: 279.7, heading_deg: -90.18}
    goal: {x: 199.42, y: 205.9}
    lanes:
    - [30.1L, 30.0L, 0]
    - [30.0L, 84.1L, 0]
    - [84.1L, 27.0R, 0]
    - [27.0R, 27.1R, 0]
    - [27.1R, 17.0R, 0]
    - [17.0R, 17.1R, 0]
    waypoints:
    - [255.24, 269.7]
    - [255.2, 259.7]
    - [251.74, 250.99]
    - [241.98, 249.62]
    - [231.98, 249.55]
    - [221.98, 249.48]
    - [211.98, 249.41]
    - [202.97, 245.86]
    - [200.13, 236.57]
    - [199.9, 226.57]
    - [199.67, 216.58]
  R2:
    description: Westbound, a left turn at the cross junction, a 90 deg left curve, eastbound.
    tags: [cross_junction, left_turn, curve]
    start: {x: 230.7, y: 172.84, heading_deg: 179.67}
    goal: {x: 286.69, y: 118.36}
    lanes:
    - [10.1L, 10.0L, 0]
    - [10.0L, 978.1R, 0]
    - [978.1R, 18.0R, 0]
    - [18.0R, 18.1R, 0]
    - [18.1R, 913.8L, 0]
    - [913.8L, 913.7L, 0]
    - [913.7L, 913.6L, 0]
    - [913.6L, 913.5L, 0]
    - [913.5L, 913.4L, 0]
    - [913.4L, 913.3L, 0]
    - [913.3L, 913.2L, 0]
    - [913.2L, 913.1L, 0]
    - [913.1L, 19.0R, 0]
    - [19.0R, 19.1R, 0]
    waypoints:
    - [220.7, 172.9]
    - [210.7, 172.96]
    - [201.31, 170.02]
    - [198.41, 160.91]
    - [199.52, 150.99]
    - [202.63, 141.5]
    - [207.61, 132.85]
    - [214.6, 125.75]
    - [223.39, 121.07]
    - [233.18, 119.23]
    - [243.18, 119.07]
    - [253.18, 118.9]
    - [263.18, 118.74]
    - [273.18, 118.58]
  R3:
    description: Southbound, a right turn at the T junction, a 91 deg right curve, northbound.
    tags: [highway, t_junction, right_turn, curve]
    start: {x: 381.21, y: 94.99, heading_deg: -90.6}
    goal: {x: 314.3, y: 147.73}
    lanes:
    - [36.0R, 36.1R, 3]
    - [36.1R, 5.1L, 0]
    - [5.1L, 5.0L, 0]
    - [5.0L, 441.8L, 0]
    - [441.8L, 441.7L, 0]
    - [441.7L, 441.6L, 0]
    - [441.6L, 441.5L, 0]
    - [441.5L, 441.4L, 0]
    - [441.4L, 441.2L, 0]
    - [441.2L, 441.1L, 0]
    - [441.1L, 4.1L, 0]
    - [4.1L, 4.0L, 0]
    waypoints:
    - [381.11, 84.99]
    - [381.02, 74.99]
    - [375.17, 68.68]
    - [365.17, 68.55]
    - [355.17, 68.42]
    - [345.18, 68.15]
    - [335.18, 67.75]
    - [325.28, 68.42]
    - [317.24, 74.12]
    - [313.77, 83.34]
    - [313.81, 93.34]
    - [313.9, 103.34]
    - [313.99, 113.34]
    - [314.08, 123.34]
    - [314.17, 133.33]
  R4:
    description: Eastbound, a right turn at the T junction, a left turn at the cross junction, a right turn at the T junction, southbound.
    tags: [highway, t_junction, right_turn, cross_junction, left_turn]
    start: {x: 167.34, y: 364.58, heading_deg: -0.5}
    goal: {x: 255.24, y: 272.28}
    lanes:
    - [42.0R, 42.1R, 3]
    - [42.1R, 15.0R, 0]
    - [15.0R, 15.1R, 0]
    - [15.1R, 118.6L, 0]
    - [118.6L, 118.5L, 0]
    - [118.5L, 118.4L, 0]
    - [118.4L, 118.3L, 0]
    - [118.3L, 118.2L, 0]
    - [118.2L, 118.1L, 0]
    - [118.1L, 0.0R, 0]
    - [0.0R, 0.1R, 0]
    - [0.1R, 308.1R, 0]
    - [308.1R, 30.1L, 0]
    - [30.1L, 30.0L, 0]
    waypoints:
    - [177.34, 364.49]
    - [187.34, 364.41]
    - [197.34, 364.34]
    - [202.91, 357.96]
    - [202.68, 347.97]
    - [202.45, 337.97]
    - [202.22, 327.97]
    - [201.99, 317.97]
    - [205.22, 308.97]
    - [215.01, 307.84]
    - [225.01, 307.74]
    - [235.01, 307.64]
    - [245.0, 307.53]
    - [254.37, 305.62]
    - [255.32, 295.84]
    - [255.29, 285.84]
  R5:
    description: Southbound, a right turn at the cross junction, a right turn at the cross junction, northbound.
    tags: [cross_junction, right_turn]
    start: {x: 255.08, y: 217.86, heading_deg: -90.18}
    goal: {x: 203.03, y: 210.52}
    lanes:
    - [29.1L, 29.0L, 0]
    - [29.0L, 10.1L, 0]
    - [10.1L, 10.0L, 0]
    - [10.0L, 17.1L, 0]
    - [17.1L, 17.0L, 0]
    waypoints:
    - [255.04, 207.86]
    - [255.01, 197.86]
    - [254.98, 187.86]
    - [254.55, 177.91]
    - [246.75, 172.75]
    - [236.75, 172.81]
    - [226.75, 172.87]
    - [216.75, 172.92]
    - [206.87, 173.78]
    - [202.37, 181.64]
    - [202.6, 191.64]
    - [202.82, 201.64]
