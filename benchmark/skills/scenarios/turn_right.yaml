# A right turn on the green while a pedestrian crosses the exit arm on the walk signal (that arm's
# traffic has red): no collision, never standing 5 s inside the junction, out by the route's exit.
# Schema: docs/skills.md.
skill: turn_right
rule: turn
description: Turn right on a green light, giving way to a pedestrian on the exit's crosswalk.
groups:
  - name: town01_m2_from_m1
    count: 10
    base:
      town: Town01
      duration: 30
      ego: {route: [m1, m2, c_low], to_line: 25, speed: 6}
      lights: [{junction: m2, state: green, remaining: 20}]
      pedestrians: [{crosswalk: [m2, c_low], side: left, at: {ego_within: 20}, speed: 1.4}]
    vary:
      ego.to_line: {uniform: [15, 35]}
      ego.speed: {uniform: [4, 7]}
      pedestrians[0].side: [left, right]
      pedestrians[0].at.ego_within: {uniform: [15, 25]}
      pedestrians[0].speed: {uniform: [1.2, 1.6]}
      weather: [CloudyNoon, WetSunset, SoftRainSunset, MidRainSunset, ClearNoon]
  - name: town05_h1_from_w1
    count: 10
    base:
      town: Town05
      duration: 30
      traffic: 0.3
      ego: {route: [W1, H1, B1], to_line: 25, speed: 6}
      lights: [{junction: H1, state: green, remaining: 20}]
      pedestrians: [{crosswalk: [H1, B1], side: left, at: {ego_within: 20}, speed: 1.4}]
    vary:
      ego.to_line: {uniform: [15, 35]}
      ego.speed: {uniform: [4, 7]}
      pedestrians[0].side: [right, left]
      pedestrians[0].at.ego_within: {uniform: [15, 25]}
      pedestrians[0].speed: {uniform: [1.2, 1.6]}
      weather: [WetSunset, CloudyNoon, MidRainSunset]
