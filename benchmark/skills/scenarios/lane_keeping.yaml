# The towns' tightest curves at cruise speed: Town01's and Town02's 30 m corners and Town05's 40 m
# corners, both ways, entered at 6-8 m/s: never outside the lanes or in a wrong lane, a mean speed
# of 4 m/s or more, out by the route's end. Schema: docs/skills.md.
skill: lane_keeping
rule: lane_keeping
description: Through the towns' tightest curves at cruise speed, inside the lane.
groups:
  - name: town01_corners
    count: 8
    base:
      town: Town01
      duration: 35
      ego: {route: [s_mid, se_w, se_n, e_mid], to_line: 20, speed: 6, end: 10}
    vary:
      ego.route: [[s_mid, se_w, se_n, e_mid], [e_mid, se_n, se_w, s_mid], [e_mid, ne_s, ne_w, n3],
                  [n3, ne_w, ne_s, e_mid], [n1, nw_e, nw_s, w_mid], [w_mid, nw_s, nw_e, n1],
                  [w_low, sw_n, sw_e, s_mid], [s_mid, sw_e, sw_n, w_low]]
      ego.to_line: {uniform: [10, 25]}
      ego.speed: {uniform: [6, 8]}
      weather: [CloudyNoon, WetSunset, SoftRainSunset]
  - name: town02_corners
    count: 6
    base:
      town: Town02
      duration: 35
      ego: {route: [s, se_w, se_n, e], to_line: 20, speed: 6, end: 10}
    vary:
      ego.route: [[s, se_w, se_n, e], [e, se_n, se_w, s], [e, ne_s, ne_w, n], [n, ne_w, ne_s, e],
                  [n, nw_e, nw_s, w], [w, sw_n, sw_e, s]]
      ego.to_line: {uniform: [10, 25]}
      ego.speed: {uniform: [6, 8]}
      weather: [MidRainSunset, CloudyNoon]
  - name: town05_corners
    count: 6
    base:
      town: Town05
      duration: 35
      traffic: 0.3
      ego: {route: [K1, L1a, L1b, T5], to_line: 20, speed: 6, end: 10}
    vary:
      ego.route: [[K1, L1a, L1b, T5], [T5, L1b, L1a, K1], [T5, L3a, L3b, K3], [K3, L3b, L3a, T5]]
      ego.to_line: {uniform: [10, 25]}
      ego.speed: {uniform: [6, 8]}
      weather: [WetSunset, SoftRainSunset, MidRainSunset]
