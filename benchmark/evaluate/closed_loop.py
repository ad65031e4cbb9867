"""Closed-loop driving of one agent over a set of routes, with the CARLA metrics per route and
aggregated. Agents are called as agent(obs, env) -> action (benchmark.evaluate.agents); an agent
with `sensors` gets the sensors' observations, the privileged ones read the world."""

from __future__ import annotations

import time
from typing import Callable

import gymnasium as gym

from benchmark import ENV_ID, metrics
from benchmark.profiles import Profile


def drive_route(make_agent: Callable[[], object], town: str, weather: str, route: int, seed: int,
                profile: Profile) -> dict:
    """Drive one route to its end and return its metrics (paper units) and infraction log."""
    agent = make_agent()
    env = gym.make(ENV_ID, town=town, weather=weather, route=route, seed=seed, world=profile.world,
                   max_route_length=profile.max_route_length, sensors=agent.sensors)
    obs, _ = env.reset(seed=seed)
    world_env = env.unwrapped
    start = time.perf_counter()
    steps = 0
    while True:
        obs, _, terminated, truncated, info = env.step(agent(obs, world_env))
        steps += 1
        if terminated or truncated:
            break
    result = info["route"]
    result.update(town=town, weather=weather, seed=seed, steps=steps,
                  wall_seconds=round(time.perf_counter() - start, 3))
    if hasattr(agent, "summary"):
        result.update(agent.summary())
    return result


def drive_routes(make_agent: Callable[[], object], town: str, weather: str, routes: list[int], seed: int,
                 profile: Profile, progress: Callable[[dict], None] | None = None) -> dict:
    results = []
    for route in routes:
        results.append(drive_route(make_agent, town, weather, route, seed, profile))
        if progress:
            progress(results[-1])
    summary = metrics.aggregate(results)
    # Background traffic must be credible: the share of routes where NPCs crashed among themselves.
    summary["npc_collision_routes"] = sum(r["npc_collisions"] > 0 for r in results) / len(results)
    for key in ("inference_hz", "bev_iou"):
        if all(key in r for r in results):
            summary[key] = sum(r[key] for r in results) / len(results)
    return {"aggregate": summary, "routes": results}
