"""Typed configs from plain data, the light half of benchmark.config (which composes the hydra tree
with omegaconf): `build` and `typed` check a mapping against a dataclass, ConfigError names the key,
`read_yaml` reads a file with one-line errors; `defaults` and `unkeyed` are what the dataclasses give
the composed config (every default) and take from a unit's key (the fields added later, where they
are at their defaults); CONF_DIR is the tree and PROFILE_NAMES its profiles.
Imports neither omegaconf nor hydra, so that a spec, a town and a command line's names are checked
without them (benchmark.specs.schema, benchmark.sim.town, benchmark.cli)."""

from __future__ import annotations

import dataclasses
import sys
import types
import typing
from pathlib import Path
from typing import Any, Callable

CONF_DIR = Path(__file__).parent / "conf"
PROFILE_NAMES = tuple(sorted(p.stem for p in (CONF_DIR / "profile").glob("*.yaml")))


class ConfigError(ValueError):
    """A config value that does not fit its dataclass; the message names the key."""


LATE = "late"  # field metadata: added after records existed, in a unit's key only where it is set
DERIVED = "derived"  # field metadata: filled from another group (DataConfig.world), never configured


def late(default: Any = None, factory: Callable[[], Any] | None = None) -> Any:
    """A field added after records were made: a unit's key holds it only where it leaves this
    default (`unkeyed`), so that adding the field, which every composed config then holds, changed
    no existing unit's key and no record went stale."""
    if factory is not None:
        return dataclasses.field(default_factory=factory, metadata={LATE: True})
    return dataclasses.field(default=default, metadata={LATE: True})


def _default(f: dataclasses.Field) -> Any:
    if f.default_factory is not dataclasses.MISSING:
        return f.default_factory()
    return f.default


def _plain(value: Any) -> Any:
    """A default as the composed config holds it: dataclasses as mappings, tuples as lists."""
    if dataclasses.is_dataclass(value):
        return {f.name: _plain(getattr(value, f.name)) for f in dataclasses.fields(value)
                if not f.metadata.get(DERIVED)}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    return value


def _nested(hint: Any) -> type | None:
    """The dataclass a field's type names, alone or in an Optional; None if it names none."""
    if dataclasses.is_dataclass(hint):
        return hint
    inner = [a for a in typing.get_args(hint) if a is not type(None)]
    return inner[0] if len(inner) == 1 and dataclasses.is_dataclass(inner[0]) else None


def defaults(cls: type) -> dict:
    """Every configurable field of dataclass `cls` at its default, as plain data: the node that the
    YAML of its group is merged onto (benchmark.config), so that the YAML holds only changes."""
    return {f.name: _plain(_default(f)) for f in dataclasses.fields(cls) if not f.metadata.get(DERIVED)}


def unkeyed(cls: type, data: dict) -> dict:
    """`data` (a composed config's mapping for `cls`) without the `late` fields at their defaults,
    nested dataclasses likewise: what a unit's key is computed from (benchmark.specs.plan)."""
    hints = typing.get_type_hints(cls)
    out = {}
    for f in dataclasses.fields(cls):
        if f.name not in data:
            continue
        value, sub = data[f.name], _nested(hints[f.name])
        if f.metadata.get(LATE) and value == _plain(_default(f)):
            continue
        out[f.name] = unkeyed(sub, value) if sub is not None and isinstance(value, dict) else value
    out.update({k: v for k, v in data.items() if k not in out and k not in {f.name for f in dataclasses.fields(cls)}})
    return out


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
