# Figure 3: the latent state's dimension, a 1-D vector against spatial C x H x W states with a
# convolutional recurrent cell, each deployed with a reset state and fully recurrent.
# The profiles' BEV grids differ (ci 24, small and paper 48), so the spatial sizes are per profile;
# the labels are the paper's. The expert drives the same routes: the figure draws each reward as
# a ratio to its own expert's (the paper's expert: Table 1), as the two rewards' scales differ.
spec: latent_dim
version: 2
reproduces: Figure 3
description: Reward against the latent state's dimension, reset state vs fully recurrent.
variants:
  - {name: 512x1x1, label: 512x1x1}
  - name: 256x12x12
    label: 256x12x12
    profiles: {ci: ["model.rssm.spatial=[64,6,6]"], small: ["model.rssm.spatial=[64,12,12]"],
               paper: ["model.rssm.spatial=[256,12,12]"]}
  - name: 128x24x24
    label: 128x24x24
    profiles: {ci: ["model.rssm.spatial=[32,12,12]"], small: ["model.rssm.spatial=[32,24,24]"],
               paper: ["model.rssm.spatial=[128,24,24]"]}
  - name: 64x48x48
    label: 64x48x48
    profiles: {ci: ["model.rssm.spatial=[16,24,24]"], small: ["model.rssm.spatial=[16,48,48]"],
               paper: ["model.rssm.spatial=[64,48,48]"]}
  - {name: expert, label: Expert, agent: expert}
seeds: [0, 1, 2]
eval:
  settings: [{town: Town05, routes: all}]
  weathers: test
  modes: [reset, recurrent]
render:
  - {kind: bars, name: figure3, reference: figure3, x: variant, hue: mode, metrics: [reward], baseline: 512x1x1,
     relative_to: expert}
