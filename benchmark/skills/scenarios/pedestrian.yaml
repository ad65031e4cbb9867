# A pedestrian steps off the kerb ahead of the ego, mid-block, when the ego comes within a given
# distance, and crosses the road: no collision, and the ego drives on past the crossing before the
# end. Schema: docs/skills.md.
skill: pedestrian
rule: pedestrian
description: Give way to a pedestrian crossing ahead, then drive on.
groups:
  - name: town01_from_right
    count: 7
    base:
      town: Town01
      duration: 20
      ego: {route: [w_low, c_low, m2], to_line: 150, speed: 6}
      pedestrians: [{ahead: 45, side: right, at: {ego_within: 24}, speed: 1.4}]
    vary:
      ego.speed: {uniform: [5, 7]}
      pedestrians[0].ahead: {uniform: [40, 50]}
      pedestrians[0].at.ego_within: {uniform: [21, 27]}
      pedestrians[0].speed: {uniform: [1.2, 1.6]}
      weather: [CloudyNoon, WetSunset, SoftRainSunset, MidRainSunset]
  - name: town01_from_left
    count: 6
    base:
      town: Town01
      duration: 20
      ego: {route: [c_low, w_low, sw_n], to_line: 150, speed: 6}
      pedestrians: [{ahead: 56, side: left, at: {ego_within: 42}, speed: 1.4}]
    vary:
      ego.speed: {uniform: [5, 7]}
      pedestrians[0].ahead: {uniform: [52, 60]}
      pedestrians[0].at.ego_within: {uniform: [40, 45]}
      pedestrians[0].speed: {uniform: [1.2, 1.6]}
      weather: [MidRainSunset, CloudyNoon, WetSunset]
  - name: town05_from_right
    count: 7
    base:
      town: Town05
      duration: 20
      traffic: 0.3
      ego: {route: [W1, H1, H2], to_line: 110, speed: 6}
      pedestrians: [{ahead: 45, side: right, at: {ego_within: 24}, speed: 1.4}]
    vary:
      ego.speed: {uniform: [5, 7]}
      pedestrians[0].ahead: {uniform: [40, 50]}
      pedestrians[0].at.ego_within: {uniform: [21, 27]}
      pedestrians[0].speed: {uniform: [1.2, 1.6]}
      weather: [SoftRainSunset, CloudyNoon, WetSunset]
