"""What each unit does, and its record. `execute` is the one entry point every launcher calls,
in-process or in a submitit job: it takes the unit's lock, returns the finished record when there
is one, otherwise runs the stage and writes the record (status done or failed, with the traceback).
"""

from __future__ import annotations

import hashlib
import os
import shutil
import time
import traceback
from dataclasses import dataclass, replace
from functools import lru_cache
from pathlib import Path

from benchmark import kernels
from benchmark.files import write_json
from benchmark.specs.plan import Unit, run_dir
from benchmark.specs.records import environment, locked, read_json

# infraction type -> the per-km metric key of Table 5
PER_KM = {"red_light": "red_light_per_km", "collision_vehicle": "vehicle_collision_per_km",
          "collision_pedestrian": "pedestrian_collision_per_km"}
EVALUATION_THREADS = 1  # an evaluation drives one car: more threads only wait on each other
DRIVES = ("evaluate", "skills")  # the stages that drive a model (its weights in the record) or a privileged agent
SCORES = ("driving_score", "route_completion", "infraction_penalty", "reward", "norm_reward")


@dataclass(frozen=True)
class Context:
    """Where a unit reads and writes, and which spec it runs for (JSON-able, travels to jobs)."""

    results: str  # results/<spec>/<profile>
    cache: str  # shards and checkpoints
    spec: str
    spec_version: int
    profile: str
    force: bool = False
    video: str | None = None  # a folder: each evaluation that runs films its failed routes there

    def record_path(self, unit: Unit) -> Path:
        return Path(self.results) / f"{unit.id}.json"


def unit_threads(unit: Unit) -> int:
    """The torch threads a unit runs with: a training its config's `train.threads`, an evaluation or
    a skills unit EVALUATION_THREADS; a collection counts one (its workers are processes, which share
    cores well)."""
    if unit.stage == "train":
        return int(unit.payload["config"]["train"]["threads"])
    return EVALUATION_THREADS if unit.stage in DRIVES else 1


def execute(unit: Unit, ctx: Context) -> dict:
    """Run `unit` unless a valid record of it exists; returns its record."""
    path = ctx.record_path(unit)
    with locked(Path(ctx.results) / ".locks" / f"{unit.id}.lock"):
        record = read_json(path)
        weights = unit.stage != "train" or weights_sha256(Path(ctx.cache), unit.key) is not None
        if not ctx.force and is_current(record, unit, ctx) and weights:  # another runner finished it meanwhile
            return record
        start = time.perf_counter()
        try:
            result, status, error = STAGES[unit.stage](unit, ctx), "done", None
        except Exception:  # recorded and shown at the end; the other units go on
            result, status, error = {}, "failed", traceback.format_exc()
        record = {"unit": unit.id, "stage": unit.stage, "name": unit.name, "hash": unit.key,
                  "spec": ctx.spec, "spec_version": ctx.spec_version, "profile": ctx.profile,
                  "payload": unit.payload, "status": status, "error": error, **result,
                  "wall_seconds": round(time.perf_counter() - start, 2), "threads": unit_threads(unit),
                  "finished_at": time.time(),
                  **environment()}
        if record["status"] == "done" and _outcome(record) == _outcome(read_json(path) or {}):
            return read_json(path)  # reproduced: the record of its first making stays as it is
        write_json(path, record)
        return record


PROVENANCE = ("wall_seconds", "threads", "finished_at", "host", "python", "platform", "versions", "git", "kernels")
# measured rates and times, in the metrics and per route: no rerun repeats them
TIMING = ("inference_hz", "wall_seconds", "train_seconds")


def _outcome(record: dict) -> dict:
    """What a record says a unit computed, without when, where, how fast and by which checkout it ran."""
    out = {k: v for k, v in record.items() if k not in PROVENANCE}
    out["metrics"] = {k: v for k, v in (record.get("metrics") or {}).items() if k not in TIMING}
    out["routes"] = [{k: v for k, v in r.items() if k not in TIMING} for r in record.get("routes", [])]
    return out


