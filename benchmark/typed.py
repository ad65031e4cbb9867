"""Typed configs from plain data, the light half of benchmark.config (which composes the hydra tree
with omegaconf): `build` and `typed` check a mapping against a dataclass, ConfigError names the key,
`read_yaml` reads a file with one-line errors; CONF_DIR is the tree and PROFILE_NAMES its profiles.
Imports neither omegaconf nor hydra, so that a spec, a town and a command line's names are checked
without them (benchmark.specs.schema, benchmark.sim.town, benchmark.cli)."""

from __future__ import annotations

import dataclasses
import sys
import types
import typing
from pathlib import Path
from typing import Any

CONF_DIR = Path(__file__).parent / "conf"
PROFILE_NAMES = tuple(sorted(p.stem for p in (CONF_DIR / "profile").glob("*.yaml")))


class ConfigError(ValueError):
    """A config value that does not fit its dataclass; the message names the key."""


def read_yaml(path: Path, error: type[Exception], name: str) -> Any:
    """A YAML file's data (a town, a spec); `error` (its one line starting with `name`) says where
    parsing stopped, or that the file is not YAML text."""
    import yaml

    try:
        return yaml.safe_load(Path(path).read_text())
    except yaml.MarkedYAMLError as err:
        mark = err.problem_mark or err.context_mark
        line = f" line {mark.line + 1}, column {mark.column + 1}:" if mark else ""
        raise error(f"{name}:{line} not valid YAML ({err.problem or err.context})") from None
    except (yaml.YAMLError, UnicodeDecodeError) as err:
        raise error(f"{name}: not a YAML text file ({type(err).__name__})") from None


def build(cls: type, data: Any, where: str = "config") -> Any:
    """Instantiate dataclass `cls` (nested dataclasses, tuples, optionals) from a mapping."""
    omegaconf = sys.modules.get("omegaconf")  # a DictConfig exists only once omegaconf is imported
    if omegaconf is not None and isinstance(data, omegaconf.DictConfig):
        data = omegaconf.OmegaConf.to_container(data, resolve=True)
    if data is None:
        return None
    if not isinstance(data, dict):
        raise ConfigError(f"{where}: expected a mapping, got {data!r}")
    hints = typing.get_type_hints(cls)
    names = [f.name for f in dataclasses.fields(cls)]
    for key in data:
        if key not in names:
            raise ConfigError(f"{where}: unknown key {key!r}; allowed: {', '.join(names)}")
    return cls(**{k: typed(hints[k], v, f"{where}.{k}") for k, v in data.items()})


def typed(hint: Any, value: Any, where: str) -> Any:
    """`value` checked against the type `hint` (converted where lossless: an int to a float); for
    a lone value, such as the top-level seed, that no dataclass holds."""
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
        return {typed(args[0], k, where): typed(args[1], v, f"{where}.{k}") for k, v in value.items()}
    if origin is tuple:
        if not isinstance(value, (list, tuple)):
            raise ConfigError(f"{where}: expected a list, got {value!r}")
        inner = args[0] if len(args) == 2 and args[1] is Ellipsis else None
        if inner is None and len(args) != len(value):
            raise ConfigError(f"{where}: expected {len(args)} values, got {len(value)}")
        return tuple(typed(inner or a, v, where) for a, v in zip(args if inner is None else [inner] * len(value), value))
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
