# Table 3: deploying MILE with a reset state (re-run the last T frames), fully recurrent, and
# fully recurrent with Gaussian noise on the carried state (does the model use its past?).
spec: deployment
version: 1
reproduces: Table 3
description: One trained MILE per seed, driven in each deployment mode; model inference frequency.
variants:
  - {name: mile, label: MILE}
seeds: [0, 1, 2]
eval:
  settings: [{town: Town05, routes: all}]
  weathers: test
  modes: [reset, recurrent, recurrent_noise]
  noise: 0.5
render:
  - kind: table
    name: table3
    reference: table3
    rows: [mode]
    metrics: [driving_score, route_completion, infraction_penalty, reward, norm_reward, inference_hz]
