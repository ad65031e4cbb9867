# The sensors: camera (size, FOV, mounting, MILE's crop), BEV labels, route map, lidar. Profile small.
camera: {height: 150, width: 240, fov: 100.0, position: [-1.5, 0.0, 2.0], crop: '${mile_crop:${.height},${.width}}'}
bev: {size: 48, resolution: 0.8, behind: 6.4, sigma: 1.0}
route: {size: 64, resolution: 0.75, behind: 8.0, width: 2.5}
lidar: {size: 32, resolution: 1.0, behind: 8.0, azimuths: 360}
