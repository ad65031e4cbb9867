"""The skills suite: every instance of the chosen skills driven by one agent, batched as the closed
loop drives routes (benchmark/evaluate/closed_loop.py): `batch` instances at once, one `act` per
tick for all of them, each in its own world seeded by its instance, a slot taking the next instance
when its own ends. A learned agent runs at the full batch (idle slots padded), so an instance's
result does not depend on the instances beside it.

`run_skills` is the API a runner calls: an agent (as `benchmark.drive --agent` names it, with its
checkpoint), a profile and skills in, the JSON-able result out.
"""

from __future__ import annotations

import time
from collections import Counter
from dataclasses import dataclass
from pathlib import Path
from statistics import median
from typing import Callable

from benchmark.evaluate.agent import Agent
from benchmark.evaluate.factory import agent_factory
from benchmark.evaluate.video import RouteVideo, VideoConfig
from benchmark.profiles import Profile
from benchmark.skills.rules import judge, wilson
from benchmark.skills.scenario import Scenario, ScenarioError, available_skills, load_skill
from benchmark.skills.stage import Stage

ENDINGS = ("agent_blocked", "route_deviation", "timeout")  # terminations that are infractions of their own


@dataclass
class _Slot:
    index: int  # in the list of instances
    stage: Stage
    start: float
    clip: RouteVideo | None = None


def drive_instances(make_agent: Callable[[int], Agent], instances: list[Scenario], profile: Profile,
                    batch: int | None = None, video: VideoConfig | None = None,
                    progress: Callable[[dict], None] | None = None) -> list[dict]:
    """Every instance to its end, `batch` at once (default: the profile's eval.batch); one result
    per instance, in their order. With `video`, the failed instances' clips stay in its folder."""
    slots = batch or profile.eval_batch
    agent = make_agent(slots)
    pending, driving = list(enumerate(instances)), [None] * slots
    done: dict[int, dict] = {}
    while pending or any(driving):
        for k in range(slots):
            if driving[k] is None and pending:
                index, scenario = pending.pop(0)
                stage = Stage(scenario, profile, agent.sensors)
                agent.reset(k)
                clip = None
                if video is not None:
                    path = Path(video.folder) / (scenario.name.replace("/", "_") + ".mp4")
                    clip = RouteVideo(video, path, stage.base.road_map, profile.sensors.camera, profile.sensors.bev,
                                      profile.world.policy_hz)
                driving[k] = _Slot(index, stage, time.perf_counter(), clip)
        actions = agent.act([d.stage.obs if d else None for d in driving], [d.stage.base if d else None for d in driving])
        for k, d in enumerate(driving):
            if d is None:
                continue
            d.stage.step(actions[k])
            if d.clip is not None:
                d.clip.add(d.stage.base, d.stage.obs, actions[k], d.stage.info, *agent.video_overlay(k))
            if d.stage.done:
                done[d.index] = _result(d)
                driving[k] = None
                if progress:
                    progress(done[d.index])
    return [done[i] for i in range(len(instances))]


def _result(slot: _Slot) -> dict:
    stage = slot.stage
    scenario, trace = stage.scenario, stage.trace()
    outcome = judge(scenario, trace)
    events = Counter(trace.events())
    if trace.termination in ENDINGS:
        events[trace.termination] += 1
    if any(k.outside for k in trace.ticks):
        events["outside_lane"] += 1
    result = {"name": scenario.name, "skill": scenario.skill, "passed": outcome.passed, "why": outcome.why,
              "act": outcome.act, "town": scenario.town, "weather": scenario.weather, "seed": scenario.seed,
              "termination": trace.termination, "events": dict(events), "sim_seconds": trace.ticks[-1].t,
              "steps": len(trace.ticks) - 1, "wall_seconds": round(time.perf_counter() - slot.start, 3)}
    if slot.clip is not None:
        kept = slot.clip.close(stage.base.result())
        if outcome.passed and kept:
            kept.unlink(missing_ok=True)
        result["video"] = None if outcome.passed or not kept else str(kept)
    return result


def summarise(name: str, results: list[dict]) -> dict:
    """One skill's row: passes / n, the Wilson 95 % interval, the median time to act (over the
    instances that passed), the infractions seen and the reasons for failing."""
    passes, n = sum(r["passed"] for r in results), len(results)
    low, high = wilson(passes, n)
    acts = [r["act"] for r in results if r["act"] is not None]
    infractions = Counter()
    for r in results:
        infractions.update(r["events"])
    return {"name": name, "passes": passes, "n": n, "rate": passes / n if n else 0.0, "low": low, "high": high,
            "act_median": median(acts) if acts else None, "infractions": dict(sorted(infractions.items())),
            "failures": dict(Counter(r["why"] for r in results if not r["passed"]).most_common())}


def select(skills: list[str] | None, instances: int | None) -> list[tuple[str, list[Scenario]]]:
    """The skills (names or skill files; default all shipped) and the first `instances` of each."""
    chosen = []
    for name in skills or available_skills():
        skill = load_skill(name)
        chosen.append((skill.name, list(skill.instances[:instances] if instances else skill.instances)))
    return chosen


def run_skills(agent: str, checkpoint: str | None = None, profile: str = "small", skills: list[str] | None = None,
               instances: int | None = None, agent_kwargs: dict | None = None, batch: int | None = None,
               video: VideoConfig | None = None, progress: Callable[[dict], None] | None = None,
               mode: str = "recurrent") -> dict:
    """The suite's result for one agent: {"skills": [row per skill], "instances": [...], ...}; a MILE
    checkpoint deploys in `mode` (benchmark.evaluate.modes). Raises ScenarioError or TownError (a bad
    skill file or name), CheckpointError, AgentError."""
    if instances is not None and instances < 1:
        raise ScenarioError(f"instances {instances}: the number of instances per skill, at least 1")
    chosen = select(skills, instances)
    make_agent, used = agent_factory(agent, checkpoint, profile, agent_kwargs, mode=mode,
                                     decode=video.every if video else 0)
    flat = [scenario for _, group in chosen for scenario in group]
    start = time.perf_counter()
    results = drive_instances(make_agent, flat, used, batch, video, progress)
    wall = time.perf_counter() - start
    rows = [summarise(name, [r for r in results if r["skill"] == name]) for name, _ in chosen]
    return {"agent": agent, "checkpoint": checkpoint, "profile": used.name, "batch": batch or used.eval_batch, "mode": mode,
            "skills": rows, "instances": results, "wall_seconds": round(wall, 2),
            "agent_steps": sum(r["steps"] for r in results)}
