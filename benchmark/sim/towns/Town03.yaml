# Town03. Coordinates in metres, x east, y north; traffic drives on the right.
# Route comments: planned length, junction movements in order, lane changes the plan needs.
name: Town03
description: >-
  The most complex town (500 x 500 m, after CARLA Town03): a two-lane-each-way perimeter road with
  curved corners, a two-lane-each-way inner ring (its north-east quarter a curve round the centre)
  with signalised 4-way junctions, two-lane connectors from the inner ring's corners to the
  perimeter at priority T-junctions, and one-lane radial streets from signalised T-junctions on
  the perimeter through the inner ring to a roundabout in the centre.
lane_width: 3.5
sidewalk_width: 2.5
speed_limit: 8.0
traffic:
  vehicles_per_km: [8, 20]
  pedestrians_per_km: [8, 20]

junctions:
  C: {pos: [250, 250], type: roundabout, radius: 14}  # central roundabout
  A_S: {pos: [250, 120], type: signalised}
  A_N: {pos: [250, 380], type: signalised}
  A_W: {pos: [120, 250], type: signalised}
  A_E: {pos: [380, 250], type: signalised}
  Q_SW: {pos: [120, 120], type: signalised}
  Q_SE: {pos: [380, 120], type: signalised}
  Q_NW: {pos: [120, 380], type: signalised}
  S2: {pos: [250, 0], type: signalised}
  N2: {pos: [250, 500], type: signalised}
  W2: {pos: [0, 250], type: signalised}
  E2: {pos: [500, 250], type: signalised}
  P_S1: {pos: [120, 0], type: priority, major: [P_W1, S2]}
  P_S3: {pos: [380, 0], type: priority, major: [S2, P_E1]}
  P_E1: {pos: [500, 120], type: priority, major: [P_S3, E2]}
  P_E3: {pos: [500, 380], type: link}
  P_N3: {pos: [380, 500], type: link}
  P_N1: {pos: [120, 500], type: priority, major: [N2, P_W3]}
  P_W3: {pos: [0, 380], type: priority, major: [P_N1, W2]}
  P_W1: {pos: [0, 120], type: priority, major: [W2, P_S1]}

roads:
  # radial streets, one lane each way, from the perimeter through the inner ring to the roundabout
  - {start: S2, end: A_S, forward: 1, backward: 1}
  - {start: A_S, end: C, forward: 1, backward: 1}
  - {start: C, end: A_N, forward: 1, backward: 1}
  - {start: A_N, end: N2, forward: 1, backward: 1, obstacles: [{kind: parked_car, s: 50, side: forward, lane: -1}]}
  - {start: W2, end: A_W, forward: 1, backward: 1, obstacles: [{kind: parked_car, s: 60, side: backward, lane: -1}]}
  - {start: A_W, end: C, forward: 1, backward: 1}
  - {start: C, end: A_E, forward: 1, backward: 1}
  - {start: A_E, end: E2, forward: 1, backward: 1}
  # inner ring, two lanes each way; its north-east quarter is an arc round the roundabout
  - {start: Q_SW, end: A_S, forward: 2, backward: 2}
  - {start: A_S, end: Q_SE, forward: 2, backward: 2}
  - {start: Q_SE, end: A_E, forward: 2, backward: 2, obstacles: [{kind: parked_car, s: 60, side: backward, lane: -1}]}
  - {start: A_E, end: A_N, forward: 2, backward: 2, curvature: 0.0076923}  # quarter circle of 130 m round C
  - {start: A_N, end: Q_NW, forward: 2, backward: 2}
  - {start: Q_NW, end: A_W, forward: 2, backward: 2}
  - {start: A_W, end: Q_SW, forward: 2, backward: 2}
  # two-lane connectors from the inner ring's corners to the perimeter
  - {start: Q_SW, end: P_S1, forward: 2, backward: 2}
  - {start: Q_SW, end: P_W1, forward: 2, backward: 2, obstacles: [{kind: parked_car, s: 45, side: backward, lane: -1}]}
  - {start: Q_SE, end: P_S3, forward: 2, backward: 2, curvature: 0.004}  # gentle bend
  - {start: Q_SE, end: P_E1, forward: 2, backward: 2}
  - {start: Q_NW, end: P_N1, forward: 2, backward: 2}
  - {start: Q_NW, end: P_W3, forward: 2, backward: 2, curvature: -0.004}  # gentle bend
  # perimeter road, two lanes each way, anticlockwise, with 120 m curved corners
  - {start: P_S1, end: S2, forward: 2, backward: 2, speed_limit: 10}
  - {start: S2, end: P_S3, forward: 2, backward: 2, speed_limit: 10}
  - {start: P_S3, end: P_E1, forward: 2, backward: 2, speed_limit: 10, curvature: 0.0083333}
  - {start: P_E1, end: E2, forward: 2, backward: 2, speed_limit: 10}
  - {start: E2, end: P_E3, forward: 2, backward: 2, speed_limit: 10}
  - {start: P_E3, end: P_N3, forward: 2, backward: 2, speed_limit: 10, curvature: 0.0083333}
  - {start: P_N3, end: N2, forward: 2, backward: 2, speed_limit: 10}
  - {start: N2, end: P_N1, forward: 2, backward: 2, speed_limit: 10}
  - {start: P_N1, end: P_W3, forward: 2, backward: 2, speed_limit: 10, curvature: 0.0083333}
  - {start: P_W3, end: W2, forward: 2, backward: 2, speed_limit: 10}
  - {start: W2, end: P_W1, forward: 2, backward: 2, speed_limit: 10}
  - {start: P_W1, end: P_S1, forward: 2, backward: 2, speed_limit: 10, curvature: 0.0083333}

