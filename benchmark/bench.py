"""Benchmarks (measure speed here, not in tests).

python -m benchmark.bench sim --profile small [--steps 400]
    steps/s of our world (Town05, the profile's traffic, the expert driving) and of stock
    highway-env intersection-v0 with the same number of vehicles, on one core, in one run.
python -m benchmark.bench render [--frames 30]
    ms per camera frame at 75x120, 150x240, 300x480 and 600x960 (one core), and of the BEV and lidar.
python -m benchmark.bench collect --profile small [--episodes 8] [--frames 100]
    expert data collection, frames/s with 1 and with 2 worker processes.
python -m benchmark.bench collect --checkpoint RUN_DIR [--episodes 8] [--frames 100] [--batch N]
    a run's on-policy collection (its student drives, the expert labels), frames/s with 2 workers
    driving one episode at a time each and N at once (default: the run's on_policy.batch).
python -m benchmark.bench train --profile small [--steps 20] [--precision fp32,bf16] [--kernels native|portable]
    training iterations/s and samples/s (frames) of MILE on the profile's batch shapes, in each
    precision (alternated in one run), and the precision train.precision=auto picks here;
    [--threads N] in place of the profile's train.threads.
python -m benchmark.bench train --side-by-side --profile small [--steps 60]
    one training per core at once, one thread each (how the runner trains), against one training
    with a thread per core before and after: the wall time of as many models, at once / in turn.
python -m benchmark.bench train --breakdown --profile small [--model mile|cilrs|...] [--steps 6]
    per iteration: forward and backward ms and GFLOP of each part of the model, the losses and
    glue, the optimiser step and data loading; the FLOP rate achieved against a large matmul's.
python -m benchmark.bench deploy [--checkpoint RUN_DIR | --profile small] [--steps 100] [--batch N]
    MILE inference frequency (Hz) in each deployment mode, on the same drive, in one run; then
    closed-loop agent steps/s driving N routes one at a time and N at once.
python -m benchmark.bench video [--checkpoint RUN_DIR | --profile small] [--every 3]
    a drive's wall time with and without its video (benchmark.drive --video), alternated twice.
python -m benchmark.bench ppo --checkpoint ROACH_RUN_DIR [--steps 2048]
    one PPO iteration of the run's Roach coach on the run's profile (Roach's settings, a rollout
    of --steps transitions): rollout transitions/s, the update's seconds, the mean return.
python -m benchmark.bench traffic --profile small [--seeds 0,1,2] [--towns Town01,...]
    the expert on every route of every town: its driving score, the share of routes in which
    background cars crashed among themselves or into pedestrians, traffic counts and speed.
python -m benchmark.bench skills --profile small [--agent expert] [--checkpoint RUN_DIR]
    the whole skills suite for one agent (every instance of every skill, the profile's batch), one
    thread: its wall time from the start, agent steps/s while driving, the pass rates.
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")  # one core: the simulator's budget
os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")

import argparse  # noqa: E402
import importlib  # noqa: E402
import json  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
import warnings  # noqa: E402
from pathlib import Path  # noqa: E402

import gymnasium as gym  # noqa: E402
import numpy as np  # noqa: E402

from benchmark.kernels import KERNELS  # noqa: E402
from benchmark.profiles import get_profile  # noqa: E402
from benchmark import ENV_ID  # noqa: E402
from benchmark.sim.expert import Expert  # noqa: E402
from benchmark.cli import add_profile  # noqa: E402


def bench_ours(profile_name: str, steps: int, town: str = "Town05") -> tuple[float, float]:
    """(steps/s, mean vehicles simulated incl. the ego) with the expert driving route after route."""
    profile = get_profile(profile_name)
    expert = Expert()
    done_steps, counts, elapsed, route = 0, [], 0.0, 0
    while done_steps < steps:
        env = gym.make(ENV_ID, town=town, weather="ClearNoon", route=route, seed=route, world=profile.world,
                       max_route_length=profile.max_route_length).unwrapped
        env.reset(seed=route)
        start = time.perf_counter()
        while done_steps < steps:
            _, _, term, trunc, _ = env.step(expert(env.world))
            done_steps += 1
            counts.append(len(env.world.cars) + 1)
            if term or trunc:
                break
        elapsed += time.perf_counter() - start
        route = (route + 1) % len(env.road_map.town.routes)
    return done_steps / elapsed, float(np.mean(counts))


def bench_stock(vehicles: int, steps: int, sim_hz: int, policy_hz: int) -> float:
    """steps/s of highway-env's intersection-v0 holding about `vehicles` vehicles."""
    importlib.import_module("highway_env")  # registers the stock envs

    env = gym.make("intersection-v0", config={
        "initial_vehicle_count": max(vehicles - 1, 1), "spawn_probability": 0.6,
        "simulation_frequency": sim_hz, "policy_frequency": policy_hz, "duration": 10**6,
        "offscreen_rendering": True,
    })
    env.reset(seed=0)
    done, elapsed = 0, 0.0
    while done < steps:
        start = time.perf_counter()
        _, _, term, trunc, _ = env.step(1)
        elapsed += time.perf_counter() - start
        done += 1
        if term or trunc:
            env.reset(seed=done)
    return done / elapsed


