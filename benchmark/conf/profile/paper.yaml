# @package _global_
# The paper's sizes: 600x960 images cropped to 320x832, 192x192 BEV at 0.2 m, MILE as released.
defaults:
  - override /world: paper
  - override /sensors: paper
  - override /data: paper
  - override /eval: paper
profile: paper
kernels: native  # the fastest kernels this CPU has (benchmark/kernels.py)
cost: {collect: 3600, train: 86400, route: 120}  # seconds per unit (per route driven), rough, GPU: --dry-run prices a unit by them only where no record of its kind exists (benchmark/specs/costs.py)
