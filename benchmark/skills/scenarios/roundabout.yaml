# Town03's roundabout, entered from the south while cars drive the ring towards the entry (the ring
# has the right of way): no collision, never standing 5 s inside the junction, out by the route's
# exit (right, straight on or left). Schema: docs/skills.md.
skill: roundabout
rule: turn
description: Enter a roundabout with traffic on the ring and leave by the route's exit.
groups:
  - name: straight
    count: 7
    base:
      town: Town03
      duration: 30
      ego: {route: [A_S, C, A_N], to_line: 20, speed: 5, end: 10}
      cars:
        - {route: [A_N, C, A_E], to_line: -20, speed: 5, end: 10}
    vary:
      ego.to_line: {uniform: [10, 30]}
      ego.speed: {uniform: [4, 7]}
      cars[0].to_line: {uniform: [-35, -8]}
      cars[0].speed: {uniform: [4, 6]}
      weather: [CloudyNoon, WetSunset, SoftRainSunset, MidRainSunset]
  - name: right
    count: 6
    base:
      town: Town03
      duration: 30
      traffic: 0.3
      ego: {route: [A_S, C, A_E], to_line: 20, speed: 5, end: 10}
      cars:
        - {route: [A_W, C, A_E], to_line: -10, speed: 5, end: 10}
    vary:
      ego.to_line: {uniform: [10, 30]}
      ego.speed: {uniform: [4, 7]}
      cars[0].to_line: {uniform: [-20, -5]}
      cars[0].speed: {uniform: [4, 6]}
      weather: [WetSunset, CloudyNoon, MidRainSunset]
  - name: left
    count: 7
    base:
      town: Town03
      duration: 30
      ego: {route: [A_S, C, A_W], to_line: 20, speed: 5, end: 10}
      cars:
        - {route: [A_E, C, A_S], to_line: -25, speed: 5, end: 10}
        - {route: [A_N, C, A_E], to_line: -15, speed: 5, end: 10}
    vary:
      ego.to_line: {uniform: [10, 30]}
      ego.speed: {uniform: [4, 7]}
      cars[0].to_line: {uniform: [-35, -10]}
      cars[1].to_line: {uniform: [-30, -5]}
      weather: [SoftRainSunset, CloudyNoon, WetSunset]
