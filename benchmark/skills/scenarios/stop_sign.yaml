# A stop sign on the ego's arm of a priority junction, approached at 4-8 m/s from 20-40 m: the ego
# must stand before the line (the stop sign criterion's stop), then drive through to the route's
# end. Schema: docs/skills.md.
skill: stop_sign
rule: stop_sign
description: Stop at a stop sign, then go.
groups:
  - name: town01_w_low_right
    count: 6
    base:
      town: Town01
      duration: 40
      ego: {route: [c_low, w_low, w_mid], to_line: 30, speed: 6}
    vary:
      ego.to_line: {uniform: [20, 40]}
      ego.speed: {uniform: [4, 8]}
      weather: [CloudyNoon, WetSunset, SoftRainSunset, MidRainSunset]
  - name: town01_e_mid_left
    count: 5
    base:
      town: Town01
      duration: 40
      ego: {route: [m3, e_mid, ne_s], to_line: 30, speed: 6}
    vary:
      ego.to_line: {uniform: [20, 40]}
      ego.speed: {uniform: [4, 8]}
      weather: [WetSunset, CloudyNoon, MidRainSunset]
  - name: town01_s_mid_left
    count: 5
    base:
      town: Town01
      duration: 40
      traffic: 0.3
      ego: {route: [c_low, s_mid, se_w], to_line: 30, speed: 6}
    vary:
      ego.to_line: {uniform: [20, 40]}
      ego.speed: {uniform: [4, 8]}
      weather: [MidRainSunset, CloudyNoon, SoftRainSunset]
  - name: town03_p_s1_left
    count: 4
    base:
      town: Town03
      duration: 40
      traffic: 0.3
      ego: {route: [Q_SW, P_S1, S2], to_line: 30, speed: 6}
    vary:
      ego.to_line: {uniform: [20, 40]}
      ego.speed: {uniform: [4, 8]}
      weather: [SoftRainSunset, CloudyNoon]
