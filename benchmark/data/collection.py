"""Expert data collection to shards, in parallel and resumable.

python -m benchmark.collect --profile {ci,small,paper} --out DIR [--workers N]

The expert drives random routes in the train towns and weathers with random traffic, as the
paper's collection does. Each episode becomes one shard: a folder of .npy arrays (uint8 images
and labels, memory-mappable), written under a temporary name and renamed when complete, so a
killed run leaves no half-written shard and a rerun skips finished ones. Shards live under
DIR/<hash of the data config>/ with a manifest; episodes are filtered as the released code does
(normalised reward < 0.6, or a collision, which background traffic caused).

With `make_driver`, a learned agent drives instead and the expert only labels what it sees (the
on-policy data of DAgger, LBC's second stage and Roach's rounds): nothing is filtered then, the
agent's mistakes being what that data is for.
"""

from __future__ import annotations

import fcntl
import hashlib
import json
import multiprocessing as mp
import os
import shutil
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any, Callable

import numpy as np

from benchmark.cores import usable_cores
from benchmark.progress import progress
from benchmark.sensors.suite import SensorConfig, make_urban_env
from benchmark.sim.expert import EXPERT_PARAMS, Expert
from benchmark.sim.world import WorldConfig
from benchmark.typed import DERIVED, late

TRAIN_TOWNS = ("Town01", "Town03", "Town04", "Town06")
MIN_NORM_REWARD = 0.6
# A picklable factory, called in the worker, of the agent that drives `slots` episodes at once:
# agent.act(observations, envs) -> one action per slot (None: idle), agent.reset(slot), as in
# closed-loop evaluation (benchmark/evaluate/agents.py).
DriverFactory = Callable[[int], Any]


@dataclass(frozen=True)
class DataConfig:
    """What is collected; its hash names the data set, so changing any field makes a new one."""

    # Bumped when the simulator's dynamics, the sensors or the collection change (5: each frame's
    # executed action recorded beside the expert's label).
    version: int = late(5)
    towns: tuple[str, ...] = late(TRAIN_TOWNS)
    weathers: tuple[str, ...] = late(("ClearNoon", "WetNoon", "HardRainNoon", "ClearSunset"))
    episodes: int = 64
    frames: int = 200  # per episode, at the agent's 5 Hz
    route_length: float = 1500.0  # m of random route (longer than frames need)
    seed: int = late(0)
    noise: float = late(0.2)  # share of frames driven with a steering perturbation (labels stay the expert's)
    noise_peak: float = late(0.1)  # largest perturbation, in normalised steering units (x pi/3 rad)
    throttle_noise: float = late(0.0)  # share of frames driven with an acceleration perturbation
    throttle_noise_peak: float = late(0.4)  # in normalised acceleration units (x 6 m/s^2)
    expert_stop_headway: float | None = late(None)  # the expert's IDM towards stop lines (DriverParams.stop_headway)
    expert_stop_braking: float | None = late(None)
    # Off the paper: each frame's camera depth per feature pixel, the `depth` field (float16
    # (H/8, W/8), benchmark.sensors.suite.block_depth), the target of lift-splat's optional depth
    # loss (model.losses.depth). The other fields' bytes are the same with it; a data set without
    # it keeps the digest it had before the key existed (`keyed`).
    depth: bool = late(False)
    # The profile's world and sensors (benchmark.profiles), never configured under data.
    world: WorldConfig = field(default_factory=WorldConfig, metadata={DERIVED: True})
    sensors: SensorConfig = field(default_factory=SensorConfig, metadata={DERIVED: True})

    def keyed(self) -> dict:
        """The fields that name the data set: every field, `depth` only where it is on."""
        fields = asdict(self)
        if not self.depth:
            del fields["depth"]
        return fields

    def digest(self) -> str:
        return hashlib.sha256(json.dumps(self.keyed(), sort_keys=True, default=str).encode()).hexdigest()[:12]