def bench_traffic(profile_name: str, seeds: list[int], towns: list[str]) -> None:
    profile = get_profile(profile_name)
    print(f"traffic benchmark, profile {profile_name}, seeds {seeds}, the expert driving every route")
    print(f"{'town':>7} {'routes':>6} {'expert DS':>9} {'NPC-crash routes':>16} {'vehicles':>8} {'pedestrians':>11} "
          f"{'steps/s':>8}")
    for town in towns:
        scores, crashed, cars, people, steps, elapsed = [], 0, [], [], 0, 0.0
        for seed in seeds:
            env = None
            for route in range(len(gym.make(ENV_ID, town=town).unwrapped.road_map.town.routes)):
                env = gym.make(ENV_ID, town=town, weather="ClearNoon", route=route, seed=seed, world=profile.world,
                               max_route_length=profile.max_route_length).unwrapped
                env.reset(seed=seed)
                expert = Expert()
                start = time.perf_counter()
                while True:
                    _, _, term, trunc, info = env.step(expert(env.world))
                    steps += 1
                    cars.append(len(env.world.cars))
                    people.append(len(env.world.crowd.people))
                    if term or trunc:
                        break
                elapsed += time.perf_counter() - start
                scores.append(info["route"]["driving_score"])
                crashed += info["route"]["npc_collisions"] > 0
        print(f"{town:>7} {len(scores):>6} {np.mean(scores):>9.1f} {100 * crashed / len(scores):>15.1f}% "
              f"{np.mean(cars):>8.1f} {np.mean(people):>11.1f} {steps / elapsed:>8.1f}", flush=True)


def bench_render(frames: int) -> None:
    from benchmark.sensors.bev import BevRenderer
    from benchmark.sensors.camera import CameraConfig, CameraRenderer
    from benchmark.sensors.lidar import Lidar

    env = gym.make(ENV_ID, town="Town05", weather="WetSunset", route=0, seed=0).unwrapped
    env.reset(seed=0)
    expert = Expert()
    for _ in range(20):
        env.step(expert(env.world))
    print(f"render benchmark, Town05 WetSunset, one core, {frames} frames each (crop as MILE's)")
    for h, w in ((75, 120), (150, 240), (300, 480), (600, 960)):
        cfg = CameraConfig.at_resolution(h, w)
        camera = CameraRenderer(env.road_map, cfg)
        camera.render(env.world)
        start = time.perf_counter()
        for k in range(frames):
            env.world.time += 0.2  # new noise and rain each frame, as when driving
            camera.render(env.world)
        ms = (time.perf_counter() - start) / frames * 1000
        print(f"  camera {h}x{w} -> {cfg.shape[0]}x{cfg.shape[1]}: {ms:7.2f} ms/frame")
    profile = get_profile("small")
    for name, sensor, call in (("bev", BevRenderer(env.road_map, profile.sensors.bev), "render"),
                               ("bev (paper 192x192)", BevRenderer(env.road_map, get_profile("paper").sensors.bev),
                                "render"),
                               ("lidar", Lidar(profile.sensors.lidar), "points")):
        getattr(sensor, call)(env.world)
        start = time.perf_counter()
        for _ in range(frames):
            getattr(sensor, call)(env.world)
        print(f"  {name}: {(time.perf_counter() - start) / frames * 1000:7.2f} ms/frame")


