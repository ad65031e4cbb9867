# LAV at the paper profile's sizes (camera ResNet-18 lifted to MILE's 48x48 grid, lidar fused there);
# benchmark/conf/sizes/<profile>/lav.yaml shrinks it.
defaults:
  - /schema/model/lav@_here_  # the defaults: LavConfig (benchmark/models/baselines/lav.py)
  - _self_
name: lav
