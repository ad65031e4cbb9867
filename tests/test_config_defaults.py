"""Every default has one home, its dataclass: each composed config's keys are typed dataclass fields,
no YAML file under benchmark/conf repeats a default, and the fields added after records were made
(`benchmark.typed.late`) leave the units' keys where they were."""

from __future__ import annotations

import dataclasses
import typing

import pytest
import yaml
from omegaconf import OmegaConf

from benchmark.config import compose, group_classes
from benchmark.models.registry import MODELS
from benchmark.specs.plan import config_hash
from benchmark.typed import CONF_DIR, PROFILE_NAMES, defaults

GROUPS = ("model", *group_classes())


def _class_of(group: str, name: str) -> type:
    return MODELS[name].config() if group in ("model", "sizes") else group_classes()[group]


def _untyped_keys(cls: type, data: dict, where: str) -> list[str]:
    """The keys of `data` that are no field of dataclass `cls` with a type, nested dataclasses too."""
    hints = typing.get_type_hints(cls)
    fields = {f.name for f in dataclasses.fields(cls)}
    bad = []
    for key, value in data.items():
        if key not in fields or key not in hints:
            bad.append(f"{where}.{key}")
            continue
        hint = hints[key]
        inner = [a for a in typing.get_args(hint) if a is not type(None)]
        sub = hint if dataclasses.is_dataclass(hint) else (inner[0] if len(inner) == 1 and dataclasses.is_dataclass(inner[0]) else None)
        if sub is not None and isinstance(value, dict):
            bad += _untyped_keys(sub, value, f"{where}.{key}")
    return bad


@pytest.mark.parametrize("profile", PROFILE_NAMES)
@pytest.mark.parametrize("model", list(MODELS))
def test_every_composed_key_is_a_typed_dataclass_field(profile, model):
    cfg = OmegaConf.to_container(compose([f"profile={profile}", f"model={model}"]), resolve=True)
    bad = []
    for group in GROUPS:
        data = dict(cfg[group])
        if group == "model":
            assert data.pop("name") == model
        bad += _untyped_keys(_class_of(group, model), data, group)
    assert bad == []
    # and every field is there, at the YAML's value or its default
    assert set(cfg["model"]) - {"name"} == set(defaults(MODELS[model].config()))


def _leaves(data: dict, path: tuple[str, ...] = ()):
    for key, value in data.items():
        if isinstance(value, dict):
            yield from _leaves(value, (*path, key))
        else:
            yield (*path, key), value


def _at(data, path):
    for key in path:
        if not isinstance(data, dict) or key not in data:
            return dataclasses.MISSING
        data = data[key]
    return data


FILES = sorted(p for p in CONF_DIR.rglob("*.yaml") if p.relative_to(CONF_DIR).parts[0] in (*GROUPS, "sizes"))


@pytest.mark.parametrize("path", FILES, ids=lambda p: str(p.relative_to(CONF_DIR)))
def test_no_yaml_value_merely_repeats_its_dataclass_default(path):
    data = yaml.safe_load(path.read_text()) or {}
    data.pop("defaults", None)
    group = path.relative_to(CONF_DIR).parts[0]
    default = defaults(_class_of(group, path.stem))
    repeated = [".".join(p) for p, v in _leaves(data) if _at(default, p) == v]
    assert repeated == [], f"{path.name} repeats its dataclass defaults: {repeated}"


def test_the_kl_weight_lives_in_its_dataclass_alone():
    keys = [p[-1] for f in CONF_DIR.rglob("*.yaml") for p, _ in _leaves(yaml.safe_load(f.read_text()) or {})]
    assert "kl" not in keys and "offset" not in keys
    assert OmegaConf.select(compose(["profile=small"]), "model.losses.kl") == 1e-3


def _key(*overrides: str) -> str:
    return config_hash(OmegaConf.to_container(compose(["profile=ci", *overrides]), resolve=True), "data")


def test_a_field_added_later_keys_a_unit_only_where_it_leaves_its_default():
    base = _key()
    assert _key("model.losses.depth=0.0", "model.mask_view=false") == base  # both at their defaults
    assert _key("model.losses.depth=1.0") != base
    assert _key("model.losses.kl=0.002") != base  # a field keyed from the start counts at any value


def test_adding_a_key_that_has_a_default_sets_it():
    """`+model.losses.depth=W` (how the key was set while it lived in code only) still composes."""
    assert OmegaConf.select(compose(["profile=ci", "+model.losses.depth=1.0"]), "model.losses.depth") == 1.0
