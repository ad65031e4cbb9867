# Go on the green: the ego stands at the stop line of a red light that turns green 1-3 s later; it
# must move off (1 m/s) within 3 s of the green, without a collision. Schema: docs/skills.md.
skill: go_green
rule: go_green
description: Standing at the line when the light turns green, move off within 3 s.
groups:
  - name: town05_h1
    count: 8
    base:
      town: Town05
      duration: 8
      ego: {route: [W1, H1, H2], to_line: 1.5, speed: 0}
      lights: [{junction: H1, state: red, remaining: 2}]
    vary:
      lights[0].remaining: {uniform: [1, 3]}
      ego.to_line: {uniform: [1, 2.5]}
      weather: [CloudyNoon, WetSunset, SoftRainSunset, MidRainSunset]
  - name: town01_m2
    count: 6
    base:
      town: Town01
      duration: 8
      ego: {route: [m1, m2, c_low], to_line: 1.5, speed: 0}
      lights: [{junction: m2, state: red, remaining: 2}]
    vary:
      lights[0].remaining: {uniform: [1, 3]}
      ego.to_line: {uniform: [1, 2.5]}
      weather: [WetSunset, CloudyNoon, MidRainSunset]
  - name: town03_a_s
    count: 6
    base:
      town: Town03
      duration: 8
      traffic: 0.5
      ego: {route: [S2, A_S, Q_SE], to_line: 1.5, speed: 0}
      lights: [{junction: A_S, state: red, remaining: 2}]
    vary:
      lights[0].remaining: {uniform: [1, 3]}
      ego.to_line: {uniform: [1, 2.5]}
      weather: [SoftRainSunset, CloudyNoon]
