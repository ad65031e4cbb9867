"""Run an experiment spec: collect -> train -> evaluate -> skills -> aggregate -> render.

python -m benchmark.run ablations/latent_dim.yaml [--profile ci|small|paper]
    [--launcher local|debug|slurm] [--seeds 0,1,2] [--variants mile,no_kl] [--results DIR] [--tables DIR]
    [--cache DIR] [--dry-run] [--status] [--budget 150m] [--force] [--rerun-failed] [--max-parallel N]
    [--partial] [--verify]

Every unit is named by the hash of its resolved config (and an evaluation also by its
checkpoint), so a rerun skips finished work, a killed run resumes, changing one variant reruns
only that variant, and a unit another spec's run made is copied from its record; a training whose
record is there but whose checkpoint is not (records come with the repository, checkpoints do
not) reruns only when an evaluation still needs it. `--verify` reruns every unit from scratch in
temporary folders and compares each metric with the records, within benchmark.regression's
tolerances. `--variants` runs some rows of a spec (one row at a time on a small machine) and
renders nothing: the run without it renders from their records. Records:
results/<spec>/<profile>/; tables and plots: paper_tables/<spec>/<profile>/; shards and
checkpoints: the cache (MILE_BENCH_CACHE, .cache/).
Exit codes: 0 done, 1 a unit failed or results are incomplete, 2 bad spec or arguments.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

from benchmark.cli import add_profile
from benchmark.cores import usable_cores

os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")  # before torch starts its thread pool


def _seeds(text: str) -> tuple[int, ...]:
    try:
        seeds = tuple(int(s) for s in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"--seeds: expected comma-separated integers such as 0,1,2, got {text!r}")
    if len(set(seeds)) != len(seeds) or any(s < 0 for s in seeds):
        raise argparse.ArgumentTypeError(f"--seeds: expected distinct non-negative integers, got {text!r}")
    return seeds


def _names(text: str) -> tuple[str, ...]:
    names = tuple(n.strip() for n in text.split(","))
    if not all(names) or len(set(names)) != len(names):
        raise argparse.ArgumentTypeError(f"--variants: expected distinct comma-separated names such as mile,no_kl, "
                                         f"got {text!r}")
    return names


def some_variants(spec, names: tuple[str, ...], path: str):
    """The spec with only the variants `names` (its hashes unchanged: a unit's key is its config's)."""
    from dataclasses import replace

    from benchmark.sim.town import unknown
    from benchmark.specs.schema import SpecError

    allowed = [v.name for v in spec.variants]
    for name in names:
        if name not in allowed:
            raise SpecError(f"{path}: --variants: " + unknown("variant", name, allowed))
    return replace(spec, variants=tuple(v for v in spec.variants if v.name in names))


def parser() -> argparse.ArgumentParser:
    from benchmark.specs.launchers import LAUNCHERS
    from benchmark.specs.paths import SPECS_DIR

    specs = ", ".join(p.name for p in sorted(SPECS_DIR.glob("*.yaml")))
    ap = argparse.ArgumentParser(prog="python -m benchmark.run", description=__doc__.splitlines()[0])
    ap.add_argument("spec", help=f"a spec file: the paper's are in ablations/ ({specs}), or one of your own "
                    "(schema: benchmark/specs/schema.py)")
    add_profile(ap)
    ap.add_argument("--launcher", default="local", help=f"one of {', '.join(LAUNCHERS)} (benchmark/conf/launcher; default local)")
    ap.add_argument("--seeds", type=_seeds, default=None, help="override the spec's seeds, e.g. 0,1,2")
    ap.add_argument("--variants", type=_names, default=None,
                    help="run only these variants (rows) of the spec, e.g. mile; renders nothing")
    ap.add_argument("--results", default="results", help="records folder (default results/)")
    ap.add_argument("--tables", default="paper_tables", help="rendered tables and plots (default paper_tables/)")
    ap.add_argument("--cache", default=None, help="shards and checkpoints (default $MILE_BENCH_CACHE or .cache/)")
    ap.add_argument("--dry-run", action="store_true", help="print the plan and its cost, run nothing")
    ap.add_argument("--budget", default=None, metavar="DURATION",
                    help="depth first within a time budget (150m, 2h, 1h30m): each model trained and driven "
                         "through all its evaluations before the next, rows with all their seeds first; stops "
                         "before the budget so the records can be committed, and a rerun continues")
    ap.add_argument("--status", action="store_true",
                    help="list each unit as done, missing or failed, the stale records (units no longer in the "
                         "plan) and the measured cost to finish; run nothing (exit 1 while any is missing or stale)")
    ap.add_argument("--force", action="store_true", help="rerun every unit, cached or not")
    ap.add_argument("--rerun-failed", action="store_true", help="rerun units whose last run failed")
    ap.add_argument("--max-parallel", type=int, default=usable_cores(), help="jobs at once (default: the cores this process may use)")
    ap.add_argument("--partial", action="store_true", help="render even if some seeds or settings are missing")
    ap.add_argument("--video", default=None, metavar="DIR",
                    help="film the failed routes of each evaluation that runs (one folder per unit; the video extra)")
    ap.add_argument("--verify", action="store_true",
                    help="rerun every unit from scratch in temporary folders and compare its metrics with the records")
    return ap


def main(argv: list[str] | None = None) -> int:
    args = parser().parse_args(argv)
    from benchmark.config import ConfigError, compose
    from benchmark.typed import PROFILE_NAMES
    from benchmark.sim.town import TownError, unknown
    from benchmark.specs.launchers import load_launcher
    from benchmark.specs.plan import expand
    from benchmark.specs.schema import SpecError, load_spec
    from benchmark.specs.units import Context

    try:
        if args.profile not in PROFILE_NAMES:
            raise SpecError(unknown("profile", args.profile, list(PROFILE_NAMES)))
        budget = None
        if args.budget is not None:
            from benchmark.specs.budget import parse_budget

            try:
                budget = parse_budget(args.budget)
            except ValueError as err:
                raise SpecError(str(err)) from None
        if args.max_parallel < 1:
            raise SpecError(f"--max-parallel: must be at least 1, got {args.max_parallel}")
        launcher = load_launcher(args.launcher)
        spec = load_spec(args.spec)
        if args.variants:
            spec = some_variants(spec, args.variants, args.spec)
        try:
            plan = expand(spec, args.profile, args.seeds)
        except SpecError as err:
            raise SpecError(f"{args.spec}: {err}") from None
    except (SpecError, ConfigError, TownError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    from benchmark import kernels
    from benchmark.specs.paths import cache_dir
    from benchmark.specs.costs import CostModel
    from benchmark.specs.runner import estimate, run_plan, summary_text

    results = Path(args.results) / spec.spec / args.profile
    cache = Path(args.cache) if args.cache else cache_dir()
    ctx = Context(str(results), str(cache), spec.spec, spec.version, args.profile, args.force,
                  str(Path(args.video).resolve()) if args.video else None)
    profile_cfg = compose([f"profile={args.profile}"])
    costs = CostModel.from_records(Path(args.results), args.profile, dict(profile_cfg.cost), profile_cfg.train.steps,
                                   kernels.cpu_name())
    if args.status:
        from benchmark.specs.runner import STATES, plan_status, stale_records, statuses

        print(plan_status(plan, ctx, costs, stale=not args.variants))
        open_units = any(STATES[s] != "done" for s in statuses(plan, ctx).values())
        return 1 if open_units or (not args.variants and stale_records(plan, ctx)) else 0
    cores = usable_cores() if launcher.name == "local" else None
    plan_text = describe(plan, estimate(plan, ctx, costs, args.rerun_failed), args.max_parallel, cores)
    print(plan_text)
    if args.dry_run:
        return 0
    if args.verify:
        return verify(plan, ctx, launcher, args.max_parallel)
    start = time.perf_counter()
    left = []
    if budget is not None:
        from benchmark.specs.budget import run_budgeted

        reports, left = run_budgeted(plan, ctx, launcher, args.max_parallel, budget, costs, args.rerun_failed)
    else:
        reports = run_plan(plan, ctx, launcher, args.max_parallel, args.rerun_failed)
    print(summary_text(reports, results))
    code = 0
    if left:
        print(f"not rendering {spec.spec}: the budget left {len(left)} model(s) to run ({', '.join(left[:4])}"
              + (", ..." if len(left) > 4 else "") + "); rerun the same command to continue")
    elif args.variants:
        print(f"not rendering {spec.spec}: --variants ran {', '.join(args.variants)} only")
    else:
        code = render(plan, results, Path(args.tables) / spec.spec / args.profile, args.partial)
    print(f"{spec.spec} on {args.profile}: {time.perf_counter() - start:.0f} s")
    failed = any(r.failed or r.blocked for r in reports.values())
    return 1 if failed or code else 0


def describe(plan, costs: dict, max_parallel: int, cores: int | None = None) -> str:
    """The plan and its cost; with `cores` (the local launcher), each stage's jobs at once are
    capped as the launcher caps them (`jobs_at_once`)."""
    from benchmark.specs.launchers import jobs_at_once

    spec = plan.spec
    learned = spec.learned
    modes = len(spec.eval.modes)
    lines = [f"{spec.spec} (v{spec.version}, {spec.reproduces}), profile {plan.profile}: "
             f"{len(learned)} trained variant(s) x {len(plan.units['train']) // max(1, len(learned))} seed(s), "
             f"{modes} deployment mode(s) ({', '.join(spec.eval.modes)}), "
             f"{len(spec.eval.imagination_ratios)} imagination ratio(s), "
             f"{len(spec.variants) - len(learned)} privileged row(s)"]
    ev = plan.units["evaluate"]
    if ev:
        first = ev[0].payload
        towns = ", ".join(f"{s['town']} routes {','.join(map(str, s['routes']))}" for s in first["settings"])
        weathers = sorted({u.payload["weather"] for u in ev})
        lines.append(f"  evaluation: {towns}; weathers {', '.join(weathers)}")
    if plan.units["skills"]:
        suite = spec.skills
        each = f"the first {suite.instances}" if suite.instances else "all"
        lines.append(f"  skills: {', '.join(suite.skills) or 'every shipped skill'}, {each} instances of each, "
                     f"for {len(plan.units['skills'])} model(s) and privileged row(s)")
    lines.append(f"  {'stage':>9} {'units':>6} {'cached':>7} {'to run':>7} {'est. cost':>10}  priced by")
    total, wall, at_once = 0.0, 0.0, {}
    for stage, c in costs.items():
        units = plan.units[stage]
        at_once[stage] = jobs_at_once(units, max_parallel, cores) if cores and units else max_parallel
        total += c["seconds"]
        wall += c["seconds"] / at_once[stage]
        sources = ", ".join(f"{n} {src}" for src, n in c["sources"].items())
        lines.append(f"  {stage:>9} {c['units']:>6} {c['cached']:>7} {c['todo']:>7} {_duration(c['seconds']):>10}  {sources}")
    jobs = ", ".join(f"{n} {stage}" for stage, n in at_once.items())
    lines.append(f"  estimated: {_duration(total)} of work, about {_duration(wall)} with {jobs} job(s) at once "
                 f"(priced by the unit's own record, by records of its kind on this profile, this CPU's first, "
                 f"or by the profile's figure: benchmark/specs/costs.py)")
    return "\n".join(lines)


def verify(plan, ctx, launcher, max_parallel: int) -> int:
    """Every unit of `plan` run fresh in a temporary records and cache folder, its metrics compared
    with the records in ctx.results: 0 all reproduced, 1 some metric did not or a unit failed."""
    import dataclasses
    import tempfile

    from benchmark.regression import check_one, snapshot
    from benchmark.specs.runner import run_plan, summary_text

    start = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="mile-bench-verify-") as work:
        fresh = dataclasses.replace(ctx, results=str(Path(work) / "results"), cache=str(Path(work) / "cache"),
                                    force=False)
        reports = run_plan(plan, fresh, launcher, max_parallel)
        if any(r.failed or r.blocked for r in reports.values()):
            print(summary_text(reports, Path(fresh.results)), file=sys.stderr)
            return 1
        code, report = check_one(snapshot(plan, Path(ctx.results)), snapshot(plan, Path(fresh.results)),
                                 f"the records in {ctx.results}")
    print(report)
    print(f"{plan.spec.spec} on {plan.profile}: verified in {time.perf_counter() - start:.0f} s")
    return code


def _duration(seconds: float) -> str:
    if seconds < 90:
        return f"{seconds:.0f} s"
    if seconds < 5400:
        return f"{seconds / 60:.0f} min"
    return f"{seconds / 3600:.1f} h"


def written(paths: list[Path]) -> str:
    """Every file rendered, by stem with its formats: 'table2 (.tex, .md, .csv), table2_stats (.tex)'."""
    stems: dict[str, list[str]] = {}
    for p in paths:
        stems.setdefault(p.stem, []).append(p.suffix)
    return ", ".join(f"{stem} ({', '.join(suffixes)})" for stem, suffixes in stems.items())


def render(plan, results: Path, out: Path, partial: bool) -> int:
    """Aggregate and render; refuses (1) when evaluations or skills units are missing, unless `partial`."""
    from benchmark.report.frame import frame_from_records, routes_from_records, skills_from_records
    from benchmark.report.outputs import render_spec
    from benchmark.specs.paths import REFERENCE_DIR

    frame, missing = frame_from_records(plan, results)
    skills, skills_missing = skills_from_records(plan, results)
    missing += skills_missing
    if missing and not partial:
        print(f"not rendering {plan.spec.spec}: {len(missing)} evaluation(s) or skills unit(s) missing, e.g. "
              + "; ".join(missing[:5]) + " (rerun, or --partial to render what there is)", file=sys.stderr)
        return 1
    if frame.empty:
        print("nothing to render", file=sys.stderr)
        return 1
    paths = render_spec(plan.spec, frame, out, REFERENCE_DIR, routes_from_records(plan, results), plan.profile,
                        skills)
    print(f"wrote {len(paths)} files to {out}/: {written(paths)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
