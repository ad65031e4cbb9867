# The composed config of every stage: python -m benchmark.train model=mile profile=small seed=0 out=DIR
defaults:
  - model: mile
  - train: default
  - launcher: local
  - world: small
  - sensors: small
  - data: small
  - eval: small
  - profile: small  # selects its own world, sensors, data and eval
  - optional sizes@model: ${profile}/${model}  # the model's settings on a profile: sizes/<profile>/<model>.yaml
  - _self_

seed: 0
out: null  # run folder (checkpoints, metrics log); default: .cache/runs/<model>-<profile>-<seed>
data_root: .cache/data  # collected shards (never committed)
