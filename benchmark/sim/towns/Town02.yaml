# Town02. Coordinates in metres, x east, y north; traffic drives on the right.
# Route comments: planned length, junction movements in order, lane changes the plan needs.
name: Town02
description: >-
  A smaller Town01 (200 x 210 m): one-lane-each-way streets, a north-south street through the
  middle and two staggered cross streets, so every junction is a T; rounded corners.
lane_width: 3.5
sidewalk_width: 2.5
speed_limit: 8.0
traffic:
  vehicles_per_km: [15, 30]
  pedestrians_per_km: [15, 30]

junctions:
  sw_n: {pos: [0, 30], type: link}
  sw_e: {pos: [30, 0], type: link}
  se_w: {pos: [170, 0], type: link}
  se_n: {pos: [200, 30], type: link}
  ne_s: {pos: [200, 180], type: link}
  ne_w: {pos: [170, 210], type: link}
  nw_e: {pos: [30, 210], type: link}
  nw_s: {pos: [0, 180], type: link}
  s: {pos: [100, 0], type: signalised}
  n: {pos: [100, 210], type: signalised}
  c_e: {pos: [100, 75], type: signalised}
  c_w: {pos: [100, 135], type: signalised}
  w: {pos: [0, 135], type: priority, major: [nw_s, sw_n]}
  e: {pos: [200, 75], type: priority, major: [se_n, ne_s]}

roads:
  # outer streets, anticlockwise
  - {start: sw_e, end: s, forward: 1, backward: 1, obstacles: [{kind: parked_car, s: 30, side: forward, lane: -1}]}
  - {start: s, end: se_w, forward: 1, backward: 1}
  - {start: se_w, end: se_n, forward: 1, backward: 1, curvature: 0.0333333}
  - {start: se_n, end: e, forward: 1, backward: 1}
  - {start: e, end: ne_s, forward: 1, backward: 1, obstacles: [{kind: parked_car, s: 50, side: backward, lane: -1}]}
  - {start: ne_s, end: ne_w, forward: 1, backward: 1, curvature: 0.0333333}
  - {start: ne_w, end: n, forward: 1, backward: 1}
  - {start: n, end: nw_e, forward: 1, backward: 1}
  - {start: nw_e, end: nw_s, forward: 1, backward: 1, curvature: 0.0333333}
  - {start: nw_s, end: w, forward: 1, backward: 1}
  - {start: w, end: sw_n, forward: 1, backward: 1, obstacles: [{kind: parked_car, s: 40, side: forward, lane: -1}]}
  - {start: sw_n, end: sw_e, forward: 1, backward: 1, curvature: 0.0333333}
  # middle street and the two cross streets
  - {start: s, end: c_e, forward: 1, backward: 1}
  - {start: c_e, end: c_w, forward: 1, backward: 1}
  - {start: c_w, end: n, forward: 1, backward: 1}
  - {start: w, end: c_w, forward: 1, backward: 1, obstacles: [{kind: parked_car, s: 35, side: backward, lane: -1}]}
  - {start: c_e, end: e, forward: 1, backward: 1}

routes:
  - {name: r0, path: [sw_e, s, se_w, se_n, e, c_e, c_w, w], start_s: 10, end_s: 40}  # 422 m: straight s, left e, right c_e, left c_w
  - {name: r1, path: [n, nw_e, nw_s, w, c_w, c_e, s, se_w], start_s: 10, end_s: 34}  # 413 m: left w, right c_w, straight c_e, left s
