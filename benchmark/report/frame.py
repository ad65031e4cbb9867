"""A plan's evaluation records as tables: `frame_from_records`, a row per (variant, seed, mode,
imagination ratio), the metrics averaged over the weathers (each weather drives the same routes,
so this is the mean over all routes driven, as the paper reports); `routes_from_records`, a row
per route driven, for the per-route statistics (benchmark.report.bootstrap); `skills_from_records`,
a row per skill of each skills unit (benchmark.report.skills_table)."""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from benchmark.specs.plan import Plan, Unit
from benchmark.specs.records import read_json

KEYS = ["variant", "seed", "mode", "imagination_ratio"]
SKILL_COLUMNS = ["variant", "seed", "skill", "passes", "n", "act_median"]


def _record(results: Path, unit: Unit) -> dict | None:
    """The unit's finished record, None when it has no current result."""
    record = read_json(results / f"{unit.id}.json")
    return record if record is not None and record.get("status") == "done" and record.get("hash") == unit.key else None


def _evaluations(plan: Plan, results: Path):
    """(unit, its row keys, its record or None when it has no current result) per evaluation unit."""
    for unit in plan.units["evaluate"]:
        record = _record(results, unit)
        p = unit.payload
        keys = {"variant": p["variant"], "seed": p["seed"], "mode": p["mode"] or "privileged",
                "imagination_ratio": p["imagination_ratio"]}
        yield unit, keys, record


def frame_from_records(plan: Plan, results: Path) -> tuple[pd.DataFrame, list[str]]:
    """(one row per evaluated model and setting, names of the evaluation units without a result)."""
    labels = {v.name: v.label for v in plan.spec.variants}
    rows, missing = [], []
    for unit, keys, record in _evaluations(plan, results):
        if record is None:
            missing.append(unit.name)
        else:
            rows.append({**keys, **record["metrics"]})
    if not rows:
        return pd.DataFrame(columns=[*KEYS, "label"]), missing
    frame = pd.DataFrame(rows).groupby(KEYS, sort=False, dropna=False).mean(numeric_only=True).reset_index()
    frame.insert(1, "label", frame["variant"].map(labels))
    return frame, missing


def evaluations_from_records(plan: Plan, results: Path) -> pd.DataFrame:
    """One row per finished evaluation (model and weather): KEYS, its weather and its metrics, among
    them the per-km rates by the scoring rules' convention (a route's record keeps no route progress
    to recompute them per route)."""
    rows = [{**keys, "weather": unit.payload["weather"], **record["metrics"]}
            for unit, keys, record in _evaluations(plan, results) if record is not None]
    return pd.DataFrame(rows)


def routes_from_records(plan: Plan, results: Path) -> pd.DataFrame:
    """One row per route driven: KEYS, town, route, weather, repeat (0: each route is driven once
    per evaluation) and the route's scores."""
    rows = []
    for _, keys, record in _evaluations(plan, results):
        for route in (record or {}).get("routes", []):
            rows.append({**keys, "town": route["town"], "route": route["route"], "weather": route["weather"],
                         "repeat": route.get("repeat", 0),
                         **{k: v for k, v in route.items() if isinstance(v, (int, float)) and k != "seed"}})
    return pd.DataFrame(rows)


def skills_from_records(plan: Plan, results: Path) -> tuple[pd.DataFrame, list[str]]:
    """(one row per variant, seed and skill: passes, n and the median time to act over the instances
    that passed, in the records' order; names of the skills units without a result)."""
    rows, missing = [], []
    for unit in plan.units["skills"]:
        record = _record(results, unit)
        if record is None:
            missing.append(unit.name)
            continue
        rows += [{"variant": unit.payload["variant"], "seed": unit.payload["seed"], "skill": row["name"],
                  "passes": row["passes"], "n": row["n"], "act_median": row["act_median"]} for row in record["skills"]]
    return pd.DataFrame(rows, columns=SKILL_COLUMNS), missing
