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
from typing import Callable

import numpy as np
from tqdm import tqdm

from benchmark.cores import usable_cores
from benchmark.sensors.suite import SensorConfig, make_urban_env
from benchmark.sim.expert import EXPERT_PARAMS, Expert
from benchmark.sim.world import WorldConfig

TRAIN_TOWNS = ("Town01", "Town03", "Town04", "Town06")
MIN_NORM_REWARD = 0.6
# A picklable factory of the agent that drives an episode (called once per episode, in the
# worker): agent(obs, env) -> action, as in closed-loop evaluation.
DriverFactory = Callable[[], Callable[[dict, object], np.ndarray]]


@dataclass(frozen=True)
class DataConfig:
    """What is collected; its hash names the data set, so changing any field makes a new one."""

    # Bumped when the simulator's dynamics, the sensors or the collection change (5: each frame's
    # executed action recorded beside the expert's label).
    version: int = 5
    towns: tuple[str, ...] = TRAIN_TOWNS
    weathers: tuple[str, ...] = ("ClearNoon", "WetNoon", "HardRainNoon", "ClearSunset")
    episodes: int = 64
    frames: int = 200  # per episode, at the agent's 5 Hz
    route_length: float = 1500.0  # m of random route (longer than frames need)
    seed: int = 0
    noise: float = 0.2  # share of frames driven with a steering perturbation (labels stay the expert's)
    noise_peak: float = 0.1  # largest perturbation, in normalised steering units (x pi/3 rad)
    throttle_noise: float = 0.0  # share of frames driven with an acceleration perturbation
    throttle_noise_peak: float = 0.4  # in normalised acceleration units (x 6 m/s^2)
    expert_stop_headway: float | None = None  # the expert's IDM towards stop lines (DriverParams.stop_headway)
    expert_stop_braking: float | None = None
    world: WorldConfig = field(default_factory=WorldConfig)
    sensors: SensorConfig = field(default_factory=SensorConfig)

    def digest(self) -> str:
        return hashlib.sha256(json.dumps(asdict(self), sort_keys=True, default=str).encode()).hexdigest()[:12]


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


def collect_episode(cfg: DataConfig, index: int, root: Path, make_driver: DriverFactory | None = None) -> dict:
    """Drive one episode with the expert (or `make_driver`'s agent, the expert labelling) and write
    its shard; returns its manifest entry."""
    town, weather, seed = episode_settings(cfg, index)
    env = make_urban_env(town=town, weather=weather, route="random", seed=seed, world=cfg.world,
                         sensors=cfg.sensors, route_length=cfg.route_length)
    obs, _ = env.reset(seed=seed)
    expert = Expert(replace(EXPERT_PARAMS, stop_headway=cfg.expert_stop_headway, stop_braking=cfg.expert_stop_braking))
    driver = make_driver() if make_driver else None
    steering = PulseNoise(cfg.noise, cfg.noise_peak, np.random.default_rng(seed))
    throttle = PulseNoise(cfg.throttle_noise, cfg.throttle_noise_peak, np.random.default_rng((seed, 1)))
    frames: dict[str, list[np.ndarray]] = {k: [] for k in obs}
    frames["action"], frames["executed"] = [], []  # the expert's label; what the car was commanded
    collided, steps = False, 0
    info: dict = {}
    for steps in range(1, cfg.frames + 1):
        action = expert(env.unwrapped.world)
        for k, v in obs.items():
            frames[k].append(v)
        frames["action"].append(action)
        if driver is None:
            executed = np.clip(action + np.array([throttle(), steering()], dtype=np.float32), -1, 1)
        else:
            executed = np.asarray(driver(obs, env.unwrapped), dtype=np.float32)
        frames["executed"].append(executed)
        obs, _, term, trunc, info = env.step(executed)
        collided |= any(e["type"].startswith("collision") for e in info["events"])
        if term or trunc:
            break
    result = env.unwrapped.result()
    entry = {"index": index, "town": town, "weather": weather, "seed": seed, "frames": steps,
             "norm_reward": result["norm_reward"], "collision": collided}
    rejected = rejection(entry, on_policy=driver is not None)
    if rejected:
        entry["rejected"] = rejected
        _write_json(root / f"rejected-{index:05d}.json", entry)
        return entry
    tmp = root / f".tmp-{index:05d}-{os.getpid()}"
    shutil.rmtree(tmp, ignore_errors=True)
    tmp.mkdir(parents=True)
    for k, v in frames.items():
        np.save(tmp / f"{k}.npy", np.stack(v))
    _write_json(tmp / "episode.json", entry)
    os.replace(tmp, root / f"shard-{index:05d}")  # atomic: a shard exists whole or not at all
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


def _work(args: tuple[DataConfig, int, str, DriverFactory | None]) -> dict:
    cfg, index, root, make_driver = args
    return collect_episode(cfg, index, Path(root), make_driver)


def collect(cfg: DataConfig, out: Path, workers: int | None = None, quiet: bool = False,
            make_driver: DriverFactory | None = None) -> Path:
    """Collect every missing episode of `cfg` under out/<digest>; returns that folder. The folder
    names the data config only: on-policy data (`make_driver`) belongs in a folder of its own."""
    root = Path(out) / cfg.digest()
    root.mkdir(parents=True, exist_ok=True)
    with open(root / ".lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)  # a second collector of the same data waits, then finds it done
        return _collect_locked(cfg, root, workers, quiet, make_driver)


def _collect_locked(cfg: DataConfig, root: Path, workers: int | None, quiet: bool,
                    make_driver: DriverFactory | None) -> Path:
    for stale in root.glob(".tmp-*"):
        shutil.rmtree(stale, ignore_errors=True)  # left by a killed run
    _write_json(root / "config.json", {"digest": cfg.digest(), "config": asdict(cfg)})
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
    bar = tqdm(total=len(todo), desc="collect", unit="episode", disable=quiet)
    jobs = [(cfg, i, str(root), make_driver) for i in todo]

    def done(entry: dict) -> None:
        nonlocal frames
        frames += entry["frames"]
        bar.update(1)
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
