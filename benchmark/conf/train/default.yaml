# AdamW (no decay on biases and norms), OneCycleLR (wayveai/mile's mile/config.py), bf16 autocast where
# the hardware is fast in it (benchmark/train/loop.py: resolve_precision, docs/deviations.md).
defaults:
  - /schema/train@_here_  # the defaults: TrainConfig (benchmark/settings.py)
  - _self_
