"""The experiment spec: one YAML file per paper table or figure (ablations/*.yaml).

A spec names what it reproduces, its variants (each a list of hydra overrides on the base
config, or a privileged agent such as the expert), the seeds, where and how the models are
evaluated, and how the results render. It is validated whole before anything runs: an unknown
key names the allowed ones, a bad value says what is allowed (SpecError, exit code 2). Validating
imports no simulator, torch or pandas: only a user's agent or town file, which must be loaded to be
checked, brings its own.
"""

from __future__ import annotations

import typing
from dataclasses import MISSING, dataclass, field, fields, is_dataclass, replace
from pathlib import Path
from typing import Any

from benchmark.evaluate.agent_import import AgentError, is_import_path, load_class
from benchmark.evaluate.modes import MODES
from benchmark.sim.privileged import PRIVILEGED
from benchmark.sim.town import TownError, is_town_path, repeated_key, shipped_route_count, unknown
from benchmark.sim.weather import TEST_WEATHERS, TRAIN_WEATHERS, WEATHERS
from benchmark.specs.paper_reference import load_reference
from benchmark.specs.paths import REFERENCE_DIR
from benchmark.specs.skill_files import shipped
from benchmark.typed import PROFILE_NAMES, ConfigError, build, read_yaml

# metric key -> (the paper's column header, higher is better)
METRICS: dict[str, tuple[str, bool]] = {
    "driving_score": ("Driving Score", True),
    "route_completion": ("Route", True),
    "infraction_penalty": ("Infraction", True),
    "reward": ("Reward", True),
    "norm_reward": ("Norm. Reward", True),
    "inference_hz": ("Freq. (Hz)", True),
    "bev_iou": ("BEV IoU", True),
    "red_light_per_km": ("Red lights /km", False),
    "vehicle_collision_per_km": ("Vehicle collisions /km", False),
    "pedestrian_collision_per_km": ("Pedestrian collisions /km", False),
}
RENDER_KINDS = ("table", "bars", "lines", "breakdown", "skills")
ROW_KEYS = ("variant", "mode", "imagination_ratio")  # what a row of a table or an axis of a plot can be


class SpecError(ValueError):
    """A spec that cannot run; the message names the file, the key and what is allowed."""


@dataclass(frozen=True)
class Variant:
    name: str  # the row's key, e.g. "no_3d"
    label: str = ""  # the paper's row text
    overrides: tuple[str, ...] = ()  # hydra overrides on the base config
    agent: str = "model"  # "model": trained, then driven; a privileged agent; or a user's module:Class
    agent_kwargs: dict[str, Any] = field(default_factory=dict)  # a user's agent's keywords (YAML scalars, lists)
    profiles: dict[str, tuple[str, ...]] = field(default_factory=dict)  # more overrides on one profile only

    def overrides_for(self, profile: str) -> tuple[str, ...]:
        return (*self.overrides, *self.profiles.get(profile, ()))

    def overrides_for_all(self) -> tuple[str, ...]:
        return (*self.overrides, *(o for extra in self.profiles.values() for o in extra))


@dataclass(frozen=True)
class Setting:
    town: str = "Town05"
    routes: tuple[int, ...] | None = None  # None: every route of the town


@dataclass(frozen=True)
class EvalSettings:
    settings: tuple[Setting, ...] = (Setting(),)
    weathers: tuple[str, ...] = TEST_WEATHERS
    modes: tuple[str, ...] = ("recurrent",)  # deployment modes of the learned agents
    imagination_ratios: tuple[float, ...] = (0.0,)
    noise: float = 0.5  # state noise of recurrent_noise
    bev_iou: bool = False  # decode the BEV each tick and score it against the labels


@dataclass(frozen=True)
class SkillSettings:
    """The skills suite (benchmark/skills, docs/skills.md) driven by each model and privileged row."""
    skills: tuple[str, ...] = ()  # shipped skill names; empty: every shipped skill
    instances: int | None = None  # the first N instances of each skill; None: all


@dataclass(frozen=True)
class Render:
    kind: str  # table | bars | lines | breakdown | skills
    name: str  # file stem under paper_tables/<spec>/<profile>/
    reference: str | None = None  # paper_tables/reference/<reference>.json
    rows: tuple[str, ...] = ("variant",)  # table: the keys a row is grouped by
    metrics: tuple[str, ...] = ("driving_score", "route_completion", "infraction_penalty", "reward", "norm_reward")
    baseline: str | None = "mile"  # each row gets a Welch t-test against this variant
    x: str = "variant"  # plots: the x axis
    hue: str | None = None  # plots: one bar or line per value of this key
    # plots: reward and norm. reward as a ratio to this variant's mean, ours to ours and the paper's to
    # the paper's (its row in the reference): the two rewards' scales differ. The variant is not drawn.
    relative_to: str | None = None


