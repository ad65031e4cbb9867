"""The runner: a plan's stages in order (collect -> train -> evaluate -> skills), each stage's units
through a launcher, skipping the units whose records are current. A killed run loses at most
the unit in flight (and training resumes from its last checkpoint); a failed unit is shown at
the end and blocks only the units that need it.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path


from benchmark.progress import progress
from benchmark.specs.costs import SOURCES, CostModel
from benchmark.specs.launchers import LauncherConfig, launch
from benchmark.specs.plan import STAGES, Plan, Unit, run_dir
from benchmark.specs.records import read_json
from benchmark.specs.units import DRIVES, Context, adopt, is_current, shared_record


@dataclass
class StageReport:
    total: int = 0
    cached: int = 0
    ran: int = 0
    failed: list[dict] = field(default_factory=list)  # records of failed or interrupted units
    blocked: list[str] = field(default_factory=list)  # names of units whose inputs failed


def status(unit: Unit, ctx: Context, rerun_failed: bool) -> str:
    """cached | shared (another spec's run made it: units.shared_record) | failed (kept: a
    deterministic error would repeat) | todo, by the unit's own record."""
    record = read_json(ctx.record_path(unit))
    if not ctx.force and is_current(record, unit, ctx):
        return "cached"
    if not ctx.force and shared_record(unit, ctx) is not None:
        return "shared"
    if record is not None and record.get("hash") == unit.key and record.get("status") == "failed" \
            and not rerun_failed and not ctx.force:
        return "failed"
    return "todo"


def statuses(plan: Plan, ctx: Context, rerun_failed: bool = False) -> dict[str, str]:
    """Unit id -> status. A cached training whose checkpoint is not in the cache (its record came
    with the repository) runs again only when an evaluation or a skills unit still to run needs its
    weights."""
    out = {u.id: status(u, ctx, rerun_failed) for u in plan.all()}
    needed = {f"train-{u.payload['train']}" for stage in DRIVES for u in plan.units[stage]
              if out[u.id] == "todo" and "train" in u.payload}
    for unit in plan.units["train"]:
        weights = run_dir(Path(ctx.cache), unit.key) / "checkpoint.pt"
        if unit.id in needed and out[unit.id] in ("cached", "shared") and not weights.exists():
            out[unit.id] = "todo"
    return out


def estimate(plan: Plan, ctx: Context, costs: CostModel, rerun_failed: bool = False) -> dict[str, dict]:
    """Per stage: units, cached, to run, the estimated seconds of what is to run, and how many of
    those units each source priced (benchmark/specs/costs.py)."""
    out, state_of = {}, statuses(plan, ctx, rerun_failed)
    costs.know(plan.units["train"])
    for stage in STAGES:
        units = plan.units[stage]
        states = [state_of[u.id] for u in units]
        todo = [u for u, state in zip(units, states) if state == "todo"]
        priced = [costs.seconds(u) for u in todo]
        out[stage] = {"units": len(units), "cached": states.count("cached") + states.count("shared"),
                      "todo": len(todo),
                      "seconds": sum(s for s, _ in priced),
                      "sources": {src: n for src in SOURCES if (n := sum(1 for _, s in priced if s == src))}}
    return out


STATES = {"cached": "done", "shared": "done", "failed": "failed", "todo": "missing"}


def stale_records(plan: Plan, ctx: Context) -> list[Path]:
    """Records in the spec's results folder whose unit is not in the plan: made by an older config,
    data version or scoring version. Nothing renders them (report.frame reads the plan's units)."""
    ids = {u.id for u in plan.all()}
    return sorted(p for p in Path(ctx.results).glob("*.json") if p.stem not in ids)


def plan_status(plan: Plan, ctx: Context, costs: CostModel, stale: bool = True) -> str:
    """One line per unit (stage, done / missing / failed, its name, the measured cost of a missing
    one), the stale records, and the cost to finish; `stale=False` for a plan of some variants."""
    state_of = statuses(plan, ctx)
    costs.know(plan.units["train"])
    lines, todo = [], 0.0
    for unit in plan.all():
        state = STATES[state_of[unit.id]]
        cost = ""
        if state != "done":
            seconds, source = costs.seconds(unit)
            todo += seconds
            cost = f"{seconds / 60:6.1f} min ({source})"
        lines.append(f"  {unit.stage:>8}  {state:<7}  {unit.name:<58} {cost}")
    counts = {s: sum(1 for u in plan.all() if STATES[state_of[u.id]] == s) for s in ("done", "missing", "failed")}
    old = stale_records(plan, ctx) if stale else []
    lines += [f"  {'record':>8}  stale    {p.name}" for p in old]
    lines.append(f"{plan.spec.spec} on {plan.profile}: {counts['done']} done, {counts['missing']} missing, "
                 f"{counts['failed']} failed" + (f", {len(old)} stale" if stale else "")
                 + f"; to finish: about {todo / 3600:.1f} h of work")
    return "\n".join(lines)


def run_plan(plan: Plan, ctx: Context, launcher: LauncherConfig, max_parallel: int,
             rerun_failed: bool = False, quiet: bool = False) -> dict[str, StageReport]:
    reports: dict[str, StageReport] = {}
    bad: set[str] = set()  # unit ids that failed or were blocked
    for stage in STAGES:
        state_of = statuses(plan, ctx, rerun_failed)  # after the stage before: a retrained model's evaluations
        units = plan.units[stage]
        report = reports[stage] = StageReport(total=len(units))
        todo = []
        for unit in units:
            if any(dep in bad for dep in unit.after):
                report.blocked.append(unit.name)
                bad.add(unit.id)
                continue
            state = state_of[unit.id]
            if state == "shared":  # copied now; todo if the other spec's record went stale meanwhile
                state = "cached" if adopt(unit, ctx) else "todo"
            if state == "cached":
                report.cached += 1
            elif state == "failed":
                report.failed.append(read_json(ctx.record_path(unit)))
                bad.add(unit.id)
            else:
                todo.append(unit)
        bar = progress(len(units), f"{stage:>8}", "unit", disable=quiet, initial=len(units) - len(todo))

        def done(unit: Unit, record: dict) -> None:
            if record.get("status") == "done":
                report.ran += 1
            else:
                report.failed.append(record)
                bad.add(unit.id)
            bar.set_postfix_str(unit.name[-40:])
            bar.update(1)

        launch(todo, ctx, launcher, max_parallel, done)
        bar.close()
    return reports


def summary_text(reports: dict[str, StageReport], results: Path) -> str:
    lines = [f"{'stage':>9} {'units':>6} {'cached':>7} {'ran':>5} {'failed':>7} {'blocked':>8}"]
    for stage, r in reports.items():
        lines.append(f"{stage:>9} {r.total:>6} {r.cached:>7} {r.ran:>5} {len(r.failed):>7} {len(r.blocked):>8}")
    failures = [rec for r in reports.values() for rec in r.failed]
    for rec in failures:
        last = (rec.get("error") or "").strip().splitlines()[-1:] or ["(no message)"]
        lines.append(f"FAILED {rec['name']} [{rec['status']}]: {last[0]}")
        lines.append(f"       record: {results / (rec['unit'] + '.json')}")
    if failures:
        lines.append("rerun with --rerun-failed after a fix (interrupted units rerun anyway)")
    return "\n".join(lines)