def is_current(record: dict | None, unit: Unit, ctx: Context) -> bool:
    """A finished record counts while its hash matches. An evaluation's or a skills unit's of a
    trained model also needs its checkpoint: the one on disk now when there is one (a retrained
    model makes its evaluations stale), else the one its training's record names (committed
    records, whose checkpoints are in another cache). A training's record counts without its
    checkpoint; the runner retrains it when a unit still to run needs the weights (runner.statuses)."""
    if record is None or record.get("hash") != unit.key or record.get("status") != "done":
        return False
    if unit.stage in DRIVES and "train" in unit.payload:
        on_disk = weights_sha256(Path(ctx.cache), unit.payload["train"])
        if on_disk is None:
            on_disk = (read_json(Path(ctx.results) / f"train-{unit.payload['train']}.json") or {}).get("weights_sha256")
        return on_disk is not None and record.get("weights_sha256") == on_disk
    return True


def shared_record(unit: Unit, ctx: Context) -> dict | None:
    """A current record of `unit` made for another spec (results/<other spec>/<profile>/ beside this
    spec's folder), None if there is none: a unit's key is what it computes, so Table 1's MILE is
    Table 2's and Table 3's recurrent row."""
    here = Path(ctx.results)
    for path in sorted(here.parent.parent.glob(f"*/{here.name}/{unit.id}.json")):
        if path.parent != here and is_current(record := read_json(path), unit, replace(ctx, results=str(path.parent))):
            return record
    return None


def adopt(unit: Unit, ctx: Context) -> bool:
    """Make this spec's record of `unit` current from another spec's (copied: it keeps the name of
    the spec that ran it); whether this spec's record is current after."""
    path = ctx.record_path(unit)
    with locked(Path(ctx.results) / ".locks" / f"{unit.id}.lock"):
        if is_current(read_json(path), unit, ctx):
            return True
        record = shared_record(unit, ctx)
        if record is not None:
            write_json(path, record)
        return record is not None


def weights_sha256(cache: Path, train_key: str) -> str | None:
    """The sha256 of a training's weights (names, dtypes, shapes and values of the checkpoint's
    model tensors), None before it has a checkpoint. Of the weights, not the file: a retrained
    model with the same weights keeps its evaluations current whatever else torch.save wrote."""
    path = run_dir(cache, train_key) / "checkpoint.pt"
    if not path.exists():
        return None
    stat = path.stat()
    return _weights_sha256(str(path), stat.st_mtime_ns, stat.st_size)


@lru_cache(maxsize=256)
def _weights_sha256(path: str, mtime_ns: int, size: int) -> str:
    """Hashed once per file version: a plan checks one checkpoint for each of its evaluations."""
    import torch

    h = hashlib.sha256()
    for name, tensor in torch.load(path, map_location="cpu", weights_only=False)["model"].items():
        tensor = tensor.detach().contiguous()
        h.update(f"{name}:{tensor.dtype}:{tuple(tensor.shape)}".encode())
        h.update(tensor.reshape(-1).view(torch.uint8).numpy().tobytes())
    return h.hexdigest()


# ---------------------------------------------------------------- stages
def _collect(unit: Unit, ctx: Context) -> dict:
    from omegaconf import OmegaConf

    from benchmark.data.collection import collect
    from benchmark.profiles import profile_from

    profile = profile_from(OmegaConf.create(unit.payload["config"]))
    kernels.use(profile.kernels)  # the plan's every unit computes (and records) with its profile's kernels
    root = collect(profile.data, Path(ctx.cache) / "data", quiet=True)
    manifest = read_json(root / "manifest.json") or {}
    return {"metrics": {"shards": len(manifest.get("shards", [])), "frames": manifest.get("frames")}}


def _train(unit: Unit, ctx: Context) -> dict:
    os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")
    from omegaconf import OmegaConf

    from benchmark.evaluate.student import student_driver
    from benchmark.train.loop import train

    cache = Path(ctx.cache)
    if ctx.force:
        shutil.rmtree(run_dir(cache, unit.key), ignore_errors=True)
    result = train(OmegaConf.create(unit.payload["config"]), run_dir(cache, unit.key), cache / "data", quiet=True,
                   make_driver=student_driver)
    precision = result.pop("precision")
    return {"metrics": result, "precision": precision, "checkpoint": str(run_dir(Path("$MILE_BENCH_CACHE"), unit.key)),
            "weights_sha256": weights_sha256(cache, unit.key)}


