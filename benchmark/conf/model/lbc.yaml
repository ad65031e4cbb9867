# LBC at the published sizes (teacher ResNet-18 on the map, student ResNet-34 on the camera);
# benchmark/conf/sizes/<profile>/lbc.yaml shrinks it.
defaults:
  - /schema/model/lbc@_here_  # the defaults: LbcConfig (benchmark/models/baselines/lbc.py)
  - _self_
name: lbc
