# Table 2: what each of MILE's components is worth (3D lifting, memory, prior/posterior
# matching, BEV segmentation), driving in the new town (Town05) and the new weathers.
spec: components
version: 1
reproduces: Table 2
description: MILE ablations, each one switch of the model config, against MILE and the expert.
variants:
  # No 3D: no lift-splat, so no depth head for the depth loss that small's MILE learns beside its BEV
  - name: single_frame_no_3d
    label: "Single frame, no 3D"
    overrides: [model.recurrent=false, model.encoder.lift=false, model.losses.depth=0.0]
  - {name: single_frame, label: Single frame, overrides: [model.recurrent=false]}
  - {name: no_3d, label: No 3D, overrides: [model.encoder.lift=false, model.losses.depth=0.0]}
  - {name: no_kl, label: No prior/post. matching, overrides: [model.losses.kl=0.0]}
  - name: no_segmentation
    label: No segmentation
    overrides: [model.losses.segmentation=0.0, model.losses.centre=0.0, model.losses.offset=0.0]
  - {name: mile, label: MILE}
  - {name: expert, label: Expert, agent: expert}
seeds: [0, 1, 2]
eval:
  settings: [{town: Town05, routes: all}]
  weathers: test
  modes: [recurrent]
render:
  - {kind: table, name: table2, reference: table2, baseline: mile}
