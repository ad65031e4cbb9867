"""Configs: the hydra tree in benchmark/conf (groups model, train, world, sensors, data, eval,
launcher, profile) composed with `hydra.compose`, and typed dataclasses built from it
(benchmark/typed.py, which needs no omegaconf). A key the dataclass does not have is an error
that names the key and the allowed ones, so a typo never passes silently.

The dataclasses hold every default: each is registered in hydra's ConfigStore as `schema/<group>`
(`schema/model/<name>` for the package's models), and each YAML file of a group starts from it
(`- /schema/world@_here_` in its defaults list), so that the YAML holds only what a group or
profile changes (tests/test_config_defaults.py checks both)."""

from __future__ import annotations

import os
import re
from pathlib import Path
from typing import Any

from omegaconf import DictConfig, OmegaConf

from benchmark.typed import CONF_DIR, ConfigError, defaults, unkeyed


def _mile_crop(height: str, width: str) -> list[int]:
    """The `${mile_crop:h,w}` resolver of the sensors configs: MILE's crop at that size."""
    from benchmark.sensors.camera.geometry import mile_crop

    return list(mile_crop(int(height), int(width)))


OmegaConf.register_new_resolver("mile_crop", _mile_crop, replace=True)


def compose(overrides: list[str] | tuple[str, ...] = ()) -> DictConfig:
    """The composed config for these hydra overrides (e.g. ["profile=ci", "model=mile"]). A bad
    override is a ConfigError on one line that also says what is allowed, which hydra's first
    line does not: the group's options, or the keys at that level."""
    try:
        return _hydra_compose(overrides)
    except Exception as err:  # hydra's own errors say which override is wrong
        raise ConfigError(f"{str(err).splitlines()[0]}{_allowed(str(err), overrides)}") from err


def group_classes() -> dict[str, type]:
    """The dataclass of each config group but model (whose class its name picks) and launcher."""
    from benchmark.data.collection import DataConfig
    from benchmark.sensors.suite import SensorConfig
    from benchmark.settings import EvalConfig, TrainConfig
    from benchmark.sim.world import WorldConfig

    return {"train": TrainConfig, "world": WorldConfig, "sensors": SensorConfig, "data": DataConfig, "eval": EvalConfig}


def _store_defaults() -> None:
    """Every group's defaults, from its dataclass, as the ConfigStore node its YAML starts from."""
    from hydra.core.config_store import ConfigStore

    from benchmark.models.registry import MODELS

    store = ConfigStore.instance()
    for group, cls in group_classes().items():
        store.store(group="schema", name=group, node=defaults(cls))
    for name, entry in MODELS.items():
        store.store(group="schema/model", name=name, node=defaults(entry.config()))


def keyed(config: dict) -> dict:
    """A composed config (plain data) without the fields added after records were made where they
    are at their defaults (`benchmark.typed.late`): what a unit's key is computed from, so that a
    field's arrival in every composed config changed no key."""
    from benchmark.models.registry import entry_of

    out = dict(config)
    for group, cls in group_classes().items():
        if isinstance(out.get(group), dict):
            out[group] = unkeyed(cls, out[group])
    model = out.get("model")
    if isinstance(model, dict) and "name" in model:
        out["model"] = unkeyed(entry_of(model["name"], model).config(), model)
    return out


def _hydra_compose(overrides: list[str] | tuple[str, ...]) -> DictConfig:
    from hydra import compose as hydra_compose
    from hydra import initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra

    if GlobalHydra.instance().is_initialized():
        GlobalHydra.instance().clear()
    _store_defaults()
    with initialize_config_dir(str(CONF_DIR), version_base="1.3"):
        return hydra_compose("config", overrides=[*search_path(overrides), *map(_adding, overrides)])


def _adding(override: str) -> str:
    """`+key=value` for a key that now has a default sets it, as it did while the key lived in code
    only (hydra refuses to add a key that exists); a group's `+group=option` is left as it is."""
    key = override.split("=", 1)[0]
    if override.startswith("+") and not override.startswith("++") and "." in key and "@" not in key:
        return "+" + override
    return override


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
