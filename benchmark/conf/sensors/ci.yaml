# The sensors: camera (size, FOV, mounting, MILE's crop), BEV labels, route map, lidar. Profile ci.
defaults:
  - /schema/sensors@_here_  # the defaults: SensorConfig (benchmark/sensors/suite.py)
  - _self_
camera: {height: 75, width: 120, crop: '${mile_crop:${.height},${.width}}'}
bev: {size: 24, resolution: 1.6, sigma: 1.0}
route: {size: 32, resolution: 1.5, width: 3.0}
lidar: {size: 16, resolution: 2.0, azimuths: 180}
