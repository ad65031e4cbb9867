# The expert data set: episodes x frames of random routes in the train towns. Profile small.
defaults:
  - /schema/data@_here_  # the defaults: DataConfig (benchmark/data/collection.py)
  - _self_
episodes: 128
# Acceleration pulses on ~20 % of the executed commands (the labels stay the expert's): the
# starts and stops a stochastic expert's data holds (docs/deviations.md, "expert data").
throttle_noise: 0.2
# Each frame's camera depth, which MILE small's depth head learns from (sizes/small/mile.yaml).
depth: true
