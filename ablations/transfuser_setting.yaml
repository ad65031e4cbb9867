# Table 7: TransFuser's own evaluation setting: the 10 Town05 routes in ClearNoon.
spec: transfuser_setting
version: 1
reproduces: Table 7
description: TransFuser and MILE on the 10 Town05 routes, ClearNoon.
variants:
  - {name: transfuser, label: TransFuser, overrides: [model=transfuser]}
  - {name: mile, label: MILE}
seeds: [0, 1, 2]
eval:
  settings: [{town: Town05, routes: all}]
  weathers: [ClearNoon]
  modes: [recurrent]
render:
  - {kind: table, name: table7, reference: table7, baseline: mile}
