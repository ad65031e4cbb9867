# MILE small's perception: a candidate for small's default against it, each trained and driven with
# three seeds on Table 2's evaluation (docs/experiments.md, "Perception"). Off the paper: the paper
# profile keeps the paper's settings, and what small adopts is listed in docs/deviations.md.
spec: perception
version: 1
reproduces: MILE small's perception
description: MILE small's default against its posterior started nearly deterministic (sigma 0.15).
variants:
  - {name: mile, label: MILE}
  - {name: posterior_sigma, label: Posterior sigma 0.15 at start,
     overrides: [+model.rssm.posterior_sigma_init=0.15]}
  - {name: expert, label: Expert, agent: expert}
seeds: [0, 1, 2]
eval:
  settings: [{town: Town05, routes: all}]
  weathers: test
  modes: [recurrent]
render:
  - {kind: table, name: perception, baseline: mile}
