"""Regression check: a fixed set of ci-profile specs, run fresh, against committed reference records.

python -m benchmark.regression [--update] [--reference DIR] [--spec NAME] [--keep DIR] [--max-parallel N]
(or `nox -s regression [-- --update]`)

Every unit of SPECS (seeds SEEDS) runs from scratch in its own temporary records and cache folders
(expert data collection included, so the simulator and sensors are exercised too), then each
metric of TOLERANCES is compared with results/reference/ci/<spec>.json, unit by unit. The ci profile
computes with portable kernels (benchmark/kernels.py), so one reference holds on every x86-64 CPU. A metric
out of tolerance, missing on either side, or a unit only one side has, fails the check (exit 1)
with a table of what moved; a missing reference exits 2. `--update` rewrites the reference from
the fresh run (after an intended change, e.g. of MILE's default config) and prints what changed.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from benchmark.cores import usable_cores

if TYPE_CHECKING:
    from benchmark.specs.plan import Plan, Unit

os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")  # before torch starts its thread pool


PROFILE = "ci"
SPECS = ("components", "deployment")  # Table 2 (every model switch + the expert), Table 3 (deployment modes)
# One seed: every stage and code path runs once and the runs are deterministic; a second seed
# doubles the time (18 min instead of 5.5 on 2 shared cores, measured) for seed handling alone.
SEEDS = (0,)


@dataclass(frozen=True)
class Tolerance:
    """A metric passes when |now - reference| <= abs + rel * |reference| (NaN equals only NaN)."""

    abs: float = 0.0
    rel: float = 0.0
    unit: str = ""  # what the metric is measured in, for the table

    def allows(self, reference: float, now: float) -> bool:
        if math.isnan(reference) or math.isnan(now):
            return math.isnan(reference) and math.isnan(now)
        return abs(now - reference) <= self.abs + self.rel * abs(reference)

    def text(self) -> str:
        parts = ([f"{self.abs:g}"] if self.abs or not self.rel else []) + ([f"{self.rel:.0e} rel"] if self.rel else [])
        return "±" + " + ".join(parts)


# Metric -> tolerance. Everything here is deterministic for a fixed seed: collection seeds every
# episode, training is fp32 on one thread with seeded batches (benchmark/train/loop.py), closed-loop
# driving replays the same world with the same weights, and the portable kernels give the same
# floats on every x86-64 CPU (the matrix of emulated CPUs in docs/reliability.md matched bit for
# bit), so the slack only absorbs last-digit float differences, never a real change. A torch build
# other than .ci/constraints.txt may need `--update`.
# Not compared: inference_hz (wall-clock, depends on the machine and its load) and steps (fixed by
# the config, which the unit's hash pins).
TOLERANCES: dict[str, Tolerance] = {
    # collect: integer counts of the expert's data set; any change is a simulator or sensor change
    "shards": Tolerance(0, unit="episodes"),
    "frames": Tolerance(0, unit="frames"),
    # train, open loop on the held-out shards: continuous values that move with any change of the
    # model, losses or data; relative, as their scales differ by orders (KL ~50, action L1 ~0.02)
    "final_loss": Tolerance(1e-6, 1e-4, "loss"),
    "val_action_l1": Tolerance(1e-6, 1e-4, "L1"),
    "val_kl": Tolerance(1e-6, 1e-4, "nats"),
    "val_bev_iou": Tolerance(1e-6, 1e-4, "IoU"),
    # a correlation that can sit at 0 (constant steering): absolute only
    "val_steer_corr": Tolerance(1e-4, unit="corr."),
    # evaluate, closed loop: means over routes of deterministic rollouts; an absolute slack far
    # below one route's worth (a single infraction moves DS by several points)
    "driving_score": Tolerance(1e-6, unit="%"),
    "route_completion": Tolerance(1e-6, unit="%"),
    "infraction_penalty": Tolerance(1e-6, unit="%"),
    "reward": Tolerance(1e-6, unit="reward"),
    "norm_reward": Tolerance(1e-6, unit="reward/step"),
    "red_light_per_km": Tolerance(1e-6, unit="/km"),
    "vehicle_collision_per_km": Tolerance(1e-6, unit="/km"),
    "pedestrian_collision_per_km": Tolerance(1e-6, unit="/km"),
    "bev_iou": Tolerance(1e-6, 1e-4, "IoU"),  # decoded while driving, in specs with eval.bev_iou
    # skills, in specs with a skills key (--verify): instances passed, a count of deterministic drives
    "passes": Tolerance(0, unit="instances"),
}


class RegressionError(RuntimeError):
    """The fresh run could not produce every record (a unit failed): nothing is compared or written."""


@dataclass(frozen=True)
class Row:
    """One metric of one unit, compared."""

    spec: str
    unit: str
    metric: str
    reference: float | None  # None: the reference lacks it
    now: float | None  # None: the fresh run lacks it

    @property
    def tolerance(self) -> Tolerance:
        return TOLERANCES[self.metric]

    @property
    def ok(self) -> bool:
        if self.reference is None or self.now is None:
            return False
        return self.tolerance.allows(self.reference, self.now)


# ---------------------------------------------------------------- fresh run
def run_fresh(work: Path, max_parallel: int, specs: tuple[str, ...] = SPECS) -> dict[str, dict]:
    """Every spec of `specs` on PROFILE with its records under work/results and one shared cache
    (work/cache: a model two specs train is trained once); returns spec -> snapshot."""
    from benchmark.specs.launchers import load_launcher
    from benchmark.specs.paths import SPECS_DIR
    from benchmark.specs.plan import expand
    from benchmark.specs.records import read_json
    from benchmark.specs.runner import run_plan, summary_text
    from benchmark.specs.schema import load_spec
    from benchmark.specs.units import Context

    launcher = load_launcher("local")
    out = {}
    for name in specs:
        spec = load_spec(SPECS_DIR / f"{name}.yaml")
        plan = expand(spec, PROFILE, SEEDS)
        results = work / "results" / spec.spec / PROFILE
        ctx = Context(str(results), str(work / "cache"), spec.spec, spec.version, PROFILE)
        start = time.perf_counter()
        reports = run_plan(plan, ctx, launcher, max_parallel, quiet=True)
        if any(r.failed or r.blocked for r in reports.values()):
            raise RegressionError(f"{name}: the fresh run failed\n{summary_text(reports, results)}")
        print(f"{name}: {len(plan.all())} units in {time.perf_counter() - start:.0f} s", flush=True)
        native = [u.name for u in plan.all()
                  if (read_json(results / f"{u.id}.json") or {}).get("kernels", {}).get("aten") != "default"]
        if native:
            raise RegressionError(f"{name}: {len(native)} unit(s) did not compute with portable kernels, "
                                  f"e.g. {native[0]}: a reference holds only for the ci profile's kernels")
        out[name] = snapshot(plan, results)
    return out


def snapshot(plan: Plan, results: Path) -> dict:
    """The compact reference of a plan's records: per unit its hash and the compared metrics (a
    unit without a finished record is left out, and so reads as missing)."""
    from benchmark.specs.records import git_state, read_json

    units = {}
    for unit in plan.all():
        record = read_json(results / f"{unit.id}.json") or {}
        if record.get("status") != "done":
            continue
        metrics = record["metrics"]
        units[label(plan, unit)] = {"hash": unit.key,
                                    "metrics": {k: metrics[k] for k in TOLERANCES if k in metrics}}
    seeds = sorted({u.payload["seed"] for u in plan.units["evaluate"] if "seed" in u.payload})
    return {"spec": plan.spec.spec, "spec_version": plan.spec.version, "seeds": seeds, "git": git_state(),
            "units": units}


def label(plan: Plan, unit: Unit) -> str:
    """A unit's name in the reference: its readable name, except a collection's (which carries its
    data hash): `collect data N`, so that a changed data config reads as changed metrics."""
    if unit.stage == "collect":
        return f"collect data {plan.units['collect'].index(unit)}"
    return unit.name


# ---------------------------------------------------------------- comparison
def compare(reference: dict, now: dict) -> list[Row]:
    """Every metric with a tolerance of every unit either side has: the reference's order, then
    what only the fresh run has."""
    rows = []
    ref_units, now_units = reference["units"], now["units"]
    for unit in [*ref_units, *(u for u in now_units if u not in ref_units)]:
        ref = ref_units.get(unit, {}).get("metrics", {})
        new = now_units.get(unit, {}).get("metrics", {})
        for metric in [m for m in [*ref, *(m for m in new if m not in ref)] if m in TOLERANCES]:
            rows.append(Row(now["spec"], unit, metric, ref.get(metric), new.get(metric)))
    return rows


def notes(reference: dict, now: dict) -> list[str]:
    """What changed around the metrics (not failures by themselves): spec version, unit hashes."""
    out = []
    if reference["spec_version"] != now["spec_version"]:
        out.append(f"{now['spec']}: spec version {reference['spec_version']} -> {now['spec_version']}")
    changed = [u for u, data in now["units"].items()
               if u in reference["units"] and reference["units"][u]["hash"] != data["hash"]]
    if changed:
        out.append(f"{now['spec']}: the config of {len(changed)} unit(s) changed since the reference "
                   f"({origin(reference)}), e.g. {', '.join(changed[:3])}")
    return out


def origin(reference: dict) -> str:
    """The commit a reference was made at, and whether the checkout had uncommitted changes."""
    git = reference.get("git") or {}
    return f"commit {(git.get('commit') or 'unknown')[:10]}" + (" (with uncommitted changes)" if git.get("dirty") else "")


def _number(value: float | None) -> str:
    return "missing" if value is None else f"{value:.8g}"


def table(rows: list[Row]) -> str:
    """A fixed-width table: unit, metric [measured in], reference, now, difference, tolerance."""
    head = ("unit", "metric", "reference", "now", "now - ref", "tolerance")
    body = []
    for r in rows:
        diff = "" if r.reference is None or r.now is None else f"{r.now - r.reference:+.3g}"
        body.append((f"{r.spec}: {r.unit}", f"{r.metric} [{r.tolerance.unit}]", _number(r.reference),
                     _number(r.now), diff, r.tolerance.text()))
    widths = [max(len(line[i]) for line in [head, *body]) for i in range(len(head))]

    def fmt(line: tuple[str, ...]) -> str:  # names left-aligned, numbers right-aligned
        return "  ".join(c.ljust(w) if i < 2 else c.rjust(w) for i, (c, w) in enumerate(zip(line, widths))).rstrip()

    return "\n".join([fmt(head), "  ".join("-" * w for w in widths), *map(fmt, body)])


# ---------------------------------------------------------------- reference files
def reference_path(folder: Path, spec: str) -> Path:
    return folder / f"{spec}.json"


def load_reference(folder: Path, spec: str) -> dict | None:
    from benchmark.specs.records import read_json

    return read_json(reference_path(folder, spec))


def write_reference(folder: Path, snap: dict) -> None:
    """One small JSON per spec, one line per unit, so a `git diff` of an update reads unit by unit."""
    meta = [f" {json.dumps(k)}: {json.dumps(v, sort_keys=True)}" for k, v in snap.items() if k != "units"]
    units = [f"  {json.dumps(u)}: {json.dumps(data, sort_keys=True)}" for u, data in snap["units"].items()]
    text = "{\n" + ",\n".join([*meta, ' "units": {\n' + ",\n".join(units) + "\n }"]) + "\n}\n"
    folder.mkdir(parents=True, exist_ok=True)
    path = reference_path(folder, snap["spec"])
    tmp = path.with_name(f".{path.name}.tmp")
    tmp.write_text(text)
    os.replace(tmp, path)


def update(folder: Path, fresh: dict[str, dict]) -> str:
    """Write the fresh snapshots as the reference; returns what changed, metric by metric."""
    out = []
    for spec, snap in fresh.items():
        old = load_reference(folder, spec)
        write_reference(folder, snap)
        if old is None:
            n = sum(len(u["metrics"]) for u in snap["units"].values())
            out.append(f"{spec}: new reference, {len(snap['units'])} units, {n} metrics")
            continue
        rows = compare(old, snap)
        moved = [r for r in rows if r.reference != r.now and not _both_nan(r)]
        out += notes(old, snap)
        out.append(f"{spec}: {len(moved)} of {len(rows)} metrics changed"
                   + (f", {sum(not r.ok for r in moved)} beyond tolerance" if moved else ""))
        if moved:
            out.append(table(moved))
    return "\n".join(out)


def _both_nan(row: Row) -> bool:
    return row.reference is not None and row.now is not None and math.isnan(row.reference) and math.isnan(row.now)


def check(folder: Path, fresh: dict[str, dict]) -> tuple[int, str]:
    """(exit code, report): 0 all within tolerance, 1 some metric is not, 2 a reference is missing."""
    missing = [s for s in fresh if load_reference(folder, s) is None]
    if missing:
        return 2, (f"no reference for {', '.join(missing)} in {folder}: "
                   "create it with `python -m benchmark.regression --update` (nox -s regression -- --update)")
    rows, out, origins = [], [], []
    for spec, snap in fresh.items():
        ref = load_reference(folder, spec)
        rows += compare(ref, snap)
        out += notes(ref, snap)
        origins.append(f"{spec} from {origin(ref)}")
    out.insert(0, f"reference {folder}: {'; '.join(origins)}")
    bad = [r for r in rows if not r.ok]
    if bad:
        out += [f"REGRESSION: {len(bad)} of {len(rows)} metrics out of tolerance", table(bad),
                "if the change is intended: python -m benchmark.regression --update"]
        return 1, "\n".join(out)
    out.append(f"OK: all {len(rows)} metrics of {sum(len(s['units']) for s in fresh.values())} units "
               f"({', '.join(fresh)}) match the reference")
    return 0, "\n".join(out)


def check_one(records: dict, fresh: dict, name: str) -> tuple[int, str]:
    """(exit code, report) of one spec's fresh snapshot against the snapshot of its `records`
    (named `name` in the report): 0 every metric reproduced within tolerance, 1 not."""
    rows = compare(records, fresh)
    bad = [r for r in rows if not r.ok]
    if not records["units"]:
        return 1, f"nothing to verify: {name} hold no finished record of this plan"
    if bad:
        return 1, "\n".join([f"NOT REPRODUCED: {len(bad)} of {len(rows)} metrics differ from {name}", table(bad)])
    return 0, f"OK: all {len(rows)} metrics of {len(fresh['units'])} units reproduce {name}"


# ---------------------------------------------------------------- command line
def parser() -> argparse.ArgumentParser:
    from benchmark.specs.paths import REPO

    ap = argparse.ArgumentParser(prog="python -m benchmark.regression", description=__doc__.splitlines()[0])
    ap.add_argument("--update", action="store_true", help="rewrite the reference from the fresh run")
    ap.add_argument("--reference", type=Path, default=REPO / "results" / "reference" / PROFILE,
                    help=f"reference folder (default results/reference/{PROFILE})")
    ap.add_argument("--keep", type=Path, default=None,
                    help="run in this (new or empty) folder and keep its records and checkpoints (default: a temporary one)")
    ap.add_argument("--spec", action="append", choices=SPECS, default=None,
                    help="check only this spec (repeatable; default: all of them)")
    ap.add_argument("--max-parallel", type=int, default=usable_cores(), help="jobs at once (default: the cores this process may use)")
    return ap


def main(argv: list[str] | None = None) -> int:
    args = parser().parse_args(argv)
    if args.max_parallel < 1:
        print(f"error: --max-parallel: must be at least 1, got {args.max_parallel}", file=sys.stderr)
        return 2
    if args.keep is not None and args.keep.exists() and any(args.keep.iterdir()):
        print(f"error: --keep {args.keep}: not empty (the check runs fresh)", file=sys.stderr)
        return 2
    specs = tuple(args.spec or SPECS)
    start = time.perf_counter()
    try:
        if args.keep is not None:
            fresh = run_fresh(args.keep, args.max_parallel, specs)
        else:
            with tempfile.TemporaryDirectory(prefix="mile-bench-regression-") as work:
                fresh = run_fresh(Path(work), args.max_parallel, specs)
    except RegressionError as err:
        print(f"error: {err}", file=sys.stderr)
        return 1
    if args.update:
        print(update(args.reference, fresh))
        print(f"wrote the reference to {args.reference} ({time.perf_counter() - start:.0f} s)")
        return 0
    code, report = check(args.reference, fresh)
    print(report)
    print(f"regression check: {time.perf_counter() - start:.0f} s")
    return code


if __name__ == "__main__":
    sys.exit(main())
