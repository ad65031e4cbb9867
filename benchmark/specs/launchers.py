"""Launchers, on submitit directly (hydra-submitit-launcher, as its issue tracker reports, blocks
until every job ends, reports failures as successes and has no concurrency cap):

  debug   in this process, one unit after another (a debugger sees everything)
  local   submitit local jobs, at most `max_parallel` at once, and no more than the cores hold at
          the units' thread counts
  slurm   one job array per stage, with a time limit; a unit that times out or is preempted is
          requeued (submitit Checkpointable) and its training resumes from its checkpoint

A unit that raises is recorded as failed with its traceback (units.execute); a job that dies
without a record (killed, cancelled, out of memory) is recorded as interrupted, which a rerun
simply runs again.
"""

from __future__ import annotations

import getpass
import subprocess
import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Callable

import submitit
from submitit.core.utils import FailedJobError
from tqdm import tqdm

from benchmark.cores import usable_cores
from benchmark.files import write_json
from benchmark.specs.plan import Unit, unit_from, unit_to
from benchmark.specs.records import read_json
from benchmark.specs.units import Context, execute, unit_threads
from benchmark.typed import CONF_DIR, build

LAUNCHERS = tuple(sorted(p.stem for p in (CONF_DIR / "launcher").glob("*.yaml")))
POLL_SECONDS = 0.5  # result files are looked for this often (a file system call, cheap)
SQUEUE_SECONDS = 10.0  # squeue is asked at most this often, once for all of a stage's jobs
RESULT_GRACE_SECONDS = 15.0  # a job that left the queue gets this long for its result file to show
# States after which a job does not run again. PREEMPTED is not among them: a preempted job may be
# requeued, so it counts as running until it is back or has left the queue.
ENDED = frozenset({"BOOT_FAIL", "CANCELLED", "COMPLETED", "DEADLINE", "FAILED", "NODE_FAIL", "OUT_OF_MEMORY",
                   "REVOKED", "TIMEOUT"})


@dataclass(frozen=True)
class LauncherConfig:
    name: str = "local"
    timeout_min: int = 720  # per job; submitit local jobs without one die after ~2 minutes
    partition: str | None = None  # slurm: None = the cluster's default partition
    account: str | None = None  # slurm: --account, where the cluster bills jobs to one
    qos: str | None = None  # slurm: --qos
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
        _launch_slurm(units, ctx, cfg, max_parallel, on_done, folder)
        return
    executor = submitit.LocalExecutor(folder=folder)
    executor.update_parameters(timeout_min=cfg.timeout_min)
    at_once = jobs_at_once(units, max_parallel, usable_cores())
    pending, running = list(units), {}
    while pending or running:
        while pending and len(running) < at_once:
            unit = pending.pop(0)
            running[executor.submit(UnitJob(), unit_to(unit), asdict(ctx))] = unit
        _wait(running, ctx, on_done, until_one=bool(pending))


