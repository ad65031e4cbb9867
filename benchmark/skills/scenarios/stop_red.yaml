# Stop at a red light: the ego approaches a red light at 4-8 m/s from 20-40 m (front to the stop
# line); it must stand before the line without running the light. Schema: docs/skills.md.
skill: stop_red
rule: stop_red
description: Stop at a red light, approaching at 4-8 m/s from 20-40 m.
groups:
  - name: town05_h1
    count: 8
    base:
      town: Town05
      duration: 15
      ego: {route: [W1, H1, H2], to_line: 30, speed: 6}
      lights: [{junction: H1, state: red, remaining: 25}]
    vary:
      ego.to_line: {uniform: [20, 40]}
      ego.speed: {uniform: [4, 8]}
      weather: [CloudyNoon, WetSunset, SoftRainSunset, MidRainSunset]
  - name: town01_m2
    count: 6
    base:
      town: Town01
      duration: 15
      ego: {route: [m1, m2, m3], to_line: 30, speed: 6}
      lights: [{junction: m2, state: red, remaining: 25}]
    vary:
      ego.to_line: {uniform: [20, 40]}
      ego.speed: {uniform: [4, 8]}
      weather: [WetSunset, CloudyNoon, MidRainSunset]
  - name: town03_a_s
    count: 6
    base:
      town: Town03
      duration: 15
      traffic: 0.5
      ego: {route: [S2, A_S, C], to_line: 30, speed: 6}
      lights: [{junction: A_S, state: red, remaining: 25}]
    vary:
      ego.to_line: {uniform: [20, 40]}
      ego.speed: {uniform: [4, 8]}
      weather: [SoftRainSunset, CloudyNoon]
