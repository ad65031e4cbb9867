"""Training: the loop over a model's phases, checkpoints and resume. May import benchmark.models
and benchmark.data; never benchmark.evaluate or later stages."""
