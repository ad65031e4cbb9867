"""How a profile evaluates (the `eval` config group), apart from the closed loop so that the config
tree can register its defaults without the simulator (benchmark.config)."""

from __future__ import annotations

from dataclasses import dataclass

from benchmark.typed import ConfigError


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
