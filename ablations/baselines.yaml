# Table 1: MILE against the published agents, each rebuilt by its mechanism and trained on the
# same expert data (docs/baselines.md), in the new town (Town05) and the new weathers.
spec: baselines
version: 1
reproduces: Table 1
description: CILRS, LBC, TransFuser, Roach, LAV, MILE and the expert.
variants:
  - {name: cilrs, label: CILRS, overrides: [model=cilrs]}
  - {name: lbc, label: LBC, overrides: [model=lbc]}
  - {name: transfuser, label: TransFuser, overrides: [model=transfuser]}
  - {name: roach, label: Roach, overrides: [model=roach]}
  - {name: lav, label: LAV, overrides: [model=lav]}
  - {name: mile, label: MILE}
  - {name: expert, label: Expert, agent: expert}
seeds: [0, 1, 2]
eval:
  settings: [{town: Town05, routes: all}]
  weathers: test
  modes: [recurrent]
render:
  - {kind: table, name: table1, reference: table1, baseline: mile}
