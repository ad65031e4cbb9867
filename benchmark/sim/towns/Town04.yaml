# Town04. Coordinates in metres, x east, y north; traffic drives on the right.
# Route comments: planned length, junction movements in order, lane changes the plan needs.
name: Town04
description: >-
  A highway loop (600 x 400 m, two lanes each way, 12 m/s, 80 m curved corners) round a small town
  of one-lane streets with traffic lights. Ramps leave the loop at priority T-junctions (the loop
  is the major road): one-way off- and on-ramps on the south and north sides, two-way ramps on the
  west and east sides.
lane_width: 3.5
sidewalk_width: 2.5
speed_limit: 8.0
traffic:
  vehicles_per_km: [8, 16]
  pedestrians_per_km: [4, 12]

junctions:
  sw_n: {pos: [0, 80], type: link}
  sw_e: {pos: [80, 0], type: link}
  se_w: {pos: [520, 0], type: link}
  se_n: {pos: [600, 80], type: link}
  ne_s: {pos: [600, 320], type: link}
  ne_w: {pos: [520, 400], type: link}
  nw_e: {pos: [80, 400], type: link}
  nw_s: {pos: [0, 320], type: link}
  b_off: {pos: [250, 0], type: priority, major: [sw_e, b_on], crosswalks: false}  # south off-ramp
  b_on: {pos: [350, 0], type: priority, major: [b_off, se_w], crosswalks: false}  # south on-ramp
  t_off: {pos: [350, 400], type: priority, major: [ne_w, t_on], crosswalks: false}  # north off-ramp
  t_on: {pos: [250, 400], type: priority, major: [t_off, nw_e], crosswalks: false}  # north on-ramp
  w_ramp: {pos: [0, 200], type: priority, major: [nw_s, sw_n], crosswalks: false}  # west ramp
  e_ramp: {pos: [600, 200], type: priority, major: [se_n, ne_s], crosswalks: false}  # east ramp
  A1: {pos: [250, 120], type: signalised}
  A2: {pos: [350, 120], type: signalised}
  C1: {pos: [250, 200], type: signalised}
  C2: {pos: [350, 200], type: signalised}
  B1: {pos: [250, 280], type: signalised}
  B2: {pos: [350, 280], type: signalised}

roads:
  # highway loop, two lanes each way, anticlockwise from the south-west corner
  - {start: sw_e, end: b_off, forward: 2, backward: 2, speed_limit: 12, sidewalks: false}
  - {start: b_off, end: b_on, forward: 2, backward: 2, speed_limit: 12, sidewalks: false}
  - {start: b_on, end: se_w, forward: 2, backward: 2, speed_limit: 12, sidewalks: false}
  - {start: se_w, end: se_n, forward: 2, backward: 2, speed_limit: 12, curvature: 0.0125, sidewalks: false}
  - {start: se_n, end: e_ramp, forward: 2, backward: 2, speed_limit: 12, sidewalks: false}
  - {start: e_ramp, end: ne_s, forward: 2, backward: 2, speed_limit: 12, sidewalks: false}
  - {start: ne_s, end: ne_w, forward: 2, backward: 2, speed_limit: 12, curvature: 0.0125, sidewalks: false}
  - {start: ne_w, end: t_off, forward: 2, backward: 2, speed_limit: 12, sidewalks: false}
  - {start: t_off, end: t_on, forward: 2, backward: 2, speed_limit: 12, sidewalks: false}
  - {start: t_on, end: nw_e, forward: 2, backward: 2, speed_limit: 12, sidewalks: false}
  - {start: nw_e, end: nw_s, forward: 2, backward: 2, speed_limit: 12, curvature: 0.0125, sidewalks: false}
  - {start: nw_s, end: w_ramp, forward: 2, backward: 2, speed_limit: 12, sidewalks: false}
  - {start: w_ramp, end: sw_n, forward: 2, backward: 2, speed_limit: 12, sidewalks: false}
  - {start: sw_n, end: sw_e, forward: 2, backward: 2, speed_limit: 12, curvature: 0.0125, sidewalks: false}
  # ramps: one-way on the south and north sides, two-way on the west and east; a footpath runs beside each ramp as far as the loop (no crosswalks at the loop junctions)
  - {start: b_off, end: A1, forward: 1, backward: 0, speed_limit: 10}
  - {start: A2, end: b_on, forward: 1, backward: 0, speed_limit: 10}
  - {start: t_off, end: B2, forward: 1, backward: 0, speed_limit: 10}
  - {start: B1, end: t_on, forward: 1, backward: 0, speed_limit: 10}
  - {start: w_ramp, end: C1, forward: 1, backward: 1, speed_limit: 10}
  - {start: e_ramp, end: C2, forward: 1, backward: 1, speed_limit: 10}
  # town streets, one lane each way
  - {start: A1, end: A2, forward: 1, backward: 1, obstacles: [{kind: parked_car, s: 40, side: forward, lane: -1}]}
  - {start: A1, end: C1, forward: 1, backward: 1}
  - {start: A2, end: C2, forward: 1, backward: 1}
  - {start: C1, end: C2, forward: 1, backward: 1, obstacles: [{kind: parked_car, s: 35, side: backward, lane: -1}]}
  - {start: C1, end: B1, forward: 1, backward: 1}
  - {start: C2, end: B2, forward: 1, backward: 1}
  - {start: B1, end: B2, forward: 1, backward: 1, obstacles: [{kind: parked_car, s: 50, side: backward, lane: -1}]}

routes:
  - {name: r0, path: [w_ramp, sw_n, sw_e, b_off, b_on, se_w, se_n, e_ramp, ne_s, ne_w, t_off, B2], start_s: 10, end_s: 40}  # 1400 m: straight b_off, straight b_on, straight e_ramp, left t_off; 1 lane change
  - {name: r1, path: [A2, b_on, se_w, se_n, e_ramp, C2, C1, B1, t_on, nw_e], start_s: 10, end_s: 40}  # 1114 m: left b_on, left e_ramp, straight C2, right C1, straight B1, left t_on; 2 lane changes
  - {name: r2, path: [nw_e, t_on, t_off, ne_w, ne_s, e_ramp, se_n, se_w, b_on, b_off, A1], start_s: 10, end_s: 40}  # 1217 m: straight t_on, straight t_off, straight e_ramp, straight b_on, right b_off
  - {name: r3, path: [sw_e, b_off, A1, C1, B1, B2, C2, e_ramp, se_n, se_w], start_s: 10, end_s: 40}  # 997 m: left b_off, straight A1, straight C1, right B1, right B2, left C2, right e_ramp
  - {name: r4, path: [nw_s, w_ramp, C1, A1, A2, b_on, se_w, se_n], start_s: 10, end_s: 40}  # 850 m: left w_ramp, right C1, left A1, right A2, left b_on; 1 lane change
  - {name: r5, path: [e_ramp, C2, C1, w_ramp, sw_n, sw_e, b_off, b_on, se_w], start_s: 10, end_s: 40}  # 1154 m: straight C2, straight C1, left w_ramp, straight b_off, straight b_on; 1 lane change
