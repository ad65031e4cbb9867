# MILE at the paper's sizes (the paper's appendix and wayveai/mile's mile/config.py); profiles shrink it.
name: mile
encoder:
  widths: [64, 128, 256, 512]
  feature_channels: 64
  embedding: 512
  route_channels: 16
  speed_channels: 16
  bev_widths: [64, 128, 256, 512]
  lift: true
lift:
  depth_min: 1.0
  depth_max: 37.0
  depth_bins: 37
  top_k: 10
  grid: 48
  resolution: 0.8
  behind: 6.4
rssm:
  hidden: 1024
  state: 512
  action_embedding: 64
  observation_dropout: 0.15
  spatial: null
decoder:
  channels: [512, 512, 512, 512, 256, 128]
losses:
  action: 1.0
  segmentation: 0.1
  segmentation_top_k: 0.25
  class_weights: [1.0, 1.0, 1.0, 2.0, 3.0, 1.0, 1.0, 1.0]
  centre: 20.0
  offset: 0.01
  kl: 0.001
  kl_balancing: 0.75
  image: 0.0
  # Off the paper, not set here (so the units' hashes stay): +model.losses.depth=W adds W x the
  # cross-entropy of lift-splat's depth head against the camera's depth (BEVDepth); it reads the
  # data set's depth field, +data.depth=true (benchmark/data/collection.py). docs/experiments.md.
policy_width: null
recurrent: true
squeeze: 1024
route_to_policy: true  # policy on [h, s, r_t] (docs/deviations.md); false: the released [h, s]
