"""A spec expanded into units of work, each named by the hash of what determines its result.

Stages: collect (one unit per distinct data config, shared by every variant that uses it) ->
train (variant x seed) -> evaluate (model x weather x deployment mode x imagination ratio) ->
skills (where the spec asks for them: the skills suite, one unit per trained model and one per
privileged row, whose suite has no seed of its own: its instances fix their worlds).
A train unit's hash is that of its resolved config (minus where things are written) and of its data
set's key, so every spec that trains the same model on the same data shares one checkpoint, and a
new data version (a dataclass default, not a config key) retrains; an evaluation's or a skills unit's hash
also covers the checkpoint's contents (a cache keyed by arguments alone goes stale when a model changes, as
lm-evaluation-harness's request cache did).
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from omegaconf import DictConfig, OmegaConf

from benchmark.config import ConfigError, compose, keyed
from benchmark.metrics import SCORING_VERSION
from benchmark.profiles import profile_from
from benchmark.sim.town import TownError
from benchmark.specs.schema import Spec, SpecError, Variant
from benchmark.specs.skill_files import texts

NOT_HASHED = ("out", "data_root", "launcher")  # where and how a unit runs, not what it computes
# Where kernels are native, floats already differ between CPUs: the thread count is how a training
# runs, like the CPU, written in its record and left out of its key. The runner trains at one thread
# there (two 1-thread trainings train 1.5x the iterations of one 2-thread training on 2 cores:
# docs/experiments.md) unless a variant sets train.threads. The profile's cost figures (what --dry-run
# prices by) are no part of what trains either. Portable kernels (ci) keep both hashed, so the keys of
# the regression reference hold.
RUN_THREADS = 1
STAGES = ("collect", "train", "evaluate", "skills")


def digest(data: Any) -> str:
    return hashlib.sha256(json.dumps(data, sort_keys=True, default=str).encode()).hexdigest()[:12]


@dataclass(frozen=True)
class Unit:
    stage: str  # collect | train | evaluate | skills
    key: str  # stage-unique hash
    name: str  # readable: "train no_3d seed 1"
    payload: dict = field(default_factory=dict)  # what the stage function needs, JSON-able
    after: tuple[str, ...] = ()  # ids of the units this one needs

    @property
    def id(self) -> str:
        return f"{self.stage}-{self.key}"


@dataclass
class Plan:
    spec: Spec
    profile: str
    units: dict[str, list[Unit]]  # stage -> units, in run order

    def all(self) -> list[Unit]:
        return [u for stage in STAGES for u in self.units[stage]]


def resolved(spec: Spec, variant: Variant, profile: str, seed: int) -> DictConfig:
    """The composed and checked config of one trained model: base + profile + the variant's
    overrides + seed. Every typed config is built here, so a bad value fails before any work."""
    from benchmark.train.loop import check_config

    where = f"variants.{variant.name}.overrides"
    overrides = variant.overrides_for(profile)
    try:
        cfg = compose([f"profile={profile}", *overrides, f"seed={seed}"])
    except ConfigError as err:
        raise SpecError(f"{where}: {err}") from None  # compose says what is allowed
    try:
        check_config(cfg)
    except (ConfigError, TownError) as err:
        raise SpecError(f"{where}: {err}") from None
    return cfg


def config_hash(config: dict, data_key: str) -> str:
    """The hash of a resolved config (a plain dict) without where and how it runs, and of the
    key of the data it trains on; the fields added after records were made count only where set
    (benchmark.config.keyed)."""
    kept = {k: v for k, v in keyed(config).items() if k not in NOT_HASHED}
    if config.get("kernels") == "native":
        kept["train"] = {k: v for k, v in kept["train"].items() if k != "threads"}
        kept.pop("cost", None)
    kept["eval"] = {k: v for k, v in kept.get("eval", {}).items() if k not in ("batch", "repeats")}  # how evaluations drive, not what trains
    return digest({"config": kept, "data": data_key})


def expand(spec: Spec, profile: str, seeds: tuple[int, ...] | None = None) -> Plan:
    """Every unit of a spec on a profile. Eval limits of the profile (eval.routes, eval.weathers:
    the first N of the spec's lists; null = all) keep the ci profile to minutes."""
    seeds = tuple(seeds if seeds is not None else spec.seeds)
    base = compose([f"profile={profile}"])
    limits = OmegaConf.to_container(base.eval, resolve=True)
    weathers = list(spec.eval.weathers)[: limits.get("weathers") or None]
    settings = [{"town": s.town, "routes": _routes(s.town, s.routes, limits.get("routes"))} for s in spec.eval.settings]
    # Routes driven at once change a learned agent's floats (its batch's kernels), so an evaluation's
    # key names its batch; one route at a time, the first way of driving, goes unnamed. Likewise its
    # repeats (traffic seeds per route), and always the scoring rules' version.
    drives = profile_from(base)
    driving = {k: v for k, v in (("batch", drives.eval_batch), ("repeats", drives.eval_repeats)) if v != 1}
    driving["scoring"] = SCORING_VERSION
    suite = _suite(spec, profile, driving)
    collect: dict[str, Unit] = {}
    train: list[Unit] = []
    evaluate: list[Unit] = []
    skills: list[Unit] = []
    for variant in spec.variants:
        for seed in seeds:
            if variant.agent != "model":
                for weather in weathers:
                    ev = {"agent": variant.agent, "settings": settings, "weather": weather, "seed": seed,
                          "profile": profile, "mode": None, "imagination_ratio": 0.0, **driving,
                          **({"kwargs": dict(variant.agent_kwargs)} if variant.agent_kwargs else {})}
                    evaluate.append(Unit("evaluate", digest(ev), f"evaluate {variant.name} seed {seed} {weather}",
                                         {**ev, "variant": variant.name}))
                if suite is not None and seed == seeds[0]:
                    sk = {"agent": variant.agent, **suite,
                          **({"kwargs": dict(variant.agent_kwargs)} if variant.agent_kwargs else {})}
                    skills.append(Unit("skills", digest(sk), f"skills {variant.name}",
                                       {**sk, "variant": variant.name, "seed": seed}))
                continue
            cfg = resolved(spec, variant, profile, seed)
            config = OmegaConf.to_container(cfg, resolve=True)
            if config.get("kernels") == "native" and not _sets_threads(variant.overrides_for(profile)):
                config["train"]["threads"] = RUN_THREADS
            data_key = profile_from(cfg).data.digest()
            if data_key not in collect:
                collect[data_key] = Unit("collect", data_key, f"collect {data_key}", {"config": config})
            key = config_hash(config, data_key)
            train.append(Unit("train", key, f"train {variant.name} seed {seed}",
                              {"config": config, "variant": variant.name, "seed": seed}, (f"collect-{data_key}",)))
            for mode in _modes(spec, cfg):
                for ratio in spec.eval.imagination_ratios:
                    for weather in weathers:
                        ev = {"train": key, "settings": settings, "weather": weather, "seed": seed, "mode": mode,
                              "imagination_ratio": ratio, "noise": spec.eval.noise, "bev_iou": spec.eval.bev_iou,
                              "profile": profile, **driving}
                        evaluate.append(Unit("evaluate", digest(ev),
                                             f"evaluate {variant.name} seed {seed} {mode} r={ratio:g} {weather}",
                                             {**ev, "variant": variant.name}, (f"train-{key}",)))
            if suite is not None:
                sk = {"train": key, **suite, "seed": seed}
                skills.append(Unit("skills", digest(sk), f"skills {variant.name} seed {seed}",
                                   {**sk, "variant": variant.name}, (f"train-{key}",)))
    return Plan(spec, profile, {"collect": list(collect.values()), "train": train, "evaluate": evaluate,
                                "skills": skills})


def _suite(spec: Spec, profile: str, driving: dict) -> dict | None:
    """What a skills unit drives, beside its agent: the skills (empty: every shipped one), the
    instances of each (None: all), the skill files' text, the profile, the batch and the scoring
    rules; None without the spec's skills key."""
    if spec.skills is None:
        return None
    names = list(spec.skills.skills)
    return {"skills": names, "instances": spec.skills.instances, "files": digest(texts(names)), "profile": profile,
            **{k: v for k, v in driving.items() if k != "repeats"}}


def _sets_threads(overrides: tuple[str, ...]) -> bool:
    return any(o.lstrip("+~").split("=", 1)[0] == "train.threads" for o in overrides)


def _modes(spec: Spec, cfg: DictConfig) -> tuple[str, ...]:
    """A single-frame model has no state to carry: its deployment modes are all the same one."""
    return spec.eval.modes if cfg.model.get("recurrent", True) else spec.eval.modes[:1]


def _routes(town: str, routes: tuple[int, ...] | None, limit: int | None) -> list[int]:
    from benchmark.sim.env import road_map_of

    chosen = list(routes) if routes is not None else list(range(len(road_map_of(town).town.routes)))
    return chosen[:limit] if limit else chosen


def unit_from(data: dict) -> Unit:
    return Unit(data["stage"], data["key"], data["name"], data["payload"], tuple(data["after"]))


def unit_to(unit: Unit) -> dict:
    return asdict(unit)


def run_dir(cache: Path, train_key: str) -> Path:
    return cache / "runs" / train_key
