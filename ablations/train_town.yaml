# Table 6: the train town (Town03) in the train weathers, where Roach is strong.
spec: train_town
version: 1
reproduces: Table 6
description: Roach, MILE and the expert on Town03's routes in the four train weathers.
variants:
  - {name: roach, label: Roach, overrides: [model=roach]}
  - {name: mile, label: MILE}
  - {name: expert, label: Expert, agent: expert}
seeds: [0, 1, 2]
eval:
  settings: [{town: Town03, routes: all}]
  weathers: train
  modes: [recurrent]
render:
  - {kind: table, name: table6, reference: table6, baseline: mile}
