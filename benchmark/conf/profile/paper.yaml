# @package _global_
# The paper's sizes: 600x960 images cropped to 320x832, 192x192 BEV at 0.2 m, MILE as released.
profile: paper
world: {sim_hz: 10, policy_hz: 5, radius: 80.0, traffic_scale: 1.0, jaywalk_probability: 0.3, spawn_gap: 12.0}
sensors:
  camera: {height: 600, width: 960, fov: 100.0, position: [-1.5, 0.0, 2.0], crop: [64, 138, 896, 458]}
  bev: {size: 192, resolution: 0.2, behind: 6.4, sigma: 2.0}
  route: {size: 64, resolution: 0.75, behind: 8.0, width: 2.5}
  lidar: {size: 64, resolution: 0.5, behind: 8.0, azimuths: 360}
data: {episodes: 2900, frames: 200, route_length: 1500.0}
eval: {max_route_length: null, routes: null, weathers: null}
cost: {collect: 3600, train: 86400, route: 120}  # seconds per unit (per route driven), for --dry-run: rough, GPU
