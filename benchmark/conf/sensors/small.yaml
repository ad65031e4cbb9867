# The sensors: camera (size, FOV, mounting, MILE's crop), BEV labels, route map, lidar. Profile small.
defaults:
  - /schema/sensors@_here_  # the defaults: SensorConfig (benchmark/sensors/suite.py)
  - _self_
camera: {height: 150, width: 240, crop: '${mile_crop:${.height},${.width}}'}
bev: {size: 48, resolution: 0.8, sigma: 1.0}
lidar: {size: 32, resolution: 1.0}
