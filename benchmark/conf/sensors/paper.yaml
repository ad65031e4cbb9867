# The sensors: camera (size, FOV, mounting, MILE's crop), BEV labels, route map, lidar. Profile paper.
defaults:
  - /schema/sensors@_here_  # the defaults: SensorConfig (benchmark/sensors/suite.py)
  - _self_
camera: {crop: '${mile_crop:${.height},${.width}}'}
