"""What a unit costs, from the wall times of the records already made: the same unit's own record
first (a unit run again with --force), else the median over records of the same kind on the same
profile (a training per step of the same model config and camera size, then of the same config at
other camera sizes by its pixels, then of the same model; an evaluation per route of the same agent;
a skills unit per instance of the same agent; a collection per frame), else the profile's cost
figure (benchmark/conf/profile; for a skills unit SKILL_INSTANCE_S, as the profiles' figures are part
of the ci training keys). The records are every spec's under the results folder, so a spec never
run before is priced by what its models cost in the others (a record another spec copied counts
once). Records made on this machine's CPU (as their `kernels.cpu` names it) price first: one small
MILE training took 2.5x longer on one 2-core machine than on another (docs/speed.md)."""

from __future__ import annotations

import json
import statistics
from collections import defaultdict
from dataclasses import dataclass, field
from pathlib import Path

from benchmark.specs.plan import Unit
from benchmark.specs.records import read_json
from benchmark.specs.skill_files import instance_count

SOURCES = ("record", "similar", "profile")  # the unit's own record, records of its kind, the profile figure
FOUND_S = 1e-3  # seconds per frame under which a collection found its data in the cache (a frame takes ms)
# seconds per skill instance where no skills record of the agent exists: small's expert drives one in
# 0.18 s, a camera agent in 0.6 s (docs/speed.md); a learned model's forward passes cost more
SKILL_INSTANCE_S = 1.0


def _model_key(config: dict) -> str:
    return json.dumps(config["model"], sort_keys=True)


def _pixels(config: dict) -> int:
    camera = config["sensors"]["camera"]
    return int(camera["height"]) * int(camera["width"])


def _by_pixels(measured: dict[int, list[float]], pixels: int) -> float:
    """Seconds per step at `pixels`: the median measured there, else from the medians measured at
    other camera sizes, a line through them (a step's cost is a fixed part and a part per pixel),
    or, from one size alone, proportional to the pixels. A slope is never negative (timing noise),
    and a smaller size than any measured costs at least its pixels' share of the smallest."""
    if measured.get(pixels):
        return statistics.median(measured[pixels])
    points = sorted((px, statistics.median(v)) for px, v in measured.items())
    if len(points) == 1:
        (px, sec), = points
        return sec * pixels / px
    xs, ys = zip(*points)
    mx, my = statistics.fmean(xs), statistics.fmean(ys)
    slope = max(0.0, sum((x - mx) * (y - my) for x, y in points) / sum((x - mx) ** 2 for x in xs))
    return max(my + slope * (pixels - mx), ys[0] * min(1.0, pixels / xs[0]))


def training_steps(config: dict) -> int:
    """A training's steps, its on-policy rounds' included."""
    rounds = config["model"].get("on_policy") or {}
    return config["train"]["steps"] + rounds.get("rounds", 0) * rounds.get("steps", 0)


def _routes(payload: dict) -> int:
    """Routes an evaluation drives: its settings' routes, each `repeats` times."""
    return sum(len(s["routes"]) for s in payload.get("settings", [])) * payload.get("repeats", 1)


def _instances(payload: dict) -> int:
    """Instances a skills unit drives: the first `instances` of each of its skills."""
    return instance_count(tuple(payload["skills"]), payload["instances"])


def _frames(payload: dict) -> int:
    data = payload["config"]["data"]
    return data["episodes"] * data["frames"]


