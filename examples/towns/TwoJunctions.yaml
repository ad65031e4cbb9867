# A small town for authors (docs/towns.md): a signalised crossroads A and a priority T-junction B
# joined by a two-lane avenue, six dead ends where traffic leaves the town, four routes.
name: TwoJunctions
description: a signalised crossroads and a priority T-junction on a two-lane avenue
speed_limit: 8.0  # m/s, where a road sets none
traffic: {vehicles_per_km: [10.0, 20.0], pedestrians_per_km: [10.0, 20.0]}
junctions:
  A: {pos: [0, 0], type: signalised, green: 18.0}
  B: {pos: [220, 0], type: priority, major: [A, E]}  # the avenue has way; the road from N2 gets a stop sign
  W: {pos: [-150, 0], type: end}
  N: {pos: [0, 130], type: end}
  S: {pos: [0, -130], type: end}
  E: {pos: [370, 0], type: end}
  N2: {pos: [220, 140], type: end}
roads:
  - {start: W, end: A}
  - {start: A, end: N}
  - {start: S, end: A}
  - start: A
    end: B
    forward: 2
    backward: 2
    speed_limit: 10.0
    obstacles: [{kind: parked_car, s: 60.0, side: forward}]  # on the kerb strip (lane -1)
  - {start: B, end: E}
  - {start: B, end: N2, curvature: 0.004}  # bends left; at most 2 / (distance between its junctions)
routes:
  - {name: avenue, path: [W, A, B, E]}
  - {name: north, path: [S, A, N]}
  - {name: up_the_hill, path: [E, B, N2], start_s: 20.0, end_s: 40.0}
  - {name: back_west, path: [N2, B, A, W]}
