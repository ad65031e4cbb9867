# CILRS at the published sizes (ResNet-34); benchmark/conf/sizes/<profile>/cilrs.yaml shrinks it.
defaults:
  - /schema/model/cilrs@_here_  # the defaults: CilrsConfig (benchmark/models/baselines/cilrs.py)
  - _self_
name: cilrs
