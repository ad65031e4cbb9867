"""Launchers, on submitit directly (REFERENCE section 6: the hydra launcher plugin blocks until
every job ends, reports failures as successes and has no concurrency cap):

  debug   in this process, one unit after another (a debugger sees everything)
  local   submitit local jobs, at most `max_parallel` at once
  slurm   one job array per stage, with a time limit; a unit that times out or is preempted is
          requeued (submitit Checkpointable) and its training resumes from its checkpoint

A unit that raises is recorded as failed with its traceback (units.execute); a job that dies
without a record (killed, cancelled, out of memory) is recorded as interrupted, which a rerun
simply runs again.
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Callable

import submitit

from benchmark.config import CONF_DIR, build
from benchmark.specs.plan import Unit, unit_from, unit_to
from benchmark.specs.records import read_json, write_json
from benchmark.specs.units import Context, execute

LAUNCHERS = tuple(sorted(p.stem for p in (CONF_DIR / "launcher").glob("*.yaml")))
POLL_SECONDS = 0.5


@dataclass(frozen=True)
class LauncherConfig:
    name: str = "local"
    timeout_min: int = 720  # per job; submitit local jobs without one die after ~2 minutes
    partition: str | None = None  # slurm: None = the cluster's default partition
    gpus_per_job: int = 0
    cpus_per_job: int = 2
    mem_gb: int = 16
    array_parallelism: int = 64  # slurm: most array tasks running at once
    max_requeues: int = 3  # slurm: timeouts/preemptions before a unit counts as interrupted


def load_launcher(name: str) -> LauncherConfig:
    """The launcher group of the hydra tree (benchmark/conf/launcher/NAME.yaml)."""
    from benchmark.config import compose
    from benchmark.sim.town import TownError, unknown

    if name not in LAUNCHERS:
        raise TownError(unknown("launcher", name, list(LAUNCHERS)))
    return build(LauncherConfig, compose([f"launcher={name}"]).launcher, f"launcher {name}")


class UnitJob(submitit.helpers.Checkpointable):
    """A unit in a submitit job. Checkpointable: on a timeout or preemption, submitit resubmits
    the same call, and train() resumes from the run folder's checkpoint."""

    def __call__(self, unit: dict, ctx: dict) -> dict:
        return execute(unit_from(unit), Context(**ctx))


def launch(units: list[Unit], ctx: Context, cfg: LauncherConfig, max_parallel: int,
           on_done: Callable[[Unit, dict], None]) -> None:
    """Run `units` (all of one stage, independent of each other); on_done(unit, record) for each."""
    if not units:
        return
    if cfg.name == "debug":
        for unit in units:
            on_done(unit, execute(unit, ctx))
        return
    folder = Path(ctx.cache) / "submitit" / ctx.spec / ctx.profile
    if cfg.name == "slurm":
        executor = submitit.AutoExecutor(folder=folder, cluster="slurm", slurm_max_num_timeout=cfg.max_requeues)
        executor.update_parameters(timeout_min=cfg.timeout_min, slurm_partition=cfg.partition,
                                   gpus_per_node=cfg.gpus_per_job, cpus_per_task=cfg.cpus_per_job,
                                   mem_gb=cfg.mem_gb, slurm_array_parallelism=min(cfg.array_parallelism, max_parallel),
                                   name=f"mile-bench-{ctx.spec}")
        with executor.batch():  # one job array for the whole stage
            jobs = [executor.submit(UnitJob(), unit_to(u), asdict(ctx)) for u in units]
        _wait(dict(zip(jobs, units)), ctx, on_done)
        return
    executor = submitit.LocalExecutor(folder=folder)
    executor.update_parameters(timeout_min=cfg.timeout_min)
    pending, running = list(units), {}
    while pending or running:
        while pending and len(running) < max_parallel:
            unit = pending.pop(0)
            running[executor.submit(UnitJob(), unit_to(unit), asdict(ctx))] = unit
        _wait(running, ctx, on_done, until_one=bool(pending))


def _wait(running: dict, ctx: Context, on_done: Callable[[Unit, dict], None], until_one: bool = False) -> None:
    """Collect finished jobs (removing them from `running`); with until_one, return after the first."""
    while running:
        finished = [job for job in running if job.done()]
        for job in finished:
            unit = running.pop(job)
            try:
                record = job.result()
            except Exception as err:  # the job died: killed, cancelled, timed out too often
                record = interrupted(unit, ctx, f"{type(err).__name__}: {err}")
            on_done(unit, record)
        if finished and until_one:
            return
        if running:
            time.sleep(POLL_SECONDS)


def interrupted(unit: Unit, ctx: Context, error: str) -> dict:
    """The record of a unit whose job died before writing one; a rerun runs it again."""
    path = ctx.record_path(unit)
    record = read_json(path)
    if record is not None and record.get("hash") == unit.key and record.get("status") == "done":
        return record  # it finished; only the job's bookkeeping failed
    record = {"unit": unit.id, "stage": unit.stage, "name": unit.name, "hash": unit.key, "spec": ctx.spec,
              "spec_version": ctx.spec_version, "profile": ctx.profile, "payload": unit.payload,
              "status": "interrupted", "error": error, "finished_at": time.time()}
    write_json(path, record)
    return record