routes:
  - {name: r0, path: [S2, A_S, C, A_N, N2, P_N1], start_s: 10, end_s: 40}  # 538 m: straight A_S, roundabout C straight, straight A_N, left N2
  - {name: r1, path: [W2, A_W, C, A_E, E2, P_E1], start_s: 10, end_s: 40}  # 530 m: straight A_W, roundabout C straight, straight A_E, right E2
  - {name: r2, path: [P_S1, S2, A_S, Q_SE, P_E1, E2], start_s: 10, end_s: 40}  # 515 m: left S2, right A_S, straight Q_SE, left P_E1; 1 lane change
  - {name: r3, path: [E2, A_E, C, A_S, Q_SW, P_W1], start_s: 10, end_s: 40}  # 562 m: straight A_E, roundabout C left, right A_S, straight Q_SW
  - {name: r4, path: [N2, A_N, Q_NW, A_W, C, A_E, Q_SE], start_s: 10, end_s: 40}  # 655 m: right A_N, left Q_NW, left A_W, roundabout C straight, right A_E; 1 lane change
  - {name: r5, path: [P_W1, Q_SW, A_S, C, A_W, W2], start_s: 10, end_s: 40}  # 573 m: straight Q_SW, left A_S, roundabout C left, straight A_W; 1 lane change
  - {name: r6, path: [Q_SE, A_E, A_N, N2, P_N3, P_E3, E2], start_s: 10, end_s: 40}  # 769 m: straight A_E, right A_N, right N2
  - {name: r7, path: [W2, P_W3, P_N1, N2, A_N, C, A_S, S2], start_s: 10, end_s: 40}  # 850 m: straight P_W3, straight P_N1, right N2, straight A_N, roundabout C straight, straight A_S
  - {name: r8, path: [S2, P_S3, Q_SE, A_E, E2], start_s: 10, end_s: 40}  # 397 m: left P_S3, straight Q_SE, right A_E; 1 lane change
  - {name: r9, path: [W2, A_W, Q_NW, A_N, C, A_E, E2], start_s: 10, end_s: 40}  # 677 m: left A_W, right Q_NW, right A_N, roundabout C left, straight A_E; 1 lane change
  - {name: r10, path: [P_E1, Q_SE, A_S, S2, P_S1, P_W1, Q_SW], start_s: 10, end_s: 40}  # 684 m: straight Q_SE, left A_S, right S2, straight P_S1, right P_W1; 1 lane change
  - {name: r11, path: [N2, A_N, C, A_W, Q_SW, P_S1], start_s: 10, end_s: 40}  # 529 m: straight A_N, roundabout C right, left A_W, straight Q_SW; 1 lane change
  - {name: r12, path: [Q_SW, A_W, C, A_N, Q_NW, P_W3, W2], start_s: 10, end_s: 40}  # 691 m: right A_W, roundabout C left, left A_N, straight Q_NW, left P_W3; 2 lane changes
  - {name: r13, path: [E2, P_E3, P_N3, N2, A_N, Q_NW, A_W, W2], start_s: 10, end_s: 40}  # 848 m: left N2, right A_N, left Q_NW, right A_W; 3 lane changes
  - {name: r14, path: [P_S1, Q_SW, A_W, C, A_S, Q_SE, P_S3], start_s: 10, end_s: 40}  # 630 m: straight Q_SW, right A_W, roundabout C right, left A_S, right Q_SE; 1 lane change
  - {name: r15, path: [S2, A_S, Q_SW, P_W1, W2, A_W, C, A_E], start_s: 10, end_s: 40}  # 773 m: left A_S, straight Q_SW, right P_W1, right W2, straight A_W, roundabout C straight; 1 lane change
  - {name: r16, path: [N2, P_N3, P_E3, E2, A_E, C, A_S, S2], start_s: 10, end_s: 40}  # 872 m: right E2, straight A_E, roundabout C left, straight A_S
  - {name: r17, path: [Q_NW, A_N, A_E, Q_SE, A_S, Q_SW], start_s: 10, end_s: 40}  # 602 m: straight A_N, straight A_E, right Q_SE, straight A_S
  - {name: r18, path: [P_W1, W2, A_W, Q_NW, P_N1, N2, A_N], start_s: 10, end_s: 40}  # 623 m: right W2, left A_W, straight Q_NW, right P_N1, right N2; 1 lane change
  - {name: r19, path: [S2, A_S, C, A_E, Q_SE, P_E1], start_s: 10, end_s: 40}  # 518 m: straight A_S, roundabout C right, right A_E, left Q_SE; 1 lane change
