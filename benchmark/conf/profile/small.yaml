# @package _global_
# The default: shows the paper's effects on a laptop-class CPU (2 cores).
profile: small
world: {sim_hz: 10, policy_hz: 5, radius: 60.0, traffic_scale: 1.0, jaywalk_probability: 0.3, spawn_gap: 12.0}
sensors:
  camera: {height: 150, width: 240, fov: 100.0, position: [-1.5, 0.0, 2.0], crop: [16, 34, 224, 114]}
  bev: {size: 48, resolution: 0.8, behind: 6.4, sigma: 1.0}
  route: {size: 64, resolution: 0.75, behind: 8.0, width: 2.5}
  lidar: {size: 32, resolution: 1.0, behind: 8.0, azimuths: 360}
data: {episodes: 128, frames: 200, route_length: 1500.0}
eval: {max_route_length: 600.0, routes: null, weathers: null}  # null: all of a spec's
cost: {collect: 100, train: 1900, route: 20}  # seconds per unit (per route driven), for --dry-run
model:
  encoder: {widths: [16, 32, 64, 128], feature_channels: 32, embedding: 256, bev_widths: [16, 32, 64, 128]}
  rssm: {hidden: 256, state: 128, action_embedding: 32}
  decoder: {channels: [64, 64, 32, 16]}
  squeeze: 256
train: {steps: 4000, batch_size: 8, sequence_length: 4, lr: 3.0e-4, log_every: 20, checkpoint_every: 250}