def episode_settings(cfg: DataConfig, index: int) -> tuple[str, str, int]:
    """Town, weather and seed of episode `index`: towns and weathers cycle, seeds are unique."""
    town = cfg.towns[index % len(cfg.towns)]
    weather = cfg.weathers[(index // len(cfg.towns)) % len(cfg.weathers)]
    return town, weather, cfg.seed * 1_000_003 + index


class PulseNoise:
    """Triangular perturbations of 1-2 s added to one executed command, never to the label.

    The paper's expert (Roach) is a stochastic RL policy, so its data holds small deviations and
    their corrections; a deterministic expert's data holds none, and a cloned policy then cannot
    recover from its own drift. Perturbing what is executed while recording what the expert
    commands (DART, as in CIL's noise injection) puts those corrections back in the data: on the
    steering, drifts off the lane; on the acceleration, arriving at a stop line too fast (the
    expert's label then brakes hard) or crawling where the road is free (the label drives on).
    """

    def __init__(self, share: float, peak: float, rng: np.random.Generator) -> None:
        mean_steps = 7.5
        self.start = share / (mean_steps * (1.0 - share)) if 0 < share < 1 else float(share >= 1)
        self.peak, self.rng = peak, rng
        self.pulse: np.ndarray = np.zeros(0)

    def __call__(self) -> float:
        """The perturbation for this step (0 outside a pulse)."""
        if self.pulse.size == 0 and self.rng.random() < self.start:
            n = int(self.rng.integers(5, 11))
            amplitude = self.peak * self.rng.uniform(0.5, 1.0) * self.rng.choice((-1.0, 1.0))
            self.pulse = amplitude * (1.0 - np.abs(np.linspace(-1.0, 1.0, n + 2)[1:-1]))
        if self.pulse.size == 0:
            return 0.0
        value, self.pulse = float(self.pulse[0]), self.pulse[1:]
        return value


class _Episode:
    """One episode being driven: its env, the expert that labels it, its noises and its frames."""

    def __init__(self, cfg: DataConfig, index: int) -> None:
        self.index = index
        self.town, self.weather, self.seed = episode_settings(cfg, index)
        self.env = make_urban_env(town=self.town, weather=self.weather, route="random", seed=self.seed,
                                  world=cfg.world, sensors=cfg.sensors, route_length=cfg.route_length,
                                  depth=cfg.depth)
        self.obs, _ = self.env.reset(seed=self.seed)
        self.expert = Expert(replace(EXPERT_PARAMS, stop_headway=cfg.expert_stop_headway,
                                     stop_braking=cfg.expert_stop_braking))
        self.steering = PulseNoise(cfg.noise, cfg.noise_peak, np.random.default_rng(self.seed))
        self.throttle = PulseNoise(cfg.throttle_noise, cfg.throttle_noise_peak, np.random.default_rng((self.seed, 1)))
        self.frames: dict[str, list[np.ndarray]] = {k: [] for k in self.obs}
        self.frames["action"], self.frames["executed"] = [], []  # the expert's label; what the car was commanded
        self.collided, self.steps, self.done = False, 0, False

    def label(self) -> np.ndarray:
        """Record this step's observation and the expert's label of it; returns the label."""
        action = self.expert(self.env.unwrapped.world)
        for k, v in self.obs.items():
            self.frames[k].append(v)
        self.frames["action"].append(action)
        return action

    def step(self, executed: np.ndarray, frames: int) -> None:
        self.frames["executed"].append(executed)
        self.obs, _, term, trunc, info = self.env.step(executed)
        self.steps += 1
        self.collided |= any(e["type"].startswith("collision") for e in info["events"])
        self.done = term or trunc or self.steps >= frames

    def noisy(self, action: np.ndarray) -> np.ndarray:
        return np.clip(action + np.array([self.throttle(), self.steering()], dtype=np.float32), -1, 1)


def collect_episodes(cfg: DataConfig, indices: list[int], root: Path, make_driver: DriverFactory | None = None,
                     slots: int = 1) -> list[dict]:
    """Drive episodes with the expert (or `make_driver`'s agent, the expert labelling) and write
    their shards; returns their manifest entries. An agent drives `slots` episodes at once, one
    forward pass per tick for all; it always runs at batch `slots`, so an episode's data does not
    depend on the episodes beside it (benchmark/evaluate/closed_loop.py)."""
    agent, group = (None, 1) if make_driver is None else (make_driver(slots), slots)
    return [entry for at in range(0, len(indices), group) for entry in _drive(cfg, indices[at:at + group], root, agent)]


def _drive(cfg: DataConfig, indices: list[int], root: Path, agent) -> list[dict]:
    """Episodes `indices` side by side, in the agent's first slots, to their ends; each one's shard
    is written as it ends."""
    episodes = [_Episode(cfg, index) for index in indices]
    if agent is not None:
        for k in range(len(episodes)):
            agent.reset(k)
    entries: dict[int, dict] = {}
    while not all(e.done for e in episodes):
        labels = [None if e.done else e.label() for e in episodes]
        if agent is None:
            executed = [None if e.done else e.noisy(a) for e, a in zip(episodes, labels)]
        else:
            observations = [None if e.done else e.obs for e in episodes]
            envs = [None if e.done else e.env.unwrapped for e in episodes]
            pad = agent.slots - len(episodes)
            executed = agent.act(observations + [None] * pad, envs + [None] * pad)
        for e, action in zip(episodes, executed):
            if not e.done:
                e.step(np.asarray(action, dtype=np.float32), cfg.frames)
                if e.done:
                    entries[e.index] = _write_episode(e, root, on_policy=agent is not None)
    return [entries[index] for index in indices]


def _write_episode(e: _Episode, root: Path, on_policy: bool) -> dict:
    result = e.env.unwrapped.result()
    entry = {"index": e.index, "town": e.town, "weather": e.weather, "seed": e.seed, "frames": e.steps,
             "norm_reward": result["norm_reward"], "collision": e.collided}
    rejected = rejection(entry, on_policy)
    if rejected:
        entry["rejected"] = rejected
        _write_json(root / f"rejected-{e.index:05d}.json", entry)
        return entry
    tmp = root / f".tmp-{e.index:05d}-{os.getpid()}"
    shutil.rmtree(tmp, ignore_errors=True)
    tmp.mkdir(parents=True)
    for k, v in e.frames.items():
        np.save(tmp / f"{k}.npy", np.stack(v))
    _write_json(tmp / "episode.json", entry)
    os.replace(tmp, root / f"shard-{e.index:05d}")  # atomic: a shard exists whole or not at all
    return entry


def rejection(entry: dict, on_policy: bool) -> str | None:
    """Why an episode is not kept, if it is not: the expert's failures (background traffic caused
    them) are dropped, an agent's are the on-policy data."""
    if entry["frames"] < 2:
        return "too short"
    if not on_policy and entry["collision"]:
        return "collision"
    if not on_policy and entry["norm_reward"] < MIN_NORM_REWARD:
        return "norm_reward < 0.6"
    return None


def _write_json(path: Path, data: dict) -> None:
    tmp = path.with_suffix(path.suffix + ".tmp")
    tmp.write_text(json.dumps(data, indent=1))
    os.replace(tmp, path)


def done_entries(root: Path) -> dict[int, dict]:
    """Episodes already finished: complete shards and recorded rejections."""
    done = {}
    for p in [*root.glob("shard-*/episode.json"), *root.glob("rejected-*.json")]:
        entry = _finished_entry(p)
        done[entry["index"]] = entry
    return done


def _finished_entry(path: Path) -> dict:
    """The record of a finished episode. Both kinds are renamed into place whole, so one that does
    not parse was damaged later: a ShardError names it (as the data set does) rather than the
    episode being recollected, which would have to delete a shard whose arrays may be intact."""
    try:
        return json.loads(path.read_text())
    except ValueError as err:  # a JSONDecodeError, or bytes that are not UTF-8
        from benchmark.data.dataset import ShardError  # here: the data set imports torch, workers need not

        damaged = path.parent if path.name == "episode.json" else path
        raise ShardError(f"{path} is corrupt or truncated: {err}; delete {damaged} and rerun the collection") from err


def _work(args: tuple[DataConfig, list[int], str, DriverFactory | None, int]) -> list[dict]:
    cfg, indices, root, make_driver, slots = args
    return collect_episodes(cfg, indices, Path(root), make_driver, slots)


def collect(cfg: DataConfig, out: Path, workers: int | None = None, quiet: bool = False,
            make_driver: DriverFactory | None = None, slots: int = 1) -> Path:
    """Collect every missing episode of `cfg` under out/<digest>; returns that folder. The folder
    names the data config only: on-policy data (`make_driver`) belongs in a folder of its own. An
    agent drives `slots` episodes at once in each worker."""
    root = Path(out) / cfg.digest()
    root.mkdir(parents=True, exist_ok=True)
    with open(root / ".lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)  # a second collector of the same data waits, then finds it done
        return _collect_locked(cfg, root, workers, quiet, make_driver, slots)


def _collect_locked(cfg: DataConfig, root: Path, workers: int | None, quiet: bool,
                    make_driver: DriverFactory | None, slots: int) -> Path:
    for stale in root.glob(".tmp-*"):
        shutil.rmtree(stale, ignore_errors=True)  # left by a killed run
    _write_json(root / "config.json", {"digest": cfg.digest(), "config": cfg.keyed()})
    done = done_entries(root)
    todo = [i for i in range(cfg.episodes) if i not in done]
    if not todo:
        if not quiet:
            print(f"nothing to do: all {cfg.episodes} episodes of {root} are collected")
        write_manifest(cfg, root)
        return root
    workers = workers or usable_cores()
    start = time.perf_counter()
    frames = 0
    bar = progress(len(todo), "collect", "episode", disable=quiet)
    # The expert's episodes one by one; an agent's in groups of at most `slots`, the groups spread
    # over the workers (the agent runs at batch `slots` whatever a group's size).
    group = 1 if make_driver is None else min(slots, -(-len(todo) // workers))
    jobs = [(cfg, todo[at:at + group], str(root), make_driver, slots) for at in range(0, len(todo), group)]

    def done(entries: list[dict]) -> None:
        nonlocal frames
        frames += sum(entry["frames"] for entry in entries)
        bar.update(len(entries))
        bar.set_postfix(frames_per_s=f"{frames / (time.perf_counter() - start):.1f}")

    if workers == 1:
        for job in jobs:
            done(_work(job))
    else:
        # A worker that dies raises BrokenProcessPool here instead of hanging; finished shards stay.
        with ProcessPoolExecutor(workers, mp_context=mp.get_context("spawn")) as pool:
            for future in as_completed([pool.submit(_work, job) for job in jobs]):
                done(future.result())
    bar.close()
    write_manifest(cfg, root)
    return root


def write_manifest(cfg: DataConfig, root: Path) -> dict:
    entries = sorted(done_entries(root).values(), key=lambda e: e["index"])
    manifest = {"digest": cfg.digest(), "episodes": cfg.episodes,
                "shards": [f"shard-{e['index']:05d}" for e in entries if "rejected" not in e],
                "frames": sum(e["frames"] for e in entries if "rejected" not in e),
                "rejected": [e for e in entries if "rejected" in e]}
    _write_json(root / "manifest.json", manifest)
    return manifest
