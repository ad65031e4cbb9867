# MILE at the paper's sizes (the paper's appendix and wayveai/mile's mile/config.py): every setting is
# MileConfig's default (benchmark/models/mile.py and the configs it holds, such as the KL weight of
# LossConfig in benchmark/models/losses.py); sizes/<profile>/mile.yaml shrinks it. Settings off
# the paper default to off there: `model.losses.depth=W` adds W x the cross-entropy of lift-splat's
# depth head against the camera's depth (BEVDepth), reading the data set's depth field (`data.depth=true`).
defaults:
  - /schema/model/mile@_here_
  - _self_
name: mile
