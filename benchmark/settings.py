"""The settings of the training loop (the `train` config group) and of a profile's evaluation (`eval`),
in a module of their own that needs neither torch nor the simulator, so that the config tree
(benchmark.config) registers their defaults from below the stages that use them."""

from __future__ import annotations

from dataclasses import dataclass

from benchmark.typed import ConfigError

PRECISIONS = ("auto", "bf16", "fp16", "fp32")


@dataclass(frozen=True)
class TrainConfig:
    steps: int = 50000
    batch_size: int = 64
    sequence_length: int = 12
    lr: float = 1e-4
    weight_decay: float = 0.01
    pct_start: float = 0.2
    grad_clip: float = 5.0
    precision: str = "auto"  # auto | bf16 | fp32 on CPU; auto | fp16 | bf16 | fp32 on GPU (resolve_precision)
    log_every: int = 50
    checkpoint_every: int = 1000
    threads: int = 2

    def __post_init__(self) -> None:
        for name in ("steps", "batch_size", "sequence_length", "log_every", "checkpoint_every", "threads"):
            if getattr(self, name) < 1:
                raise ConfigError(f"train.{name} must be at least 1, got {getattr(self, name)}")
        if not self.lr > 0:
            raise ConfigError(f"train.lr must be positive, got {self.lr}")
        if not 0 < self.pct_start < 1:
            raise ConfigError(f"train.pct_start (the warm-up share of each phase) must be in (0, 1), got {self.pct_start}")
        if self.precision not in PRECISIONS:
            raise ConfigError(f"train.precision must be one of {', '.join(PRECISIONS)}, got {self.precision!r}")


@dataclass(frozen=True)
class EvalConfig:
    """How a profile evaluates: its routes cut to `max_route_length` (m; None: whole), the first
    `routes` of each spec's route list and `weathers` of its weathers (None: all), `batch` routes
    driven at once, each `repeats` times with other traffic seeds (the paper drives three)."""

    max_route_length: float | None = None
    routes: int | None = None
    weathers: int | None = None
    batch: int = 1
    repeats: int = 1

    def __post_init__(self) -> None:
        if self.batch < 1:
            raise ConfigError(f"eval.batch: routes driven at once, at least 1, got {self.batch}")
        if self.repeats < 1:
            raise ConfigError(f"eval.repeats: traffic seeds per route, at least 1, got {self.repeats}")
