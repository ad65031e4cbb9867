# @package _global_
# Tiny: each spec in minutes on 2 CPU cores; for tests and CI regression checks.
defaults:
  - override /world: ci
  - override /sensors: ci
  - override /data: ci
  - override /eval: ci
profile: ci
kernels: portable  # the same floats on every x86-64 CPU, so one regression reference holds (benchmark/kernels.py)
cost: {collect: 20, train: 60, route: 5}  # seconds per unit (per route driven): --dry-run prices a unit by them only where no record of its kind exists (benchmark/specs/costs.py)
train: {steps: 150, batch_size: 4, sequence_length: 4, lr: 1.0e-3, log_every: 10, checkpoint_every: 50, precision: fp32, threads: 1}  # bf16 convolutions are slower than fp32 at this size
