# Town06. Coordinates in metres, x east, y north; traffic drives on the right.
# Route comments: planned length, junction movements in order, lane changes the plan needs.
name: Town06
description: >-
  Long multi-lane roads (after CARLA Town06): two parallel 1.2 km roads, three lanes each way at
  11 m/s, joined by 120 m hairpin curves at both ends; on each road one direction narrows to two
  lanes for 200 m (lane-count changes at link junctions), and signalised and priority junctions
  join a two-lane connector between the roads and side roads that leave the town. Sidewalks along
  the stretches with junctions.
lane_width: 3.5
sidewalk_width: 2.5
speed_limit: 11.0
traffic:
  vehicles_per_km: [8, 16]
  pedestrians_per_km: [4, 12]

junctions:
  sw: {pos: [0, 0], type: link}
  w_mid: {pos: [-120, 120], type: link}
  nw: {pos: [0, 240], type: link}
  se: {pos: [1200, 0], type: link}
  e_mid: {pos: [1320, 120], type: link}
  ne: {pos: [1200, 240], type: link}
  s_a: {pos: [300, 0], type: link}  # eastbound 3 -> 2 lanes
  s_b: {pos: [500, 0], type: link}  # eastbound 2 -> 3 lanes
  n_a: {pos: [850, 240], type: link}  # westbound 2 -> 3 lanes
  n_b: {pos: [1050, 240], type: link}  # westbound 3 -> 2 lanes
  s3: {pos: [700, 0], type: signalised}
  n2: {pos: [700, 240], type: signalised}
  s4: {pos: [950, 0], type: priority, major: [s3, se]}
  n1: {pos: [300, 240], type: priority, major: [nw, n_m]}
  n_m: {pos: [500, 240], type: signalised}
  x_s3: {pos: [700, -180], type: end}
  x_s4: {pos: [950, -180], type: end}
  x_n1: {pos: [300, 420], type: end}
  x_nm: {pos: [500, 420], type: end}
  x_n2: {pos: [700, 420], type: end}

roads:
  # south road, west to east (eastbound narrows to two lanes between s_a and s_b)
  - {start: sw, end: s_a, forward: 3, backward: 3, sidewalks: false}
  - {start: s_a, end: s_b, forward: 2, backward: 3, sidewalks: false}  # eastbound narrows to two lanes
  - {start: s_b, end: s3, forward: 3, backward: 3}
  - {start: s3, end: s4, forward: 3, backward: 3, obstacles: [{kind: parked_car, s: 120, side: forward, lane: -1}]}
  - {start: s4, end: se, forward: 3, backward: 3}
  # north road, west to east (westbound narrows to two lanes between n_b and n_a)
  - {start: nw, end: n1, forward: 3, backward: 3}
  - {start: n1, end: n_m, forward: 3, backward: 3}
  - {start: n_m, end: n2, forward: 3, backward: 3, obstacles: [{kind: parked_car, s: 90, side: backward, lane: -1}]}
  - {start: n2, end: n_a, forward: 3, backward: 3}
  - {start: n_a, end: n_b, forward: 3, backward: 2, sidewalks: false}  # westbound narrows to two lanes
  - {start: n_b, end: ne, forward: 3, backward: 3, sidewalks: false}
  # hairpin curves of 120 m radius
  - {start: sw, end: w_mid, forward: 3, backward: 3, curvature: -0.0083333, sidewalks: false}
  - {start: w_mid, end: nw, forward: 3, backward: 3, curvature: -0.0083333, sidewalks: false}
  - {start: se, end: e_mid, forward: 3, backward: 3, curvature: 0.0083333, sidewalks: false}
  - {start: e_mid, end: ne, forward: 3, backward: 3, curvature: 0.0083333, sidewalks: false}
  # connector and side roads (with sidewalks)
  - {start: s3, end: n2, forward: 2, backward: 2, speed_limit: 9, obstacles: [{kind: parked_car, s: 60, side: forward, lane: -1}, {kind: parked_car, s: 150, side: backward, lane: -1}]}
  - {start: s3, end: x_s3, forward: 2, backward: 2, speed_limit: 9}
  - {start: s4, end: x_s4, forward: 1, backward: 1, speed_limit: 8, obstacles: [{kind: parked_car, s: 80, side: backward, lane: -1}]}
  - {start: n1, end: x_n1, forward: 1, backward: 1, speed_limit: 8}
  - {start: n_m, end: x_nm, forward: 1, backward: 1, speed_limit: 8}
  - {start: n2, end: x_n2, forward: 2, backward: 2, speed_limit: 9}

routes:
  - {name: r0, path: [x_s3, s3, s4, se, e_mid, ne, n_b, n_a, n2, x_n2], start_s: 10, end_s: 40}  # 1598 m: right s3, straight s4, right n2
  - {name: r1, path: [w_mid, sw, s_a, s_b, s3, n2, n_m, n1, x_n1], start_s: 10, end_s: 40}  # 1578 m: left s3, left n2, straight n_m, right n1; 4 lane changes
  - {name: r2, path: [x_n1, n1, nw, w_mid, sw, s_a, s_b, s3, s4, x_s4], start_s: 10, end_s: 40}  # 1855 m: right n1, straight s3, right s4
  - {name: r3, path: [x_s4, s4, s3, s_b, s_a, sw, w_mid, nw, n1, n_m, x_nm], start_s: 10, end_s: 40}  # 2032 m: left s4, straight s3, straight n1, left n_m; 4 lane changes
  - {name: r4, path: [n2, n_a, n_b, ne, e_mid, se, s4, s3, x_s3], start_s: 10, end_s: 40}  # 1382 m: straight s4, left s3; 2 lane changes
  - {name: r5, path: [x_n2, n2, s3, s_b, s_a, sw, w_mid], start_s: 10, end_s: 40}  # 1134 m: straight n2, right s3