def jobs_at_once(units: list[Unit], max_parallel: int, cores: int) -> int:
    """At most `max_parallel`, and no more jobs than `cores` hold at the units' thread counts: two
    2-thread trainings on 2 cores wait for each other's descheduled threads at every operation
    (measured: CILRS small at 0.21 it/s beside LBC's, 4.6 it/s alone). A unit keeps its configured
    threads, so its numbers do not depend on how many ran beside it."""
    return max(1, min(max_parallel, cores // max(unit_threads(u) for u in units)))


def slurm_parameters(cfg: LauncherConfig, stage: str, spec: str, max_parallel: int) -> dict:
    """submitit's parameters for one stage's job array. Partition, account, QOS and GPUs go to
    sbatch only when set: a cluster without GPUs may refuse even --gpus-per-node=0."""
    params = {"name": f"mile-bench-{spec}-{stage}", "timeout_min": cfg.timeout_min,
              "cpus_per_task": cfg.cpus_per_job, "mem_gb": cfg.mem_gb,
              "slurm_array_parallelism": max(1, min(cfg.array_parallelism, max_parallel))}
    if cfg.gpus_per_job:
        params["gpus_per_node"] = cfg.gpus_per_job
    for key in ("partition", "account", "qos"):
        if getattr(cfg, key):
            params[f"slurm_{key}"] = getattr(cfg, key)
    return params


def _launch_slurm(units: list[Unit], ctx: Context, cfg: LauncherConfig, max_parallel: int,
                  on_done: Callable[[Unit, dict], None], folder: Path) -> None:
    """One sbatch for the stage (a job array when it has several units), then wait on squeue."""
    stage = units[0].stage
    executor = submitit.AutoExecutor(folder=folder, cluster="slurm", slurm_max_num_timeout=cfg.max_requeues)
    executor.update_parameters(**slurm_parameters(cfg, stage, ctx.spec, max_parallel))
    try:
        with executor.batch():  # one job array for the whole stage
            jobs = [executor.submit(UnitJob(), unit_to(u), asdict(ctx)) for u in units]
    except FailedJobError as err:  # sbatch said no: a partition, memory or time the cluster lacks
        why = f"sbatch refused the {stage} jobs: {str(err).strip()} (launcher config: benchmark/conf/launcher/slurm.yaml)"
        for unit in units:
            on_done(unit, interrupted(unit, ctx, why))
        return
    first = jobs[0].job_id.split("_")[0]
    shape = f"job array {first}_[0-{len(jobs) - 1}]" if len(jobs) > 1 else f"job {first}"
    tqdm.write(f"{stage}: {len(jobs)} unit(s) submitted to SLURM as {shape}, logs in {folder}")
    _wait_slurm(dict(zip(jobs, units)), ctx, on_done, SlurmQueue())


class SlurmQueue:
    """This user's job states from squeue, asked at most every SQUEUE_SECONDS. submitit's own
    watcher asks sacct, which needs the cluster's accounting storage (slurmdbd): without one, a job
    that ends with no result (cancelled, killed, out of memory) looks pending forever."""

    def __init__(self, every: float = SQUEUE_SECONDS) -> None:
        self.every = every
        self.asked = float("-inf")
        self.states: dict[str, str] | None = None  # job id (12 or 12_3) -> state; None: never answered

    def ended(self, job_id: str) -> str | None:
        """The state the job ended in, or None while it is queued or running (or squeue is silent)."""
        if time.monotonic() - self.asked >= self.every:
            self.asked = time.monotonic()
            try:
                out = subprocess.run(["squeue", "--noheader", "--array", "--states=all", f"--user={getpass.getuser()}",
                                      "--format=%i|%T"], capture_output=True, text=True, timeout=60)
            except (OSError, subprocess.SubprocessError):
                out = None
            if out is not None and out.returncode == 0:  # else keep the last answer and ask again later
                self.states = dict(line.split("|", 1) for line in out.stdout.split() if "|" in line)
        if self.states is None:
            return None
        state = self.states.get(job_id)
        if state is None:
            return "gone from the queue"  # ended longer ago than the cluster's MinJobAge
        return state if state in ENDED else None


def _wait_slurm(running: dict, ctx: Context, on_done: Callable[[Unit, dict], None], queue: SlurmQueue) -> None:
    """Collect SLURM jobs: by their result file, or by squeue when they end without one."""
    ended_at: dict[str, float] = {}
    while running:
        for job in list(running):
            state = None
            if not job.paths.result_pickle.exists():
                state = queue.ended(job.job_id)
                if state is None:
                    continue
                # a result may still be on its way through a shared file system
                if time.monotonic() - ended_at.setdefault(job.job_id, time.monotonic()) < RESULT_GRACE_SECONDS:
                    continue
                if job.paths.result_pickle.exists():
                    state = None
            unit = running.pop(job)
            if state is None:
                try:
                    record = job.result()
                except Exception as err:  # timed out too often, or the job could not unpickle its unit
                    record = interrupted(unit, ctx, f"{type(err).__name__}: {err}")
            else:
                record = interrupted(unit, ctx, _log_tail(job.paths.stderr)
                                     + f"SLURM job {job.job_id} ended ({state}) without a result; log {job.paths.stderr}")
            on_done(unit, record)
        if running:
            time.sleep(POLL_SECONDS)


def _log_tail(path: Path, lines: int = 5) -> str:
    try:
        tail = path.read_text(errors="replace").strip().splitlines()[-lines:]
    except OSError:
        return ""
    return "".join(line + "\n" for line in tail)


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
