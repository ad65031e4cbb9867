# Roach's IL agent and its coach at the published sizes (coach: six convolutions on the BEV;
# agent: ResNet-34); benchmark/conf/sizes/<profile>/roach.yaml shrinks it.
defaults:
  - /schema/model/roach@_here_  # the defaults: RoachConfig (benchmark/models/baselines/roach.py)
  - _self_
name: roach
