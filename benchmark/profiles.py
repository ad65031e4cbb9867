"""The three scales, one code path: `ci` (minutes on 2 cores), `small` (the default, a laptop
CPU), `paper` (the paper's sizes). A profile (benchmark/conf/profile/) picks its option of the
world, sensors, data and eval groups and sets the model's and training's sizes; this module
builds the typed configs of the world, sensors and data from the composed config."""

from __future__ import annotations

from dataclasses import dataclass, replace
from functools import lru_cache

from omegaconf import DictConfig

from benchmark.config import ConfigError, compose
from benchmark.data.collection import DataConfig
from benchmark.kernels import KERNELS
from benchmark.sensors.suite import SensorConfig
from benchmark.settings import EvalConfig
from benchmark.sim.town import TownError, unknown
from benchmark.sim.world import WorldConfig
from benchmark.typed import PROFILE_NAMES, build, typed


@dataclass(frozen=True)
class Profile:
    name: str
    world: WorldConfig
    sensors: SensorConfig
    data: DataConfig
    max_route_length: float | None  # evaluation routes are cut to this length (m)
    kernels: str = "native"  # native | portable: the CPU kernels torch computes with (benchmark.kernels)
    eval_batch: int = 1  # routes driven at once in closed loop, one forward pass per tick for all
    eval_repeats: int = 1  # each route driven with this many traffic seeds (benchmark.evaluate.closed_loop)


def profile_from(cfg: DictConfig) -> Profile:
    """The typed profile of a composed config."""
    world = build(WorldConfig, cfg.world, "world")
    sensors = build(SensorConfig, cfg.sensors, "sensors")
    data = replace(build(DataConfig, cfg.data, "data"), world=world, sensors=sensors)
    kernels = typed(str, cfg.get("kernels", "native"), "kernels")
    if kernels not in KERNELS:
        raise ConfigError(f"kernels: must be one of {', '.join(KERNELS)}, got {kernels!r}")
    ev = build(EvalConfig, cfg.eval, "eval")
    return Profile(str(cfg.profile), world, sensors, data, ev.max_route_length, kernels, ev.batch, ev.repeats)


@lru_cache(maxsize=None)
def get_profile(name: str) -> Profile:
    if name not in PROFILE_NAMES:
        raise TownError(unknown("profile", name, list(PROFILE_NAMES)))
    return profile_from(compose([f"profile={name}"]))
