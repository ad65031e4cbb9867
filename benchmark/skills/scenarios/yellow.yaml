# The light turns yellow as the ego approaches. Where a stop before the line needs 2.5 m/s^2 or
# less, the ego must stop there; where even full braking (6 m/s^2) cannot stop it before the line,
# it must go through without stopping; in between, either passes. Schema: docs/skills.md.
skill: yellow
rule: yellow
description: Stop at a yellow light when it can, go through when it cannot stop before the line.
groups:
  - name: stop_town05_h1
    count: 5
    base:
      town: Town05
      duration: 12
      ego: {route: [W1, H1, H2], to_line: 20, speed: 6}
      lights: [{junction: H1, state: yellow, remaining: 3}]
    vary:
      ego.to_line: {uniform: [15, 30]}
      ego.speed: {uniform: [5, 8]}
      weather: [CloudyNoon, WetSunset, SoftRainSunset, MidRainSunset]
  - name: go_town05_h1
    count: 5
    base:
      town: Town05
      duration: 6
      ego: {route: [W1, H1, H2], to_line: 2, speed: 7}
      lights: [{junction: H1, state: yellow, remaining: 3}]
    vary:
      ego.to_line: {uniform: [0.5, 3]}
      ego.speed: {uniform: [6.5, 8]}
      weather: [WetSunset, CloudyNoon, MidRainSunset, SoftRainSunset]
  - name: stop_town01_m2
    count: 5
    base:
      town: Town01
      duration: 12
      ego: {route: [m1, m2, m3], to_line: 20, speed: 6}
      lights: [{junction: m2, state: yellow, remaining: 3}]
    vary:
      ego.to_line: {uniform: [15, 30]}
      ego.speed: {uniform: [5, 8]}
      weather: [MidRainSunset, CloudyNoon, WetSunset]
  - name: go_town03_a_s
    count: 5
    base:
      town: Town03
      duration: 6
      traffic: 0.5
      ego: {route: [S2, A_S, C], to_line: 2, speed: 7}
      lights: [{junction: A_S, state: yellow, remaining: 3}]
    vary:
      ego.to_line: {uniform: [0.5, 3]}
      ego.speed: {uniform: [6.5, 8]}
      weather: [SoftRainSunset, CloudyNoon]