@dataclass
class CostModel:
    """Seconds per unit of work, by what was measured on this profile."""
    profile_cost: dict  # the profile's figures: collect, train (per training), route
    profile_steps: int  # the steps the profile's train figure is for
    own: dict[str, list[float]] = field(default_factory=lambda: defaultdict(list))  # unit key -> wall seconds
    per_step_size: dict[str, dict[int, list[float]]] = field(  # model config -> camera pixels -> s/step
        default_factory=lambda: defaultdict(lambda: defaultdict(list)))
    per_step_name: dict[str, list[float]] = field(default_factory=lambda: defaultdict(list))  # model name
    per_route: dict[str, list[float]] = field(default_factory=lambda: defaultdict(list))  # agent
    per_instance: dict[str, list[float]] = field(default_factory=lambda: defaultdict(list))  # agent: skills
    per_frame: list[float] = field(default_factory=list)
    agents: dict[str, str] = field(default_factory=dict)  # train key -> model name
    here: CostModel | None = None  # the same, from the records made on this CPU alone

    @classmethod
    def from_records(cls, results: Path, profile: str, profile_cost: dict, profile_steps: int,
                     cpu: str | None = None) -> CostModel:
        """`results`: the folder of results/<spec>/<profile>/ record folders; `cpu`: this machine's
        (benchmark.kernels.cpu_name), whose records price a unit before the others'."""
        paths = sorted(Path(results).glob(f"*/{profile}/*.json"))
        records = list({(r["stage"], r["hash"], r.get("finished_at")): r for path in paths
                        if (r := read_json(path)) and r.get("status") == "done" and r.get("wall_seconds")}.values())
        model = cls._of(records, profile_cost, profile_steps)
        same = [r for r in records if (r.get("kernels") or {}).get("cpu") == cpu]
        if cpu and same and len(same) < len(records):
            model.here = cls._of(same, profile_cost, profile_steps)
            model.here.agents = model.agents  # one map: a training made elsewhere names its evaluations' agent
        return model

    @classmethod
    def _of(cls, records: list[dict], profile_cost: dict, profile_steps: int) -> CostModel:
        model = cls(dict(profile_cost), profile_steps)
        for r in records:
            if r["stage"] == "train":
                model.agents[r["hash"]] = r["payload"]["config"]["model"]["name"]
        for r in records:
            # a training resumed after a kill records the seconds of its last process; its log counts them all
            seconds = max(float(r["wall_seconds"]), (r.get("metrics") or {}).get("train_seconds", 0))
            payload = r["payload"]
            if r["stage"] == "collect" and seconds / _frames(payload) <= FOUND_S:
                continue
            model.own[r["hash"]].append(seconds)
            if r["stage"] == "train":
                config = payload["config"]
                model.per_step_size[_model_key(config)][_pixels(config)].append(seconds / training_steps(config))
                model.per_step_name[config["model"]["name"]].append(seconds / training_steps(config))
            elif r["stage"] == "evaluate" and _routes(payload):
                model.per_route[model.agent(payload)].append(seconds / _routes(payload))
            elif r["stage"] == "skills" and (r.get("metrics") or {}).get("instances"):
                model.per_instance[model.agent(payload)].append(seconds / r["metrics"]["instances"])
            elif r["stage"] == "collect":
                model.per_frame.append(seconds / _frames(payload))
        return model

    def know(self, trainings: list[Unit]) -> None:
        """Name the models of trainings not run yet, so that their evaluations are priced too."""
        for unit in trainings:
            self.agents.setdefault(unit.key, unit.payload["config"]["model"]["name"])

    def agent(self, payload: dict) -> str:
        """An evaluation's or a skills unit's agent: its trained model's name, or its privileged row's."""
        return self.agents.get(payload["train"], "?") if "train" in payload else payload.get("agent", "?")

    def seconds(self, unit: Unit) -> tuple[float, str]:
        """(estimated wall seconds, source: one of SOURCES)."""
        if self.here is not None and (found := self.here.seconds(unit))[1] != "profile":
            return found
        if self.own.get(unit.key):
            return statistics.median(self.own[unit.key]), "record"
        p = unit.payload
        if unit.stage == "train":
            config = p["config"]
            steps = training_steps(config)
            if self.per_step_size.get(_model_key(config)):  # the same model, at this camera size or others
                return _by_pixels(self.per_step_size[_model_key(config)], _pixels(config)) * steps, "similar"
            if self.per_step_name.get(name := config["model"]["name"]):
                return statistics.median(self.per_step_name[name]) * steps, "similar"
            return self.profile_cost["train"] * steps / self.profile_steps, "profile"
        if unit.stage == "evaluate":
            routes = _routes(p)
            if self.per_route.get(self.agent(p)):
                return statistics.median(self.per_route[self.agent(p)]) * routes, "similar"
            return self.profile_cost["route"] * routes, "profile"
        if unit.stage == "skills":
            if self.per_instance.get(self.agent(p)):
                return statistics.median(self.per_instance[self.agent(p)]) * _instances(p), "similar"
            return SKILL_INSTANCE_S * _instances(p), "profile"
        if self.per_frame:
            return statistics.median(self.per_frame) * _frames(p), "similar"
        return self.profile_cost[unit.stage], "profile"
