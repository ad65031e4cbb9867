# The sensors: camera (size, FOV, mounting, MILE's crop), BEV labels, route map, lidar. Profile ci.
camera: {height: 75, width: 120, fov: 100.0, position: [-1.5, 0.0, 2.0], crop: '${mile_crop:${.height},${.width}}'}
bev: {size: 24, resolution: 1.6, behind: 6.4, sigma: 1.0}
route: {size: 32, resolution: 1.5, behind: 8.0, width: 3.0}
lidar: {size: 16, resolution: 2.0, behind: 8.0, azimuths: 180}
