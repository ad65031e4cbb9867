# Figure 4: driving in imagination. In every 2 s window the model imagines the last R of it from
# its prior (with its own actions) instead of observing; the one-frame model, without memory,
# acts on its last observed frame meanwhile.
spec: imagination
version: 1
reproduces: Figure 4
description: Driving score and BEV IoU against the imagining proportion, MILE vs a one-frame model.
variants:
  - {name: mile, label: MILE}
  - {name: one_frame, label: One-frame model, overrides: [model.recurrent=false]}
seeds: [0, 1, 2]
eval:
  settings: [{town: Town05, routes: all}]
  weathers: test
  modes: [recurrent]
  imagination_ratios: [0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6]
  bev_iou: true
render:
  - {kind: lines, name: figure4, reference: figure4, x: imagination_ratio, hue: variant,
     metrics: [driving_score, bev_iou], baseline: mile}