def bench_collect(profile_name: str, episodes: int, frames: int, checkpoint: str | None = None,
                  batch: int | None = None) -> None:
    """Expert collection with 1 and 2 workers; with a run folder as `checkpoint`, the on-policy
    collection of its rounds instead (the student drives, the expert labels), 2 workers, one
    episode at a time per worker and `batch` (default: the run's on_policy.batch) at once."""
    import tempfile
    from dataclasses import replace

    from benchmark.data.collection import collect

    if checkpoint is None:
        cfg = replace(get_profile(profile_name).data, episodes=episodes, frames=frames)
        print(f"collect benchmark, profile {profile_name} sensors, {episodes} episodes x {frames} frames")
        ways = {f"{workers} worker(s)": {"workers": workers} for workers in (1, 2)}
    else:
        from benchmark.evaluate.agents import load_checkpoint
        from benchmark.evaluate.student import student_driver
        from benchmark.models.registry import model_config
        from benchmark.train.loop import on_policy_data

        _, profile, run_cfg = load_checkpoint(checkpoint)
        on_policy = model_config(run_cfg.model)[1].on_policy
        batch = batch or max(on_policy.batch, 2)
        cfg = replace(on_policy_data(profile.data, on_policy, 1), episodes=episodes, frames=frames)
        print(f"on-policy collect benchmark, {checkpoint}, {episodes} episodes x {frames} frames, 2 workers")
        driver = student_driver(Path(checkpoint))
        ways = {f"{slots:>2} episode(s) at once per worker": {"workers": 2, "make_driver": driver, "slots": slots}
                for slots in (1, batch)}
    rates = {}
    for name, way in ways.items():
        with tempfile.TemporaryDirectory() as out:
            start = time.perf_counter()
            root = collect(cfg, out, quiet=True, **way)
            elapsed = time.perf_counter() - start
            total = json.loads((root / "manifest.json").read_text())["frames"]
        rates[name] = total / elapsed
        print(f"  {name}: {rates[name]:7.1f} frames/s ({total} frames in {elapsed:.1f} s)")
    first, last = rates.values()
    print(f"  speed-up: {last / first:.2f}x")


