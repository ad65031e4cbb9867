# A left turn on the green across oncoming traffic, which goes straight on and has the right of
# way: no collision, never standing 5 s inside the junction, out by the route's exit.
# Schema: docs/skills.md.
skill: turn_left
rule: turn
description: Turn left across oncoming traffic on a green light.
groups:
  - name: town05_h1_from_b1
    count: 10
    base:
      town: Town05
      duration: 25
      ego: {route: [B1, H1, W1], to_line: 20, speed: 6}
      lights: [{junction: H1, state: green, remaining: 18}]
      cars:
        - {route: [G1, H1, B1], to_line: 20, speed: 6}
        - {route: [G1, H1, B1], to_line: 38, speed: 6}
    vary:
      ego.to_line: {uniform: [10, 30]}
      ego.speed: {uniform: [4, 7]}
      cars[0].to_line: {uniform: [5, 30]}
      cars[0].speed: {uniform: [5, 8]}
      cars[1].to_line: {uniform: [36, 50]}
      weather: [CloudyNoon, WetSunset, SoftRainSunset, MidRainSunset]
  - name: town05_h2_from_h1
    count: 10
    base:
      town: Town05
      duration: 25
      traffic: 0.3
      ego: {route: [H1, H2, G2], to_line: 20, speed: 6}
      lights: [{junction: H2, state: green, remaining: 18}]
      cars:
        - {route: [H3, H2, H1], to_line: 20, speed: 6}
    vary:
      ego.to_line: {uniform: [10, 30]}
      ego.speed: {uniform: [4, 7]}
      cars[0].to_line: {uniform: [5, 35]}
      cars[0].speed: {uniform: [5, 8]}
      weather: [WetSunset, CloudyNoon, MidRainSunset]
