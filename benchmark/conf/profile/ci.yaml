# @package _global_
# Tiny: each spec in minutes on 2 CPU cores; for tests and CI regression checks.
profile: ci
world: {sim_hz: 10, policy_hz: 5, radius: 50.0, traffic_scale: 0.6, jaywalk_probability: 0.3, spawn_gap: 12.0}
sensors:
  camera: {height: 75, width: 120, fov: 100.0, position: [-1.5, 0.0, 2.0], crop: [8, 17, 112, 57]}
  bev: {size: 24, resolution: 1.6, behind: 6.4, sigma: 1.0}
  route: {size: 32, resolution: 1.5, behind: 8.0, width: 3.0}
  lidar: {size: 16, resolution: 2.0, behind: 8.0, azimuths: 180}
data: {episodes: 8, frames: 40, route_length: 1000.0}
eval: {max_route_length: 250.0, routes: 2, weathers: 2}  # the first 2 routes and weathers of a spec
cost: {collect: 20, train: 60, route: 5}  # seconds per unit (per route driven), for --dry-run
model:
  encoder: {widths: [16, 32, 64, 128], feature_channels: 16, embedding: 128, bev_widths: [16, 32, 64, 128]}
  lift: {grid: 24, resolution: 1.6}
  rssm: {hidden: 128, state: 64, action_embedding: 16}
  decoder: {channels: [64, 32, 16]}
  squeeze: 128
train: {steps: 150, batch_size: 4, sequence_length: 4, lr: 1.0e-3, log_every: 10, checkpoint_every: 50, precision: fp32, threads: 1}  # bf16 convolutions are slower than fp32 at this size
