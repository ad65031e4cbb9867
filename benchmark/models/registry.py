"""Models by name (the `model=` config group), each built from its typed config and the sensors'
geometry; an unknown name gets the valid ones. `model_config` checks a config without building
the network, so a spec's bad value fails before anything runs."""

from __future__ import annotations

import dataclasses
import importlib
import importlib.metadata
from dataclasses import dataclass
from typing import Any, Callable

from omegaconf import DictConfig, OmegaConf
from torch import nn

from benchmark.models.trainable import Trainable
from benchmark.sensors.bev import camera_view, light_strip
from benchmark.sensors.camera import extrinsics, intrinsics
from benchmark.sensors.suite import SensorConfig
from benchmark.typed import ConfigError, build


@dataclass(frozen=True)
class Entry:
    config: Callable[[], type]  # the config dataclass (imported lazily: models import torch)
    build: Callable[[Any, SensorConfig], nn.Module]  # typed config, sensors -> model


def _mile_config() -> type:
    from benchmark.models.mile import MileConfig

    return MileConfig


def _mile(cfg: Any, sensors: SensorConfig) -> nn.Module:
    from benchmark.models.mile import Mile

    camera = sensors.camera
    view = camera_view(sensors.bev, camera) if cfg.mask_view else None
    strip = light_strip(sensors.bev) if cfg.losses.light > 0 else None
    return Mile(cfg, intrinsics(camera), extrinsics(camera), camera.shape, sensors.bev.size, sensors.route.size, view,
                strip)


# The published agents of Table 1 (benchmark/models/baselines/<name>.py): each module has a
# `<Name>Config` and a `<Name>` built from (config, sensors).
BASELINES = {"cilrs": "Cilrs", "lbc": "Lbc", "transfuser": "Transfuser", "roach": "Roach", "lav": "Lav"}


def _baseline(name: str) -> Entry:
    def module():
        return importlib.import_module(f"benchmark.models.baselines.{name}")

    return Entry(lambda: getattr(module(), f"{BASELINES[name]}Config"),
                 lambda cfg, sensors: getattr(module(), BASELINES[name])(cfg, sensors))


MODELS: dict[str, Entry] = {"mile": Entry(_mile_config, _mile), **{name: _baseline(name) for name in BASELINES}}


def entry_of(name: str, cfg: dict) -> Entry:
    """The package's model `name`, or a user's: the class its config's `entry: module:Class` names
    (or an installed package's entry point of group ENTRY_POINTS), built as `Class(Class.Config, sensors)`."""
    if name in MODELS:
        return MODELS[name]
    target = cfg.get("entry") or _entry_points().get(name)
    if target is None:
        raise ConfigError(f"unknown model {name!r}; valid: {', '.join(MODELS)}, or a model of your own whose config "
                          "names its class (entry: module:Class; docs/agents.md)")
    module, _, attr = str(target).partition(":")
    try:
        cls = getattr(importlib.import_module(module), attr)
    except (ImportError, AttributeError, ValueError) as err:
        raise ConfigError(f"model {name}: entry {target!r}: {type(err).__name__}: {err}") from None
    if not (isinstance(cls, type) and issubclass(cls, Trainable)):
        raise ConfigError(f"model {name}: {target} must subclass benchmark.models.trainable.Trainable, the training "
                          "loop's protocol (docs/agents.md)")
    config = getattr(cls, "Config", None)
    if not (isinstance(config, type) and dataclasses.is_dataclass(config)):
        raise ConfigError(f"model {name}: {target} needs a dataclass Config of its settings")
    return Entry(lambda: config, cls)


ENTRY_POINTS = "mile_bench.models"


def _entry_points() -> dict[str, str]:
    return {ep.name: ep.value for ep in importlib.metadata.entry_points(group=ENTRY_POINTS)}


def _resolve(model_cfg: DictConfig | dict) -> tuple[str, Entry, Any]:
    """(name, registry entry, typed config); ConfigError names an unknown model, key or bad value."""
    cfg = OmegaConf.to_container(model_cfg, resolve=True) if isinstance(model_cfg, DictConfig) else dict(model_cfg)
    name = cfg.pop("name")
    entry = entry_of(name, cfg)
    cfg.pop("entry", None)
    return name, entry, build(entry.config(), cfg, "model")


def model_config(model_cfg: DictConfig | dict) -> tuple[str, Any]:
    """(name, typed config); ConfigError names an unknown model, key or bad value."""
    name, _, typed_cfg = _resolve(model_cfg)
    return name, typed_cfg


def build_model(model_cfg: DictConfig | dict, sensors: SensorConfig) -> nn.Module:
    _, entry, typed_cfg = _resolve(model_cfg)
    return entry.build(typed_cfg, sensors)
