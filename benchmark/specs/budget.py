"""A run within a time budget, depth first: each model is trained and driven through all its
evaluations (and its skills) before the next starts, a spec's rows in order with all their seeds, so that whatever
the budget allows leaves whole models' records to commit. Models go in waves of as many as run at
once (two 1-thread trainings on 2 cores); a wave starts only when its measured cost fits in what
is left, so the run stops before the budget, never in a unit. A rerun, here or on another machine
with the committed records, continues where the records end (runner.statuses: a finished model
whose checkpoint is gone is trained again only when one of its evaluations is missing).
"""

from __future__ import annotations

import re
import time
from dataclasses import dataclass, fields

from benchmark.specs.costs import CostModel
from benchmark.specs.launchers import LauncherConfig
from benchmark.specs.plan import STAGES, Plan, Unit
from benchmark.specs.runner import StageReport, run_plan, statuses
from benchmark.specs.units import Context

UNITS = {"s": 1, "m": 60, "h": 3600}
OWN = STAGES[1:]  # a model's own units: every stage after the collections, which models share


def parse_budget(text: str) -> float:
    """'150m', '2h', '1h30m', '90s' -> seconds; raises ValueError with what is allowed."""
    parts = re.fullmatch(r"(?:(\d+(?:\.\d+)?)h)?(?:(\d+(?:\.\d+)?)m)?(?:(\d+(?:\.\d+)?)s)?", text.strip())
    if not text.strip() or parts is None or not any(parts.groups()):
        raise ValueError(f"--budget: expected a duration such as 150m, 2h or 1h30m, got {text!r}")
    return sum(float(v) * UNITS[u] for v, u in zip(parts.groups(), "hms") if v)


@dataclass
class Model:
    """A spec row's seed: its training (none for a privileged row), its evaluations and its skills
    unit (a privileged row's with its first seed)."""
    name: str
    units: list[Unit]


def models(plan: Plan) -> list[Model]:
    """The plan's models in depth-first order: the spec's rows, each with all its seeds."""
    out = []
    for variant in plan.spec.variants:
        seeds = sorted({u.payload["seed"] for u in plan.units["evaluate"] if u.payload["variant"] == variant.name})
        for seed in seeds:
            units = [u for stage in OWN for u in plan.units[stage]
                     if u.payload.get("variant") == variant.name and u.payload.get("seed") == seed]
            out.append(Model(f"{variant.name} seed {seed}", units))
    return out


def subplan(plan: Plan, chosen: list[Model]) -> Plan:
    """The plan of `chosen` models, with the collections their trainings need."""
    units = [u for m in chosen for u in m.units]
    needs = {dep for u in units for dep in u.after}
    return Plan(plan.spec, plan.profile, {"collect": [u for u in plan.units["collect"] if u.id in needs],
                                          **{stage: [u for u in units if u.stage == stage] for stage in OWN}})


def wave_seconds(plan: Plan, todo: set[str], costs: CostModel, at_once: int) -> float:
    """Wall seconds of a wave: its collections, its trainings side by side, then its evaluations
    and skills units `at_once` at a time."""
    seconds = {stage: [costs.seconds(u)[0] for u in plan.units[stage] if u.id in todo] for stage in STAGES}
    return (sum(seconds["collect"]) + max(seconds["train"], default=0.0)
            + (sum(seconds["evaluate"]) + sum(seconds["skills"])) / at_once)


def run_budgeted(plan: Plan, ctx: Context, launcher: LauncherConfig, max_parallel: int, budget: float,
                 costs: CostModel, rerun_failed: bool = False) -> tuple[dict[str, StageReport], list[str]]:
    """Run `plan` in depth-first waves while their estimated cost fits in `budget` seconds; the
    reports of what ran, and the names of the models left for a later run."""
    start = time.perf_counter()
    costs.know(plan.units["train"])
    reports = {stage: StageReport() for stage in STAGES}
    queue = models(plan)
    while queue:
        state = statuses(plan, ctx, rerun_failed)
        todo = {uid for uid, s in state.items() if s == "todo"}
        queue = [m for m in queue if any(u.id in todo for u in m.units)]
        if not queue:
            break
        left = budget - (time.perf_counter() - start)
        wave = queue[:max_parallel]
        while wave and wave_seconds(subplan(plan, wave), todo, costs, max_parallel) > left:
            wave = wave[:-1]
        if not wave:
            need = wave_seconds(subplan(plan, queue[:1]), todo, costs, max_parallel)
            print(f"budget: stopping before {queue[0].name} (estimated {need / 60:.0f} min, {max(left, 0) / 60:.0f} min "
                f"left); {len(queue)} model(s) left for a rerun")
            break
        print(f"budget: {', '.join(m.name for m in wave)} ({left / 60:.0f} min left)")
        for stage, report in run_plan(subplan(plan, wave), ctx, launcher, max_parallel, rerun_failed).items():
            for f in fields(StageReport):  # counts add up, lists of names and records join
                setattr(reports[stage], f.name, getattr(reports[stage], f.name) + getattr(report, f.name))
        queue = queue[len(wave):]  # a model that failed is shown at the end; the others go on
    return reports, [m.name for m in queue]
