# TransFuser at the published sizes (ResNet-34 camera, ResNet-18 lidar, 8x8 anchors, 8 layers);
# benchmark/conf/sizes/<profile>/transfuser.yaml shrinks it.
defaults:
  - /schema/model/transfuser@_here_  # the defaults: TransfuserConfig (benchmark/models/baselines/transfuser.py)
  - _self_
name: transfuser