def bench_train(profile_name: str, steps: int, precisions: list[str], kernels_name: str | None,
                threads: int | None = None) -> None:
    """Each precision on its own copy of the model (same initial weights), alternated in rounds in
    one process so that a change of load reaches all of them alike; `threads` in place of the
    profile's (two 1-thread benches at once against one 2-thread bench: what the runner's
    trainings side by side gain on the machine)."""
    import copy

    import torch

    from benchmark.data.dataset import synthetic_batch
    from benchmark.train.loop import autocast, optimizer_for, resolve_precision

    cfg, profile, tcfg, base = _training_setup(profile_name, "mile", kernels_name, threads)
    B, T = tcfg.batch_size, tcfg.sequence_length
    batch = synthetic_batch(profile.sensors, B, T, fields=base.fields)
    h, w = profile.sensors.camera.shape
    b = profile.sensors.bev.size
    runs = {p: (m := copy.deepcopy(base), optimizer_for(m, tcfg)) for p in precisions}

    def step(precision: str) -> None:
        model, opt = runs[precision]
        with autocast(torch.device("cpu"), precision):
            loss = model.losses(batch)["total"]
        opt.zero_grad(set_to_none=True)
        loss.backward()
        opt.step()

    for precision in precisions:  # warm-up
        step(precision)
    rounds, seconds = 2, dict.fromkeys(precisions, 0.0)
    for _ in range(rounds):
        for precision in precisions:
            start = time.perf_counter()
            for _ in range(max(1, steps // rounds)):
                step(precision)
            seconds[precision] += time.perf_counter() - start
    params = sum(p.numel() for p in base.parameters()) / 1e6
    print(f"train benchmark, profile {profile_name}: MILE {params:.1f}M parameters, batch {B} x {T} frames of "
          f"{h}x{w}, BEV {b}x{b}, {tcfg.threads} threads, {kernels_of(kernels_name or profile.kernels)}")
    for precision in precisions:
        rate = rounds * max(1, steps // rounds) / seconds[precision]
        print(f"  {precision:>4}: {rate:6.2f} it/s, {rate * B * T:7.1f} samples/s")
    print(f"  train.precision auto picks {resolve_precision('auto', torch.device('cpu'))} on this CPU; "
          f"the profile trains in {resolve_precision(tcfg.precision, torch.device('cpu'))} (train.precision={tcfg.precision})")


def bench_side_by_side(profile_name: str, steps: int, kernels_name: str | None) -> None:
    """The runner's choice on this machine (benchmark/specs/launchers.py: one 1-thread training per
    core at once): `train` benches in their own processes, one with a thread per core, then one per
    core at once with one thread each, then the first again; prints the wall time of as many
    models trained side by side against one after the other."""
    import re
    import subprocess

    from benchmark.config import compose
    from benchmark.cores import usable_cores
    from benchmark.train.loop import resolve_precision

    import torch

    cores = usable_cores()
    precision = resolve_precision(compose([f"profile={profile_name}", "model=mile"]).train.precision, torch.device("cpu"))
    command = [sys.executable, "-m", "benchmark.bench", "train", "--profile", profile_name, "--steps", str(steps),
               "--precision", precision, *(["--kernels", kernels_name] if kernels_name else [])]

    def rates(threads: int, at_once: int) -> list[float]:
        jobs = [subprocess.Popen([*command, "--threads", str(threads)], stdout=subprocess.PIPE, text=True)
                for _ in range(at_once)]
        outs = [job.communicate()[0] for job in jobs]
        if any(job.returncode for job in jobs):
            raise RuntimeError(f"{' '.join(command)} failed")
        return [float(re.search(r"([\d.]+) it/s", out).group(1)) for out in outs]

    alone = rates(cores, 1) + rates(1, cores) + rates(cores, 1)
    one, side = (alone[0] + alone[-1]) / 2, alone[1:-1]
    print(f"side-by-side benchmark, profile {profile_name}, {precision}, {cores} cores, MILE, {steps} iterations each")
    print(f"  one training, {cores} threads: {alone[0]:.2f} and {alone[-1]:.2f} it/s (before and after)")
    print(f"  {cores} trainings at once, 1 thread each: " + ", ".join(f"{r:.2f}" for r in side) + f" it/s, "
          f"together {sum(side):.2f}")
    print(f"  wall time for {cores} models, at once / one after the other: {one / (cores * min(side)):.2f}x")


def _training_setup(profile_name: str, model_name: str, kernels_name: str | None, threads: int | None = None):
    """(config, profile, TrainConfig, model) for a training bench: the kernels chosen, the
    profile's threads (or `threads`), seed 0, the model in its training layout."""
    import torch

    from benchmark import kernels
    from benchmark.config import compose
    from benchmark.models.registry import build_model
    from benchmark.profiles import profile_from
    from benchmark.settings import TrainConfig

    cfg = compose([f"profile={profile_name}", f"model={model_name}"])
    profile = profile_from(cfg)
    kernels.use(kernels_name or profile.kernels)
    tcfg = TrainConfig(**{**cfg.train, **({"threads": threads} if threads else {})})
    torch.set_num_threads(tcfg.threads)
    torch.manual_seed(0)
    model = kernels.training_layout(kernels_name or profile.kernels, build_model(cfg.model, profile.sensors))
    return cfg, profile, tcfg, model


def bench_breakdown(profile_name: str, model_name: str, steps: int, kernels_name: str | None) -> None:
    """Per-part times and FLOPs of one training iteration (benchmark/train/breakdown.py), on real
    batches of a small expert collection with the profile's sensors; a model that trains a
    teacher and then a student is broken down in each phase."""
    import tempfile
    from dataclasses import replace

    import torch

    from benchmark.data.collection import collect
    from benchmark.data.dataset import SequenceDataset
    from benchmark.models.baselines.common import TeacherStudent
    from benchmark.train.breakdown import breakdown, table
    from benchmark.train.loop import collate, optimizer_for, resolve_precision

    cfg, profile, tcfg, model = _training_setup(profile_name, model_name, kernels_name)
    optimizer = optimizer_for(model, tcfg)
    precision = resolve_precision(tcfg.precision, torch.device("cpu"))
    T = tcfg.sequence_length if cfg.model.get("recurrent", True) else 1
    window, fields = model.window(T), model.fields
    B = tcfg.batch_size
    with tempfile.TemporaryDirectory(prefix="mile-bench-breakdown-") as tmp:
        data_cfg = replace(profile.data, episodes=2, frames=max(40, 2 * window * B // 2 + window))
        data = SequenceDataset(collect(data_cfg, Path(tmp), workers=1, quiet=True), window, stride=1, fields=fields)
        order = torch.randperm(len(data), generator=torch.Generator().manual_seed(0)).tolist()
        start = time.perf_counter()
        batches = [collate([data[i % len(data)] for i in order[k * B:(k + 1) * B] or order[:B]], torch.device("cpu"))
                   for k in range(2)]
        load_s = (time.perf_counter() - start) / len(batches)
    params = sum(p.numel() for p in model.parameters()) / 1e6
    print(f"training breakdown, profile {profile_name}: {model_name} {params:.1f}M parameters, batch {B} x {window} "
          f"frames, {precision}, {tcfg.threads} threads, {kernels_of(kernels_name or profile.kernels)}")
    phases = [("teacher", 0.0), ("student", 1.0)] if isinstance(model, TeacherStudent) else [("", None)]
    for label, progress in phases:
        if progress is not None:
            model.set_progress(progress)
            print(f" {label} phase")
        for line in table(breakdown(model, optimizer, batches, precision, load_s, tcfg.grad_clip, steps)):
            print(line)


def bench_deploy(checkpoint: str | None, profile_name: str, steps: int, sequence_length: int, batch: int | None,
                 route_length: float) -> None:
    """Each mode's inference frequency on the same drive (the expert driving, every agent seeing
    its observations); then whole closed-loop agent steps/s (world, sensors and model) of MILE in
    recurrent mode driving the same routes one at a time and `batch` at once. Without a checkpoint,
    the profile's MILE with its initial weights (a forward pass costs the same)."""
    from dataclasses import replace

    from benchmark.evaluate.agents import MODES, MileAgent
    from benchmark.evaluate.closed_loop import drive_routes

    model, profile, cfg = _mile_for_bench(checkpoint, profile_name)
    env = gym.make(ENV_ID, town="Town05", weather="CloudyNoon", route=0, seed=0, sensors=profile.sensors,
                   world=profile.world)
    obs, _ = env.reset(seed=0)
    expert = Expert()
    agents = {mode: MileAgent(model, profile.sensors, mode, sequence_length) for mode in MODES}
    for _ in range(steps):
        for agent in agents.values():
            agent(obs, env.unwrapped)
        obs, *_ = env.step(expert(env.unwrapped.world))
    hz = {mode: agent.summary()["inference_hz"] for mode, agent in agents.items()}
    source = checkpoint or f"MILE {profile.name}, initial weights"
    print(f"deployment benchmark, {source}, T = {sequence_length}, {steps} ticks, one thread")
    for mode, value in hz.items():
        print(f"  {mode:>16}: {value:7.1f} Hz")
    print(f"  recurrent / reset: {hz['recurrent'] / hz['reset']:.1f}x (paper: 43.0 / 6.2 = 6.9x)")

    batch = batch or max(profile.eval_batch, 2)
    short = replace(profile, max_route_length=route_length)
    T = int(cfg.train.sequence_length)
    rates = {}
    for slots in (1, batch):
        start = time.perf_counter()
        out = drive_routes(lambda n: MileAgent(model, profile.sensors, "recurrent", T, slots=n), "Town05", "CloudyNoon",
                           list(range(batch)), 0, short, batch=slots)
        rates[slots] = sum(r["steps"] for r in out["routes"]) / (time.perf_counter() - start)
    print(f"closed loop, MILE recurrent, Town05 routes 0-{batch - 1} cut to {route_length:g} m, one thread, "
          f"{kernels_of(profile.kernels)}")
    for slots, rate in rates.items():
        print(f"  {slots:>2} route(s) at once: {rate:7.1f} agent steps/s")
    print(f"  batched / one at a time: {rates[batch] / rates[1]:.1f}x")


def bench_video(checkpoint: str | None, profile_name: str, route_length: float, every: int) -> None:
    """A drive's wall time with and without its video (MILE in recurrent mode, the profile's batch,
    Town05 routes 0-9 cut short), alternated twice in one run."""
    import tempfile
    from dataclasses import replace

    from benchmark.evaluate.agents import MileAgent
    from benchmark.evaluate.closed_loop import drive_routes
    from benchmark.evaluate.video import VideoConfig

    model, profile, cfg = _mile_for_bench(checkpoint, profile_name)
    short = replace(profile, max_route_length=route_length)
    T = int(cfg.train.sequence_length)
    seconds = {False: [], True: []}
    with tempfile.TemporaryDirectory(prefix="mile-bench-video-") as tmp:
        for filmed in (False, True, False, True):
            start = time.perf_counter()
            out = drive_routes(lambda n: MileAgent(model, profile.sensors, "recurrent", T, slots=n, decode=every if filmed else 0),
                               "Town05", "CloudyNoon", list(range(10)), 0, short,
                               video=VideoConfig(Path(tmp), every=every) if filmed else None)
            seconds[filmed].append(time.perf_counter() - start)
        size = sum(p.stat().st_size for p in Path(tmp).glob("*.mp4")) / 10 / 2
    steps = sum(r["steps"] for r in out["routes"])
    print(f"video benchmark, MILE {profile.name} ({checkpoint or 'initial weights'}), recurrent, batch "
          f"{profile.eval_batch}, Town05 routes 0-9 cut to {route_length:g} m ({steps} agent steps), every "
          f"{every} tick(s), {kernels_of(profile.kernels)}")
    for filmed, values in seconds.items():
        print(f"  {'with video' if filmed else 'without':>10}: {', '.join(f'{v:.1f}' for v in values)} s")
    ratio = sum(seconds[True]) / sum(seconds[False])
    print(f"  recording adds {100 * (ratio - 1):.0f} % to the drive's wall time; {size / 1e6:.2f} MB a clip")


def _mile_for_bench(checkpoint: str | None, profile_name: str):
    """(model, profile, config) of a checkpoint, or the profile's MILE with its initial weights."""
    import torch

    from benchmark import kernels
    from benchmark.config import compose
    from benchmark.evaluate.agents import load_checkpoint
    from benchmark.models.registry import build_model
    from benchmark.profiles import profile_from

    if checkpoint:
        model, profile, cfg = load_checkpoint(checkpoint)
    else:
        cfg = compose([f"profile={profile_name}", "model=mile"])
        profile = profile_from(cfg)
        kernels.use(profile.kernels)
        torch.manual_seed(0)
        model = build_model(cfg.model, profile.sensors).eval()
    torch.set_num_threads(1)  # as an evaluation unit drives (benchmark/specs/units.py)
    return model, profile, cfg


def kernels_of(name: str) -> str:
    """"native kernels (ATen avx512, oneDNN on), <CPU>": what a bench's figures were computed with."""
    from benchmark import kernels

    info = kernels.describe()
    return f"{name} kernels (ATen {info['aten']}, oneDNN {'on' if info['onednn'] else 'off'}), {info['cpu']}"


def bench_ppo(checkpoint: str, steps: int) -> None:
    from dataclasses import replace

    import torch

    from benchmark.evaluate.agents import load_checkpoint
    from benchmark.models.baselines import roach_ppo

    torch.set_num_threads(1)
    model, profile, _ = load_checkpoint(checkpoint)
    cfg = replace(model.ppo, rollout_steps=steps)
    data = roach_ppo.ppo_episodes(profile.data)
    optimizer = torch.optim.Adam(model.coach.parameters(), lr=cfg.lr)
    start = time.perf_counter()
    batch, _, stats = roach_ppo.rollout(model.coach, data, steps, 0, model.cfg.gamma)
    rollout_s = time.perf_counter() - start
    start = time.perf_counter()
    update = roach_ppo.update(model.coach.train(), optimizer, batch, cfg, model.cfg.gamma)
    update_s = time.perf_counter() - start
    n = len(batch["reward"])
    print(f"PPO benchmark, {checkpoint} (profile {profile.name}), one thread, Roach's settings, {n} transitions")
    print(f"  rollout: {n / rollout_s:7.1f} transitions/s over {stats['episodes']} episodes "
          f"(mean return {stats['mean_return']:.1f}, {stats['infractions']} infractions)")
    print(f"  update:  {update_s:7.1f} s for {update['epochs']} epoch(s) (approx. KL {update['approx_kl']:.4f})")


def bench_skills(profile_name: str, agent: str, checkpoint: str | None) -> None:
    """The suite as `python -m benchmark.skills` drives it, timed from loading its skill files."""
    import torch

    from benchmark import kernels
    from benchmark.skills import run_skills

    torch.set_num_threads(1)  # a learned agent's forward passes, as an evaluation unit's
    start = time.perf_counter()
    out = run_skills(agent, checkpoint, profile_name)
    wall = time.perf_counter() - start
    print(f"skills benchmark, {agent}{f' ({checkpoint})' if checkpoint else ''}, profile {out['profile']}, batch "
          f"{out['batch']}, one thread, {kernels.cpu_name()}")
    print(f"  {len(out['instances'])} instances of {len(out['skills'])} skills, {out['agent_steps']} agent steps: "
          f"{wall:.1f} s ({out['agent_steps'] / out['wall_seconds']:.1f} agent steps/s while driving)")
    print("  passes: " + ", ".join(f"{s['name']} {s['passes']}/{s['n']}" for s in out["skills"]))


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m benchmark.bench")
    ap.add_argument("what", choices=["sim", "traffic", "render", "collect", "train", "deploy", "video", "ppo",
                                     "skills"])
    ap.add_argument("--agent", default="expert", help="skills: the agent, as benchmark.skills --agent names it")
    ap.add_argument("--checkpoint", default=None)
    ap.add_argument("--sequence-length", type=int, default=12)
    ap.add_argument("--frames", type=int, default=None)
    ap.add_argument("--episodes", type=int, default=8)
    add_profile(ap)
    ap.add_argument("--steps", type=int, default=None, help="default: sim 400, train 20, deploy 100")
    ap.add_argument("--seeds", default="0,1,2")
    ap.add_argument("--towns", default="Town01,Town02,Town03,Town04,Town05,Town06")
    ap.add_argument("--precision", default="fp32,bf16", help="train: the precisions to time, alternated (default fp32,bf16)")
    ap.add_argument("--kernels", default=None, choices=KERNELS, help="train: instead of the profile's kernels")
    ap.add_argument("--threads", type=int, default=None, help="train: torch threads (default: the profile's train.threads)")
    ap.add_argument("--side-by-side", action="store_true",
                    help="train: one training per core at once, 1 thread each, against one with every core")
    ap.add_argument("--breakdown", action="store_true",
                    help="train: time and FLOPs of each part of an iteration, and the share of a matmul's rate")
    ap.add_argument("--model", default="mile", help="train --breakdown: the model (mile or a baseline)")
    ap.add_argument("--batch", type=int, default=None, help="deploy: routes at once (default: the profile's eval.batch); "
                    "collect --checkpoint: episodes at once (default: the run's on_policy.batch)")
    ap.add_argument("--route-length", type=float, default=100.0, help="deploy, video: routes cut to this length (m)")
    ap.add_argument("--every", type=int, default=3, help="video: record every n-th tick (as drive --video-every)")
    args = ap.parse_args(argv)
    warnings.filterwarnings("ignore")
    if args.what == "render":
        bench_render(args.frames or 30)
        return 0
    if args.what == "collect":
        bench_collect(args.profile, args.episodes, args.frames or 100, args.checkpoint, args.batch)
        return 0
    if args.what == "deploy":
        bench_deploy(args.checkpoint, args.profile, args.steps or 100, args.sequence_length, args.batch,
                     args.route_length)
        return 0
    if args.what == "video":
        bench_video(args.checkpoint, args.profile, args.route_length, args.every)
        return 0
    if args.what == "ppo":
        bench_ppo(args.checkpoint, args.steps or 2048)
        return 0
    if args.what == "train":
        from benchmark.settings import PRECISIONS

        precisions = args.precision.split(",")
        bad = [p for p in precisions if p not in PRECISIONS]
        if bad:
            ap.error(f"--precision: {bad[0]!r} is not one of {', '.join(PRECISIONS)}")
        if args.threads is not None and args.threads < 1:
            print(f"error: --threads {args.threads}: a training needs at least 1 thread", file=sys.stderr)
            return 2
        if args.side_by_side:
            bench_side_by_side(args.profile, args.steps or 60, args.kernels)
        elif args.breakdown:
            bench_breakdown(args.profile, args.model, args.steps or 6, args.kernels)
        else:
            bench_train(args.profile, args.steps or 20, precisions, args.kernels, args.threads)
        return 0
    if args.what == "skills":
        bench_skills(args.profile, args.agent, args.checkpoint)
        return 0
    if args.what == "traffic":
        bench_traffic(args.profile, [int(s) for s in args.seeds.split(",")], args.towns.split(","))
        return 0
    profile = get_profile(args.profile)
    steps = args.steps or 400
    ours, vehicles = bench_ours(args.profile, steps)
    stock = bench_stock(int(round(vehicles)), steps, profile.world.sim_hz, profile.world.policy_hz)
    print(f"sim benchmark, profile {args.profile}, one core, {profile.world.sim_hz} Hz physics / "
          f"{profile.world.policy_hz} Hz agent, {steps} agent steps each")
    print(f"  ours  (Town05, expert, {vehicles:.1f} vehicles, pedestrians and lights): {ours:8.1f} steps/s")
    print(f"  stock (highway-env intersection-v0, ~{round(vehicles)} vehicles):          {stock:8.1f} steps/s")
    print(f"  cost per step, ours / stock: {stock / ours:.2f}x")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
