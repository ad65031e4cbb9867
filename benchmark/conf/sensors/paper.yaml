# The sensors: camera (size, FOV, mounting, MILE's crop), BEV labels, route map, lidar. Profile paper.
camera: {height: 600, width: 960, fov: 100.0, position: [-1.5, 0.0, 2.0], crop: '${mile_crop:${.height},${.width}}'}
bev: {size: 192, resolution: 0.2, behind: 6.4, sigma: 2.0}
route: {size: 64, resolution: 0.75, behind: 8.0, width: 2.5}
lidar: {size: 64, resolution: 0.5, behind: 8.0, azimuths: 360}
