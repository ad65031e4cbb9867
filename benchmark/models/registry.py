"""Models by name (the `model=` config group), each built from its config and the sensors'
geometry; an unknown name gets the valid ones."""

from __future__ import annotations

from typing import Any, Callable

from omegaconf import DictConfig, OmegaConf
from torch import nn

from benchmark.config import ConfigError, build
from benchmark.sensors.camera import extrinsics, intrinsics
from benchmark.sensors.suite import SensorConfig


def _mile(cfg: dict[str, Any], sensors: SensorConfig) -> nn.Module:
    from benchmark.models.mile import Mile, MileConfig

    camera = sensors.camera
    return Mile(build(MileConfig, cfg, "model"), intrinsics(camera), extrinsics(camera), camera.shape,
                sensors.bev.size, sensors.route.size)


MODELS: dict[str, Callable[[dict[str, Any], SensorConfig], nn.Module]] = {"mile": _mile}


def build_model(model_cfg: DictConfig | dict, sensors: SensorConfig) -> nn.Module:
    cfg = OmegaConf.to_container(model_cfg, resolve=True) if isinstance(model_cfg, DictConfig) else dict(model_cfg)
    name = cfg.pop("name")
    if name not in MODELS:
        raise ConfigError(f"unknown model {name!r}; valid: {', '.join(MODELS)}")
    return MODELS[name](cfg, sensors)
