"""Training: the loop, checkpoints and resume. May import benchmark.models and
benchmark.data; never benchmark.evaluate or later stages."""
