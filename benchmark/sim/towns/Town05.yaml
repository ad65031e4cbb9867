# Town05. Coordinates in metres, x east, y north; traffic drives on the right.
# Route comments: planned length, junction movements in order, lane changes the plan needs.
name: Town05
description: >-
  The held-out test town (600 x 500 m, after CARLA Town05): a grid of two-lane-each-way streets
  (one lane each way on the y = 0 and y = 375 streets) with signalised 4-way and T-junctions,
  crossed west to east by a three-lane-each-way arterial at 10 m/s; streets reaching the west and
  east edges are dead ends where traffic leaves the town.
lane_width: 3.5
sidewalk_width: 2.5
speed_limit: 8.0
traffic:
  vehicles_per_km: [10, 20]
  pedestrians_per_km: [10, 20]

junctions:
  SW: {pos: [0, 0], type: end}
  B1: {pos: [150, 0], type: signalised}
  B2: {pos: [300, 0], type: signalised}
  B3: {pos: [450, 0], type: signalised}
  SE: {pos: [600, 0], type: end}
  W1: {pos: [0, 125], type: end}
  H1: {pos: [150, 125], type: signalised}
  H2: {pos: [300, 125], type: signalised}
  H3: {pos: [450, 125], type: signalised}
  AW: {pos: [0, 250], type: end}
  G1: {pos: [150, 250], type: signalised}
  G2: {pos: [300, 250], type: signalised}
  G3: {pos: [450, 250], type: signalised}
  AE: {pos: [600, 250], type: end}
  K1: {pos: [150, 375], type: signalised}
  K2: {pos: [300, 375], type: signalised}
  K3: {pos: [450, 375], type: signalised}
  E3: {pos: [600, 375], type: end}
  L1a: {pos: [150, 460], type: link}
  L1b: {pos: [190, 500], type: link}
  T5: {pos: [300, 500], type: signalised}
  L3a: {pos: [410, 500], type: link}
  L3b: {pos: [450, 460], type: link}

roads:
  # arterial, three lanes each way, west to east
  - {start: AW, end: G1, forward: 3, backward: 3, speed_limit: 10}
  - {start: G1, end: G2, forward: 3, backward: 3, speed_limit: 10}
  - {start: G2, end: G3, forward: 3, backward: 3, speed_limit: 10}
  - {start: G3, end: AE, forward: 3, backward: 3, speed_limit: 10}
  # north-south streets, two lanes each way
  - {start: B1, end: H1, forward: 2, backward: 2}
  - {start: H1, end: G1, forward: 2, backward: 2}
  - {start: G1, end: K1, forward: 2, backward: 2}
  - {start: B2, end: H2, forward: 2, backward: 2}
  - {start: H2, end: G2, forward: 2, backward: 2}
  - {start: G2, end: K2, forward: 2, backward: 2}
  - {start: B3, end: H3, forward: 2, backward: 2}
  - {start: H3, end: G3, forward: 2, backward: 2}
  - {start: G3, end: K3, forward: 2, backward: 2}
  - {start: K1, end: L1a, forward: 2, backward: 2}
  - {start: K2, end: T5, forward: 2, backward: 2}
  - {start: K3, end: L3b, forward: 2, backward: 2}
  # north street, two lanes each way, with 40 m curved corners
  - {start: L1a, end: L1b, forward: 2, backward: 2, curvature: -0.025}
  - {start: L1b, end: T5, forward: 2, backward: 2}
  - {start: T5, end: L3a, forward: 2, backward: 2}
  - {start: L3a, end: L3b, forward: 2, backward: 2, curvature: -0.025}
  # y = 125 street, two lanes each way
  - {start: W1, end: H1, forward: 2, backward: 2}
  - {start: H1, end: H2, forward: 2, backward: 2}
  - {start: H2, end: H3, forward: 2, backward: 2}
  # one-lane streets at y = 0 and y = 375
  - {start: SW, end: B1, forward: 1, backward: 1, obstacles: [{kind: parked_car, s: 60, side: forward, lane: -1}]}
  - {start: B1, end: B2, forward: 1, backward: 1}
  - {start: B2, end: B3, forward: 1, backward: 1, obstacles: [{kind: parked_car, s: 70, side: backward, lane: -1}]}
  - {start: B3, end: SE, forward: 1, backward: 1}
  - {start: K1, end: K2, forward: 1, backward: 1, obstacles: [{kind: parked_car, s: 55, side: forward, lane: -1}]}
  - {start: K2, end: K3, forward: 1, backward: 1}
  - {start: K3, end: E3, forward: 1, backward: 1}

routes:
  - {name: r0, path: [W1, H1, G1, G2, K2, T5, L3a, L3b, K3, G3, AE], start_s: 10, end_s: 40}  # 1069 m: left H1, right G1, left G2, straight K2, right T5, straight K3, left G3; 5 lane changes
  - {name: r1, path: [AW, G1, G2, H2, H1, B1, B2, B3, H3], start_s: 10, end_s: 40}  # 1005 m: straight G1, right G2, right H2, left H1, left B1, straight B2, left B3; 1 lane change
  - {name: r2, path: [SE, B3, H3, G3, K3, E3], start_s: 10, end_s: 40}  # 547 m: right B3, straight H3, straight G3, right K3
  - {name: r3, path: [E3, K3, K2, K1, G1, AW], start_s: 10, end_s: 40}  # 605 m: straight K3, straight K2, left K1, right G1; 1 lane change
  - {name: r4, path: [B2, H2, G2, K2, T5, L1b, L1a, K1, G1, H1, W1], start_s: 10, end_s: 40}  # 1035 m: straight H2, straight G2, straight K2, left T5, straight K1, straight G1, right H1; 2 lane changes
  - {name: r5, path: [AE, G3, H3, H2, H1, B1, SW], start_s: 10, end_s: 40}  # 721 m: left G3, right H3, straight H2, left H1, right B1; 3 lane changes
  - {name: r6, path: [SW, B1, H1, H2, G2, G3, K3, K2, K1], start_s: 10, end_s: 40}  # 989 m: left B1, right H1, left H2, right G2, left G3, left K3, straight K2; 5 lane changes
  - {name: r7, path: [L1b, T5, K2, G2, H2, B2, B3, SE], start_s: 10, end_s: 40}  # 787 m: right T5, straight K2, straight G2, straight H2, left B2, straight B3; 1 lane change
  - {name: r8, path: [W1, H1, H2, H3, G3, G2, K2, K1, L1a, L1b, T5], start_s: 10, end_s: 40}  # 1145 m: straight H1, straight H2, left H3, left G3, right G2, left K2, right K1; 4 lane changes
  - {name: r9, path: [AW, G1, K1, K2, K3, G3, AE], start_s: 10, end_s: 40}  # 722 m: left G1, right K1, straight K2, right K3, left G3; 2 lane changes
