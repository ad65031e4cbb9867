"""Closed-loop driving of one agent over a set of routes, with the CARLA metrics per route and
aggregated.

An `Agent` (benchmark/evaluate/agent.py) drives `slots` routes at once: each tick it gets every
slot's observation (None for an idle slot) and returns one action per slot, so that a learned
agent runs one forward pass for all its routes. Each route keeps its own world, seeded as when
driven alone; a slot that finishes its route takes the next one. A learned agent's network
always runs at batch `slots`, idle slots padded, so a route's record does not depend on which
routes share its batch (tests/test_train.py, tests/test_baselines.py), only on the batch size, which the
evaluation's key names (benchmark/specs/plan.py).

Evaluation repeats (the paper evaluates each model three times): each route is driven `repeats`
times, repeat r in the traffic of seed `traffic_seed(seed, r)`; repeat 0 is the evaluation's own
seed. The agent and its noise keep the evaluation's seed, so repeats differ by traffic alone."""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

import gymnasium as gym

from benchmark import ENV_ID, metrics
from benchmark.evaluate.agent import Agent
from benchmark.evaluate.video import RouteVideo, VideoConfig
from benchmark.profiles import Profile

REPEAT_SEED_STRIDE = 1000  # repeat r drives in the traffic of seed + 1000 r: apart from every training seed


def traffic_seed(seed: int, repeat: int) -> int:
    return seed + REPEAT_SEED_STRIDE * repeat


@dataclass
class _Drive:
    position: int  # in the list of (repeat, route) drives
    route: int
    repeat: int
    env: Any
    obs: dict
    start: float
    steps: int = 0
    video: RouteVideo | None = None


def drive_routes(make_agent: Callable[[int], Agent], town: str, weather: str, routes: list[int], seed: int,
                 profile: Profile, progress: Callable[[dict], None] | None = None, batch: int | None = None,
                 video: VideoConfig | None = None, repeats: int = 1,
                 finished: Callable[[dict], None] | None = None) -> dict:
    """Drive every route to its end `repeats` times, `batch` at once (default: the profile's
    eval.batch); `make_agent(slots)` builds the agent. Returns the aggregate and the per-route
    results (repeat 0's routes in the order of `routes`, then repeat 1's, ...); `progress` gets each
    result in that order, `finished` each as its drive ends (a progress bar). With `video`, each
    drive's clip goes to video.folder (benchmark/evaluate/video.py) and its result names it."""
    slots = batch or profile.eval_batch
    agent = make_agent(slots)
    drives = [(repeat, route) for repeat in range(repeats) for route in routes]
    pending, driving = [(i, *d) for i, d in enumerate(drives)], [None] * slots
    done: dict[int, dict] = {}
    shown = 0
    while pending or any(driving):
        for k in range(slots):
            if driving[k] is None and pending:
                position, repeat, route = pending.pop(0)
                traffic = traffic_seed(seed, repeat)
                env = gym.make(ENV_ID, town=town, weather=weather, route=route, seed=traffic, world=profile.world,
                               max_route_length=profile.max_route_length, sensors=agent.sensors)
                obs, _ = env.reset(seed=traffic)
                agent.reset(k)
                driving[k] = _Drive(position, route, repeat, env, obs, time.perf_counter())
                if video is not None:
                    name = f"{Path(town).stem}_{weather}_seed{traffic}_route{route}.mp4"
                    driving[k].video = RouteVideo(video, Path(video.folder) / name, env.unwrapped.road_map,
                                                  profile.sensors.camera, profile.sensors.bev, profile.world.policy_hz)
        actions = agent.act([d.obs if d else None for d in driving], [d.env.unwrapped if d else None for d in driving])
        for k, d in enumerate(driving):
            if d is None:
                continue
            d.obs, _, terminated, truncated, info = d.env.step(actions[k])
            d.steps += 1
            if d.video is not None:
                d.video.add(d.env.unwrapped, d.obs, actions[k], info, *agent.video_overlay(k))
            if terminated or truncated:
                result = info["route"]
                result.update(town=town, weather=weather, seed=seed, repeat=d.repeat, steps=d.steps,
                              wall_seconds=round(time.perf_counter() - d.start, 3))
                result.update(agent.summary(k))
                if d.video is not None:
                    kept = d.video.close(result)
                    result["video"] = str(kept) if kept else None
                done[d.position] = result
                driving[k] = None
                if finished:
                    finished(result)
        while progress and shown < len(drives) and shown in done:
            progress(done[shown])
            shown += 1
    results = [done[i] for i in range(len(drives))]
    summary = metrics.aggregate(results)
    # Background traffic must be credible: the share of routes where NPCs crashed among themselves.
    summary["npc_collision_routes"] = sum(r["npc_collisions"] > 0 for r in results) / len(results)
    for key in ("inference_hz", "bev_iou"):
        if all(key in r for r in results):
            summary[key] = sum(r[key] for r in results) / len(results)
    return {"aggregate": summary, "routes": results}


def drive_route(make_agent: Callable[[int], Agent], town: str, weather: str, route: int, seed: int,
                profile: Profile, batch: int | None = None) -> dict:
    """Drive one route to its end and return its metrics (paper units) and infraction log."""
    return drive_routes(make_agent, town, weather, [route], seed, profile, batch=batch)["routes"][0]