@dataclass(frozen=True)
class Spec:
    spec: str  # the name: results/<spec>/ and paper_tables/<spec>/
    version: int  # bumped when the spec's meaning changes; recorded in every result
    reproduces: str  # "Table 2"
    variants: tuple[Variant, ...]
    render: tuple[Render, ...]
    description: str = ""
    seeds: tuple[int, ...] = (0, 1, 2)
    eval: EvalSettings = field(default_factory=EvalSettings)
    skills: SkillSettings | None = None  # None: no skills units

    @property
    def learned(self) -> tuple[Variant, ...]:
        return tuple(v for v in self.variants if v.agent == "model")


def load_spec(path: str | Path) -> Spec:
    """Read and validate a spec file; SpecError names the file and the problem."""
    path = Path(path)
    if not path.exists():
        raise SpecError(f"{path}: no such spec file")
    if not path.is_file():
        raise SpecError(f"{path}: a folder, not a spec file (the paper's specs: ablations/*.yaml)")
    data = read_yaml(path, SpecError, str(path))
    twice = repeated_key(path.read_text())
    if twice:
        raise SpecError(f"{path}: {twice}: given twice; each key once")
    try:
        return validate(_normalise(data))
    except (ConfigError, TownError, SpecError) as err:
        raise SpecError(f"{path}: {err}") from None


def _normalise(data: Any) -> Any:
    """Spell-outs the YAML allows: `weathers: test|train`, `routes: all`, `seeds: null` is an error."""
    if not isinstance(data, dict):
        raise SpecError(f"expected a mapping at the top, got {type(data).__name__}")
    data = dict(data)
    if "seeds" in data and (not isinstance(data["seeds"], list) or not data["seeds"]):
        raise SpecError(f"seeds: needs a non-empty list of integers such as [0, 1, 2], got {data['seeds']!r}")
    ev = data.get("eval")
    if isinstance(ev, dict):
        ev = dict(ev)
        split = {"test": list(TEST_WEATHERS), "train": list(TRAIN_WEATHERS)}
        if isinstance(ev.get("weathers"), str):
            if ev["weathers"] not in split:
                raise SpecError(f"eval.weathers: {ev['weathers']!r} is neither a list of weathers nor one of "
                                f"test, train")
            ev["weathers"] = split[ev["weathers"]]
        if isinstance(ev.get("settings"), list):
            ev["settings"] = [{**s, "routes": None} if isinstance(s, dict) and s.get("routes") == "all" else s
                              for s in ev["settings"]]
        data["eval"] = ev
    return data


def _required(cls: type, data: Any, where: str) -> None:
    """A mapping where a spec's dataclass is, with every key it has no default for, at every level:
    typed.build would stop at a missing key with a bare TypeError, and pass a null on as None."""
    if not isinstance(data, dict):
        raise SpecError(f"{where}: expected a mapping of {', '.join(f.name for f in fields(cls))}, got {data!r}")
    hints = typing.get_type_hints(cls)
    for f in fields(cls):
        if f.name not in data:
            if f.default is MISSING and f.default_factory is MISSING:
                raise SpecError(f"{where + ': ' if where else ''}missing key {f.name!r}")
            continue
        inner, at = hints[f.name], f"{where}.{f.name}" if where else f.name
        if is_dataclass(inner):
            _required(inner, data[f.name], at)
        elif typing.get_origin(inner) is tuple and is_dataclass(typing.get_args(inner)[0]) \
                and isinstance(data[f.name], list):
            for i, item in enumerate(data[f.name]):
                _required(typing.get_args(inner)[0], item, f"{at}[{i}]")


def validate(data: dict) -> Spec:
    _required(Spec, data, "")
    spec = build(Spec, data, "spec")
    names = [v.name for v in spec.variants]
    if not names:
        raise SpecError("variants: needs at least one variant")
    if len(set(names)) != len(names):
        raise SpecError(f"variants: names must be unique, got {names}")
    agents = ["model", *PRIVILEGED]
    for v in spec.variants:
        if is_import_path(v.agent):
            try:
                load_class(v.agent)
            except AgentError as err:
                raise SpecError(f"variants.{v.name}.agent: {err}") from None
        elif v.agent not in agents:
            raise SpecError(f"variants.{v.name}.agent: " + unknown("agent", v.agent, agents)
                            + ", or a user's agent as module:Class or path/to/file.py:Class (docs/agents.md)")
        if v.agent_kwargs and not is_import_path(v.agent):
            raise SpecError(f"variants.{v.name}.agent_kwargs: only a user's agent (module:Class) takes keywords")
        for key, value in v.agent_kwargs.items():
            if not isinstance(value, (str, int, float, bool, list)):
                raise SpecError(f"variants.{v.name}.agent_kwargs.{key}: expected a number, string, true/false or "
                                f"list, got {value!r}")
        if v.agent != "model" and v.overrides_for_all():
            raise SpecError(f"variants.{v.name}: a privileged agent ({v.agent}) takes no overrides")
        for name in v.profiles:
            if name not in PROFILE_NAMES:
                raise SpecError(f"variants.{v.name}.profiles: " + unknown("profile", name, list(PROFILE_NAMES)))
        bad = [o for o in v.overrides_for_all() if "=" not in o]
        if bad:
            raise SpecError(f"variants.{v.name}.overrides: {bad[0]!r} is not a hydra override (key=value)")
    if len(set(spec.seeds)) != len(spec.seeds) or any(s < 0 for s in spec.seeds):
        raise SpecError(f"seeds: must be distinct non-negative integers, got {list(spec.seeds)}")
    _check_eval(spec.eval)
    _check_skills(spec)
    for r in spec.render:
        _check_render(r, names)
    if not spec.render:
        raise SpecError("render: needs at least one table or plot")
    return replace(spec, variants=tuple(replace(v, label=v.label or v.name) for v in spec.variants))


