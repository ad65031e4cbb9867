"""Benchmarks (measure speed here, not in tests).

python -m benchmark.bench sim --profile small [--steps 400]
    steps/s of our world (Town05, the profile's traffic, the expert driving) and of stock
    highway-env intersection-v0 with the same number of vehicles, on one core, in one run.
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")  # one core: the budget the brief sets for the simulator
os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")

import argparse  # noqa: E402
import time  # noqa: E402
import warnings  # noqa: E402

import gymnasium as gym  # noqa: E402
import numpy as np  # noqa: E402

from benchmark.profiles import get_profile  # noqa: E402
from benchmark.sim import ENV_ID  # noqa: E402
from benchmark.sim.expert import Expert  # noqa: E402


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
    import highway_env  # noqa: F401  (registers the envs)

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


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m benchmark.bench")
    ap.add_argument("what", choices=["sim"])
    ap.add_argument("--profile", default="small")
    ap.add_argument("--steps", type=int, default=400)
    args = ap.parse_args(argv)
    warnings.filterwarnings("ignore")
    profile = get_profile(args.profile)
    ours, vehicles = bench_ours(args.profile, args.steps)
    stock = bench_stock(int(round(vehicles)), args.steps, profile.world.sim_hz, profile.world.policy_hz)
    print(f"sim benchmark, profile {args.profile}, one core, {profile.world.sim_hz} Hz physics / "
          f"{profile.world.policy_hz} Hz agent, {args.steps} agent steps each")
    print(f"  ours  (Town05, expert, {vehicles:.1f} vehicles, pedestrians and lights): {ours:8.1f} steps/s")
    print(f"  stock (highway-env intersection-v0, ~{round(vehicles)} vehicles):          {stock:8.1f} steps/s")
    print(f"  cost per step, ours / stock: {stock / ours:.2f}x")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
