# AdamW (no decay on biases and norms), OneCycleLR, bf16 autocast on CPU (REFERENCE 2, 5).
steps: 50000
batch_size: 64
sequence_length: 12
lr: 1.0e-4
weight_decay: 0.01
pct_start: 0.2
grad_clip: 5.0
precision: bf16  # bf16 | fp32 (CPU); fp16/bf16 on GPU
log_every: 50
checkpoint_every: 1000
threads: 2
