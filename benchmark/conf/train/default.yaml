# AdamW (no decay on biases and norms), OneCycleLR (wayveai/mile's mile/config.py), bf16 autocast where
# the hardware is fast in it (benchmark/train/loop.py: resolve_precision, docs/deviations.md).
steps: 50000
batch_size: 64
sequence_length: 12
lr: 1.0e-4
weight_decay: 0.01
pct_start: 0.2
grad_clip: 5.0
precision: auto  # bf16 where the CPU or GPU computes it natively, else fp32 (CPU) or fp16 (GPU); or bf16 | fp16 | fp32
log_every: 50
checkpoint_every: 1000
threads: 2