def _check_eval(ev: EvalSettings) -> None:
    if not ev.settings:
        raise SpecError("eval.settings: needs at least one town")
    for s in ev.settings:
        try:
            count = _route_count(s.town)
        except TownError as err:
            raise SpecError(f"eval.settings.town: {err}") from None
        bad = [r for r in s.routes or () if not 0 <= r < count]
        if bad:
            raise SpecError(f"eval.settings.routes: {s.town} has routes 0-{count - 1}, got {bad[0]}")
    for w in ev.weathers:
        if w not in WEATHERS:
            raise SpecError("eval.weathers: " + unknown("weather", w, list(WEATHERS)))
    for m in ev.modes:
        if m not in MODES:
            raise SpecError("eval.modes: " + unknown("deployment mode", m, list(MODES)))
    bad = [r for r in ev.imagination_ratios if not 0.0 <= r < 1.0]
    if bad:
        raise SpecError(f"eval.imagination_ratios: each must be in [0, 1), got {bad[0]}")


def _route_count(town: str) -> int:
    """The routes of a town name or file. A town file is checked whole, as an evaluation loads it:
    its lanes need highway-env (benchmark.sim.env). A shipped town's routes are counted in its file."""
    if is_town_path(town):
        from benchmark.sim.env import road_map_of

        return len(road_map_of(town).town.routes)
    return shipped_route_count(town)


def _check_render(r: Render, variants: list[str]) -> None:
    where = f"render.{r.name}"
    if r.kind not in RENDER_KINDS:
        raise SpecError(f"{where}.kind: " + unknown("render kind", r.kind, list(RENDER_KINDS)))
    for m in r.metrics:
        if m not in METRICS:
            raise SpecError(f"{where}.metrics: " + unknown("metric", m, list(METRICS)))
    for key in (*r.rows, r.x, *([r.hue] if r.hue else [])):
        if key not in ROW_KEYS:
            raise SpecError(f"{where}: " + unknown("row key", key, list(ROW_KEYS)))
    if r.baseline is not None and r.baseline not in variants:
        raise SpecError(f"{where}.baseline: " + unknown("variant", r.baseline, variants))
    if r.relative_to is not None:
        if r.kind not in ("bars", "lines"):
            raise SpecError(f"{where}.relative_to: only a plot (bars, lines) draws ratios, not a {r.kind}")
        if r.relative_to not in variants:
            raise SpecError(f"{where}.relative_to: " + unknown("variant", r.relative_to, variants))
    if r.reference is not None:
        if not (REFERENCE_DIR / f"{r.reference}.json").exists():
            known = sorted(p.stem for p in REFERENCE_DIR.glob("*.json"))
            raise SpecError(f"{where}.reference: " + unknown("paper reference", r.reference, known))
        if r.relative_to is not None:
            if not any(row.get("variant") == r.relative_to for row in load_reference(r.reference, REFERENCE_DIR)["rows"]):
                raise SpecError(f"{where}.relative_to: the paper reference {r.reference} has no {r.relative_to} row "
                                f"to divide its rewards by")


def _check_skills(spec: Spec) -> None:
    """Shipped skill names, at least one instance each, and a skills table only with skills to show."""
    if spec.skills is not None:
        allowed = shipped()
        for name in spec.skills.skills:
            if name not in allowed:
                raise SpecError("skills.skills: " + unknown("skill", name, allowed))
        if len(set(spec.skills.skills)) != len(spec.skills.skills):
            raise SpecError(f"skills.skills: each skill once, got {list(spec.skills.skills)}")
        if spec.skills.instances is not None and spec.skills.instances < 1:
            raise SpecError(f"skills.instances: {spec.skills.instances} is not allowed; the instances of each skill "
                            "to drive, 1 or more (omitted: all)")
    for r in spec.render:
        if r.kind == "skills" and spec.skills is None:
            raise SpecError(f"render.{r.name}.kind: a skills table needs the spec's skills key, e.g. "
                            "skills: {skills: [stop_red, lead_brake], instances: 5}")
        if r.kind == "skills" and r.reference is not None:
            raise SpecError(f"render.{r.name}.reference: the paper has no skills table to compare with")
