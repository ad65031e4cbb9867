"""Configs: the hydra tree in benchmark/conf (groups model, train, world, sensors, data, eval,
launcher, profile) composed with `hydra.compose`, and typed dataclasses built from it. A key
the dataclass does not have is an error that names the key and the allowed ones, so a typo
never passes silently."""

from __future__ import annotations

import dataclasses
import os
import re
import types
import typing
from pathlib import Path
from typing import Any

from omegaconf import DictConfig, OmegaConf

CONF_DIR = Path(__file__).parent / "conf"


class ConfigError(ValueError):
    """A config value that does not fit its dataclass; the message names the key."""


def mile_crop(height: int, width: int) -> tuple[int, int, int, int]:
    """MILE's crop (64, 138, 896, 458) of its 600 x 960 image (left, top, right, bottom), scaled
    to another full size. The sensors configs derive their crop with it, `${mile_crop:${.height},${.width}}`,
    so that a new height and width (Table 4's resolutions) bring their crop along."""
    sy, sx = height / 600, width / 960
    return int(64 * sx), int(138 * sy), int(896 * sx), int(458 * sy)


OmegaConf.register_new_resolver("mile_crop", lambda height, width: list(mile_crop(int(height), int(width))),
                                replace=True)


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


def compose(overrides: list[str] | tuple[str, ...] = ()) -> DictConfig:
    """The composed config for these hydra overrides (e.g. ["profile=ci", "model=mile"]). A bad
    override is a ConfigError on one line that also says what is allowed, which hydra's first
    line does not: the group's options, or the keys at that level."""
    try:
        return _hydra_compose(overrides)
    except Exception as err:  # hydra's own errors say which override is wrong
        raise ConfigError(f"{str(err).splitlines()[0]}{_allowed(str(err), overrides)}") from err


def _hydra_compose(overrides: list[str] | tuple[str, ...]) -> DictConfig:
    from hydra import compose as hydra_compose
    from hydra import initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra

    if GlobalHydra.instance().is_initialized():
        GlobalHydra.instance().clear()
    with initialize_config_dir(str(CONF_DIR), version_base="1.3"):
        return hydra_compose("config", overrides=[*search_path(overrides), *overrides])


CONFIG_PATH = "MILE_BENCH_CONFIG_PATH"  # folders of a user's own config groups (model/<name>.yaml, ...)


def search_path(overrides: list[str] | tuple[str, ...]) -> list[str]:
    """hydra's search path with the folders of $MILE_BENCH_CONFIG_PATH (os.pathsep between them),
    unless the overrides set it themselves."""
    folders = [f for f in os.environ.get(CONFIG_PATH, "").split(os.pathsep) if f]
    if not folders or any(o.startswith("hydra.searchpath") for o in overrides):
        return []
    return ["hydra.searchpath=[" + ",".join(f"file://{Path(f).resolve()}" for f in folders) + "]"]


def _allowed(message: str, overrides: list[str] | tuple[str, ...]) -> str:
    """What is allowed where hydra's error `message` says an override is wrong: the options hydra
    lists for a group (below its first line), else, for the first override of a key that does not
    exist, the keys that do at that level of the config the group choices among `overrides`
    compose (a profile can add keys). "+key=value" adds a key, so it is never the one at fault."""
    options = re.search(r"^Available options in '([^']+)':\n((?:\t.*\n?)+)", message, re.M)
    if options:
        return f" ({options[1]} options: {', '.join(options[2].split())})"
    try:
        base = _hydra_compose([o for o in overrides if (CONF_DIR / o.split("=", 1)[0]).is_dir()])
    except Exception:  # the group choices alone fail too: hydra's line is all there is to say
        return ""
    for o in overrides:
        if o.startswith("+"):
            continue
        path = o.split("=", 1)[0].lstrip("~").split(".")
        node: Any = base
        for depth, part in enumerate(path):
            if not isinstance(node, DictConfig):
                break
            if part not in node:  # the first key of the path that is not there
                return f" ({'.'.join(path[:depth]) or 'config'} has: {', '.join(map(str, node.keys()))})"
            node = node.get(part)
    return ""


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