def _evaluate(unit: Unit, ctx: Context) -> dict:
    os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")
    import torch

    from benchmark.evaluate.closed_loop import drive_routes
    from benchmark.evaluate.factory import agent_factory

    torch.set_num_threads(EVALUATION_THREADS)
    p = unit.payload
    video = None
    if ctx.video is not None:  # off by default; the clips change no metric
        from benchmark.evaluate.video import VideoConfig

        folder = Path(ctx.video) / unit.name.replace(" ", "_").replace("=", "")
        folder.mkdir(parents=True, exist_ok=True)
        video = VideoConfig(folder, routes="failed")
    extra = {}
    if "agent" in p:  # a privileged or a user's agent
        make_agent, profile = agent_factory(p["agent"], None, p["profile"], p.get("kwargs"))
        kernels.use(profile.kernels)  # a privileged agent computes no tensors; its record says the plan's kernels
    else:  # the model of a training, as its checkpoint holds it
        cache = Path(ctx.cache)
        extra["weights_sha256"] = weights_sha256(cache, p["train"])
        make_agent, profile = agent_factory(None, run_dir(cache, p["train"]), mode=p["mode"],
                                            decode=video.every if video else 0, noise=p["noise"],
                                            imagination_ratio=p["imagination_ratio"], seed=p["seed"],
                                            bev_iou=p["bev_iou"])
    routes = []
    for setting in p["settings"]:
        routes += drive_routes(make_agent, setting["town"], p["weather"], setting["routes"], p["seed"], profile,
                               batch=p.get("batch", 1), video=video, repeats=p.get("repeats", 1))["routes"]
    return {"metrics": route_metrics(routes), "routes": [_brief(r) for r in routes], **extra}


def route_metrics(routes: list[dict]) -> dict:
    """The table metrics of a list of route results (means over routes, as the paper)."""
    from benchmark import metrics

    agg = metrics.aggregate(routes)
    out = {k: agg[k] for k in SCORES}
    out.update({key: agg["infractions_per_km"][kind] for kind, key in PER_KM.items()})
    for key in ("inference_hz", "bev_iou"):
        if all(key in r for r in routes):
            out[key] = sum(r[key] for r in routes) / len(routes)
    return out


def _brief(route: dict) -> dict:
    keep = ("town", "route", "weather", "seed", "repeat", *SCORES, "bev_iou", "km", "termination", "infractions",
            "wall_seconds")
    return {k: route[k] for k in keep if k in route}


def _skills(unit: Unit, ctx: Context) -> dict:
    """The skills suite (benchmark.skills.run_skills) for a trained model, in its checkpoint's
    profile, or for a privileged or user's agent: per skill its row (passes / n, the Wilson
    interval, the median time to act...), and per instance what it did, without its wall time."""
    os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")
    import torch
    from omegaconf import OmegaConf

    from benchmark.profiles import get_profile
    from benchmark.skills import run_skills

    torch.set_num_threads(EVALUATION_THREADS)
    p = unit.payload
    extra, checkpoint = {}, None
    if "train" in p:
        cache = Path(ctx.cache)
        checkpoint = run_dir(cache, p["train"])
        extra["weights_sha256"] = weights_sha256(cache, p["train"])
        agent = OmegaConf.load(checkpoint / "config.yaml").model.name
    else:
        agent = p["agent"]
        kernels.use(get_profile(p["profile"]).kernels)  # as an evaluation's: the record says the plan's kernels
    result = run_skills(agent, str(checkpoint) if checkpoint else None, p["profile"], p["skills"] or None,
                        p["instances"], p.get("kwargs"), p.get("batch", 1))
    rows = result["skills"]
    passes, n = sum(r["passes"] for r in rows), sum(r["n"] for r in rows)
    return {"metrics": {"passes": passes, "instances": n, "pass_rate": passes / n if n else 0.0},
            "skills": rows, "instances": [{k: v for k, v in r.items() if k not in ("wall_seconds", "video")}
                                          for r in result["instances"]],
            "agent_steps": result["agent_steps"], **extra}


STAGES = {"collect": _collect, "train": _train, "evaluate": _evaluate, "skills": _skills}
