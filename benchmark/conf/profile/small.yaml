# @package _global_
# The default: shows the paper's effects on a laptop-class CPU (2 cores).
defaults:
  - override /world: small
  - override /sensors: small
  - override /data: small
  - override /eval: small
profile: small
kernels: native  # the fastest kernels this CPU has (benchmark/kernels.py)
cost: {collect: 100, train: 1900, route: 20}  # seconds per unit (per route driven): --dry-run prices a unit by them only where no record of its kind exists (benchmark/specs/costs.py)
train: {steps: 4000, batch_size: 8, sequence_length: 4, lr: 3.0e-4, log_every: 20, checkpoint_every: 250}
