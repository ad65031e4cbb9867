# Town01. Coordinates in metres, x east, y north; traffic drives on the right.
# Route comments: planned length, junction movements in order, lane changes the plan needs.
name: Town01
description: >-
  A small town of one-lane-each-way streets on a 400 x 330 m grid where every junction is a T
  (CARLA Town01): a middle street across the town, two streets north of it and one south, a lower-
  west street, rounded corners. Traffic lights at the busier Ts, stop signs on the minor arm of
  the others.
lane_width: 3.5
sidewalk_width: 2.5
speed_limit: 8.0
traffic:
  vehicles_per_km: [15, 30]
  pedestrians_per_km: [15, 30]

junctions:
  sw_n: {pos: [0, 30], type: link}
  sw_e: {pos: [30, 0], type: link}
  se_w: {pos: [370, 0], type: link}
  se_n: {pos: [400, 30], type: link}
  ne_s: {pos: [400, 300], type: link}
  ne_w: {pos: [370, 330], type: link}
  nw_e: {pos: [30, 330], type: link}
  nw_s: {pos: [0, 300], type: link}
  w_low: {pos: [0, 90], type: priority, major: [sw_n, w_mid]}
  w_mid: {pos: [0, 165], type: priority, major: [w_low, nw_s]}
  e_mid: {pos: [400, 165], type: priority, major: [se_n, ne_s]}
  s_mid: {pos: [200, 0], type: priority, major: [sw_e, se_w]}
  c_low: {pos: [200, 90], type: signalised}
  m1: {pos: [100, 165], type: signalised}
  m2: {pos: [200, 165], type: signalised}
  m3: {pos: [300, 165], type: signalised}
  n1: {pos: [100, 330], type: signalised}
  n3: {pos: [300, 330], type: priority, major: [n1, ne_w]}

roads:
  # outer streets, anticlockwise from the south-west corner
  - {start: sw_e, end: s_mid, forward: 1, backward: 1, obstacles: [{kind: parked_car, s: 40, side: forward, lane: -1}, {kind: parked_car, s: 95, side: backward, lane: -1}]}
  - {start: s_mid, end: se_w, forward: 1, backward: 1}
  - {start: se_w, end: se_n, forward: 1, backward: 1, curvature: 0.0333333}
  - {start: se_n, end: e_mid, forward: 1, backward: 1}
  - {start: e_mid, end: ne_s, forward: 1, backward: 1, obstacles: [{kind: parked_car, s: 60, side: forward, lane: -1}]}
  - {start: ne_s, end: ne_w, forward: 1, backward: 1, curvature: 0.0333333}
  - {start: ne_w, end: n3, forward: 1, backward: 1}
  - {start: n3, end: n1, forward: 1, backward: 1, obstacles: [{kind: parked_car, s: 70, side: forward, lane: -1}, {kind: parked_car, s: 120, side: backward, lane: -1}]}
  - {start: n1, end: nw_e, forward: 1, backward: 1}
  - {start: nw_e, end: nw_s, forward: 1, backward: 1, curvature: 0.0333333}
  - {start: nw_s, end: w_mid, forward: 1, backward: 1}
  - {start: w_mid, end: w_low, forward: 1, backward: 1}
  - {start: w_low, end: sw_n, forward: 1, backward: 1}
  - {start: sw_n, end: sw_e, forward: 1, backward: 1, curvature: 0.0333333}
  # middle street (west to east)
  - {start: w_mid, end: m1, forward: 1, backward: 1}
  - {start: m1, end: m2, forward: 1, backward: 1, obstacles: [{kind: parked_car, s: 30, side: backward, lane: -1}]}
  - {start: m2, end: m3, forward: 1, backward: 1}
  - {start: m3, end: e_mid, forward: 1, backward: 1}
  # north-south streets
  - {start: m1, end: n1, forward: 1, backward: 1, obstacles: [{kind: parked_car, s: 50, side: forward, lane: -1}, {kind: barrier, s: 100, side: backward, lane: -1}]}
  - {start: m3, end: n3, forward: 1, backward: 1}
  - {start: s_mid, end: c_low, forward: 1, backward: 1}
  - {start: c_low, end: m2, forward: 1, backward: 1}
  # lower-west street
  - {start: w_low, end: c_low, forward: 1, backward: 1, obstacles: [{kind: parked_car, s: 80, side: forward, lane: -1}, {kind: parked_car, s: 140, side: backward, lane: -1}]}

routes:
  - {name: r0, path: [sw_e, s_mid, c_low, m2, m3, n3, ne_w, ne_s, e_mid], start_s: 10, end_s: 40}  # 726 m: left s_mid, straight c_low, right m2, left m3, right n3
  - {name: r1, path: [e_mid, m3, m2, m1, n1, nw_e, nw_s, w_mid, w_low, c_low], start_s: 10, end_s: 40}  # 814 m: straight m3, straight m2, right m1, left n1, straight w_mid, left w_low
  - {name: r2, path: [w_low, c_low, s_mid, se_w, se_n, e_mid, ne_s], start_s: 10, end_s: 40}  # 666 m: right c_low, left s_mid, straight e_mid
  - {name: r3, path: [n1, m1, m2, c_low, w_low, sw_n, sw_e, s_mid], start_s: 10, end_s: 40}  # 653 m: left m1, right m2, right c_low, left w_low
  - {name: r4, path: [sw_n, w_low, w_mid, m1, m2, m3, e_mid, ne_s], start_s: 10, end_s: 40}  # 564 m: straight w_low, right w_mid, straight m1, straight m2, straight m3, left e_mid
  - {name: r5, path: [ne_w, n3, m3, m2, c_low, s_mid, sw_e], start_s: 10, end_s: 40}  # 519 m: left n3, right m3, left m2, straight c_low, right s_mid
