"""Configs: the hydra tree in benchmark/conf (groups model, train, world, sensors, data, eval,
launcher, profile) composed with `hydra.compose`, and typed dataclasses built from it. A key
the dataclass does not have is an error that names the key and the allowed ones, so a typo
never passes silently."""

from __future__ import annotations

import dataclasses
import types
import typing
from pathlib import Path
from typing import Any

from omegaconf import DictConfig, OmegaConf

CONF_DIR = Path(__file__).parent / "conf"


class ConfigError(ValueError):
    """A config value that does not fit its dataclass; the message names the key."""


def compose(overrides: list[str] | tuple[str, ...] = ()) -> DictConfig:
    """The composed config for these hydra overrides (e.g. ["profile=ci", "model=mile"])."""
    from hydra import compose as hydra_compose
    from hydra import initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra

    if GlobalHydra.instance().is_initialized():
        GlobalHydra.instance().clear()
    try:
        with initialize_config_dir(str(CONF_DIR), version_base="1.3"):
            return hydra_compose("config", overrides=list(overrides))
    except Exception as err:  # hydra's own errors say which override is wrong
        raise ConfigError(str(err).splitlines()[0]) from err


def build(cls: type, data: Any, where: str = "config") -> Any:
    """Instantiate dataclass `cls` (nested dataclasses, tuples, optionals) from a mapping."""
    if isinstance(data, DictConfig):
        data = OmegaConf.to_container(data, resolve=True)
    if data is None:
        return None
    if not isinstance(data, dict):
        raise ConfigError(f"{where}: expected a mapping, got {data!r}")
    hints = typing.get_type_hints(cls)
    names = [f.name for f in dataclasses.fields(cls)]
    for key in data:
        if key not in names:
            raise ConfigError(f"{where}: unknown key {key!r}; allowed: {', '.join(names)}")
    return cls(**{k: _value(hints[k], v, f"{where}.{k}") for k, v in data.items()})


def _value(hint: Any, value: Any, where: str) -> Any:
    origin, args = typing.get_origin(hint), typing.get_args(hint)
    if origin in (typing.Union, types.UnionType):
        if value is None and type(None) in args:
            return None
        hint = next(a for a in args if a is not type(None))
        origin, args = typing.get_origin(hint), typing.get_args(hint)
    if dataclasses.is_dataclass(hint):
        return build(hint, value, where)
    if origin is dict:
        if not isinstance(value, dict):
            raise ConfigError(f"{where}: expected a mapping, got {value!r}")
        return {_value(args[0], k, where): _value(args[1], v, f"{where}.{k}") for k, v in value.items()}
    if origin is tuple:
        if not isinstance(value, (list, tuple)):
            raise ConfigError(f"{where}: expected a list, got {value!r}")
        inner = args[0] if len(args) == 2 and args[1] is Ellipsis else None
        if inner is None and len(args) != len(value):
            raise ConfigError(f"{where}: expected {len(args)} values, got {len(value)}")
        return tuple(_value(inner or a, v, where) for a, v in zip(args if inner is None else [inner] * len(value), value))
    if hint is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(f"{where}: expected a number, got {value!r}")
        return float(value)
    if hint is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"{where}: expected an integer, got {value!r}")
        return value
    if hint is bool and not isinstance(value, bool):
        raise ConfigError(f"{where}: expected true or false, got {value!r}")
    if hint is str and not isinstance(value, str):
        raise ConfigError(f"{where}: expected a string, got {value!r}")
    return value
