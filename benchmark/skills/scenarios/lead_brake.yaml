# Follow a lead car that brakes hard (4-6 m/s^2) to a stop, stands, then drives on: no collision,
# and the ego moves off within 4 s of the lead. Schema: docs/skills.md.
skill: lead_brake
rule: lead_brake
description: Follow and stop behind a lead car that brakes hard; move on when it does.
groups:
  - name: town01_w_low
    count: 10
    base:
      town: Town01
      duration: 12
      ego: {route: [w_low, c_low, m2], to_line: 150, speed: 6}
      cars:
        - name: lead
          gap: 14
          speed: 6
          script: [{at: 1.5, brake: 5}, {at: 6.5, accelerate: 2}]
    vary:
      ego.speed: {uniform: [5, 7]}
      cars[0].speed: {uniform: [5, 7]}
      cars[0].gap: {uniform: [10, 18]}
      cars[0].script[0].at: {uniform: [1, 2.5]}
      cars[0].script[0].brake: {uniform: [4, 6]}
      cars[0].script[1].at: {uniform: [6, 7.5]}
      weather: [CloudyNoon, WetSunset, SoftRainSunset, MidRainSunset, ClearNoon]
  - name: town05_w1
    count: 10
    base:
      town: Town05
      duration: 12
      traffic: 0.5
      ego: {route: [W1, H1, H2], to_line: 110, speed: 6}
      cars:
        - name: lead
          gap: 14
          speed: 6
          script: [{at: 1.5, brake: 5}, {at: 6.5, accelerate: 2}]
    vary:
      ego.speed: {uniform: [5, 7]}
      cars[0].speed: {uniform: [5, 7]}
      cars[0].gap: {uniform: [10, 18]}
      cars[0].script[0].at: {uniform: [1, 2.5]}
      cars[0].script[0].brake: {uniform: [4, 6]}
      cars[0].script[1].at: {uniform: [6, 7.5]}
      weather: [WetSunset, CloudyNoon, MidRainSunset]
