# @package _global_
# The default: shows the paper's effects on a laptop-class CPU (2 cores).
defaults:
  - override /world: small
  - override /sensors: small
  - override /data: small
  - override /eval: small
profile: small
kernels: native  # the fastest kernels this CPU has (benchmark/kernels.py)
# seconds per unit (per route driven): --dry-run prices a unit by them only where no record of its kind exists
# (benchmark/specs/costs.py); MILE small on a 2-core AMD EPYC: 2,176 s for 8,000 iterations, 101-159 s for
# 30 routes (docs/experiments.md, "The four-round default, three seeds"); train is per train.steps
cost: {collect: 100, train: 1100, route: 5}
train: {steps: 4000, batch_size: 8, sequence_length: 4, lr: 3.0e-4, log_every: 20, checkpoint_every: 250}
