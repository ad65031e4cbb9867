# Table 8: LAV's evaluation setting: two Town02 and two Town05 routes in the four new weathers.
spec: lav_setting
version: 1
reproduces: Table 8
description: LAV and MILE on Town02 routes 0-1 and Town05 routes 0-1, the test weathers.
variants:
  - {name: lav, label: LAV, overrides: [model=lav]}
  - {name: mile, label: MILE}
seeds: [0, 1, 2]
eval:
  settings: [{town: Town02, routes: [0, 1]}, {town: Town05, routes: [0, 1]}]
  weathers: test
  modes: [recurrent]
render:
  - {kind: table, name: table8, reference: table8, baseline: mile}
