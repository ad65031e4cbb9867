# Tables 4 and 5: the camera's resolution, its driving scores and its infractions per km. Each
# resolution keeps the paper's crop, scaled (the sensors configs derive it from height and width:
# benchmark/config.py, mile_crop), and collects its own data set.
spec: resolution
version: 1
reproduces: Tables 4 and 5
description: MILE trained and driven at four image resolutions.
variants:
  - {name: res_75x120, label: 75x120,
     overrides: [sensors.camera.height=75, sensors.camera.width=120]}
  - {name: res_150x240, label: 150x240,
     overrides: [sensors.camera.height=150, sensors.camera.width=240]}
  - {name: res_300x480, label: 300x480,
     overrides: [sensors.camera.height=300, sensors.camera.width=480]}
  - {name: res_600x960, label: 600x960,
     overrides: [sensors.camera.height=600, sensors.camera.width=960]}
  - {name: expert, label: Expert, agent: expert}
seeds: [0, 1, 2]
eval:
  settings: [{town: Town05, routes: all}]
  weathers: test
  modes: [recurrent]
render:
  - {kind: table, name: table4, reference: table4, baseline: res_600x960}
  - kind: breakdown
    name: table5
    reference: table5
    metrics: [red_light_per_km, vehicle_collision_per_km, pedestrian_collision_per_km]
    baseline: res_600x960
  - {kind: bars, name: resolution, reference: table4, x: variant, metrics: [driving_score, infraction_penalty],
     baseline: res_600x960}
