"""The world's rules, driven for real: lights, the expert at a red light and for a pedestrian,
determinism, and the diagnostic lane keeper firing the metrics."""

from dataclasses import replace

import numpy as np
import pytest

from benchmark.sim.driver import DriverParams
from benchmark.sim.env import UrbanDrivingEnv
from benchmark.sim.expert import EXPERT_PARAMS, Expert, LaneKeeper
from benchmark.sim.lanes import PolylineLane
from benchmark.sim.pedestrians import Pedestrian
from benchmark.sim.signals import GREEN, RED, YELLOW, SignalPlan
from benchmark.sim.town import parse_town
from benchmark.sim import env as env_module
from benchmark.sim.road_map import build_road_map
from tests.conftest import cross_town


def make_env(monkeypatch, town: dict, route: str = "r0", seed: int = 0) -> UrbanDrivingEnv:
    road_map = build_road_map(parse_town(town))
    monkeypatch.setattr(env_module, "road_map_of", lambda name: road_map)
    env = UrbanDrivingEnv(town="Cross", weather="ClearNoon", route=route, seed=seed)
    env.reset(seed=seed)
    return env


def run(env, agent, steps: int = 600, each=None):
    info = {}
    for _ in range(steps):
        _, _, term, trunc, info = env.step(agent(env.world))
        if each:
            each(env)
        if term or trunc:
            return info["route"]
    return env.result()


def test_light_phases_cycle():
    plan = SignalPlan(green=10, yellow=3, all_red=2, groups=2, offset=0)
    assert [plan.state(0, t) for t in (0, 9.9, 10, 12.9, 13, 29.9)] == [GREEN, GREEN, YELLOW, YELLOW, RED, RED]
    assert [plan.state(1, t) for t in (0, 14.9, 15, 25, 28)] == [RED, RED, GREEN, YELLOW, RED]
    assert plan.red_elapsed(0, 13.0) == pytest.approx(0.0) and plan.red_elapsed(0, 20.0) == pytest.approx(7.0)
    assert plan.red_elapsed(1, 2.0) == pytest.approx(4.0) and plan.red_elapsed(0, 5.0) is None
    # never green on both groups at once
    assert not any(plan.state(0, t) == GREEN and plan.state(1, t) == GREEN for t in np.arange(0, 60, 0.1))


def hold_red(env, seconds: float = 35.0) -> None:
    """Red for the route's arm (W) for the first `seconds`, then green."""
    group = env.road_map.arms["J"]["W"].signal_group
    cycle = 2 * seconds
    plan = SignalPlan(green=seconds - 5, yellow=3, all_red=2, groups=2, offset=0)
    offset = (seconds - group * seconds) % cycle  # t = 0 falls right after this group's yellow
    env.world.signals.plans["J"] = SignalPlan(plan.green, plan.yellow, plan.all_red, 2, offset)
    assert env.world.signals.state("J", "W") == RED


LATE_STOP = replace(EXPERT_PARAMS, stop_headway=0.6, stop_braking=4.0)


def approach_red(monkeypatch, params: DriverParams | None) -> tuple[dict, list[tuple[float, float]]]:
    """The expert's drive through the Cross junction held red: its route result and (distance of
    its front to the stop line, speed) at each step while red."""
    env = make_env(monkeypatch, cross_town())
    hold_red(env)
    trace = []
    arm = env.road_map.arms["J"]["W"]

    def watch(env):
        to_line = float((arm.stop_line[0] - env.world.ego.position) @ -arm.u) - env.world.ego.LENGTH / 2
        if env.world.signals.state("J", "W") == RED:
            trace.append((to_line, env.world.ego.speed))

    return run(env, Expert(params), each=watch), trace


@pytest.mark.parametrize("params", [None, LATE_STOP], ids=["default", "late_stop"])
def test_expert_stops_at_red_light(monkeypatch, params):
    result, trace = approach_red(monkeypatch, params)
    assert any(speed < 0.1 and 0 < to_line < 6 for to_line, speed in trace), "the expert never waited at the stop line"
    assert result["infractions"]["red_light"] == 0
    assert result["termination"] == "route_completed"


def test_a_shorter_stop_headway_brakes_later(monkeypatch):
    """DriverParams.stop_headway: the expert keeps more of its speed until the light is near."""
    def speed_at(trace, metres):
        return min(trace, key=lambda p: abs(p[0] - metres))[1]

    default, late = (approach_red(monkeypatch, params)[1] for params in (None, LATE_STOP))
    assert speed_at(late, 15.0) > speed_at(default, 15.0) + 0.3
    assert speed_at(late, 25.0) >= speed_at(default, 25.0)


def test_a_firmer_stop_braking_brakes_later(monkeypatch):
    """DriverParams.stop_braking alone: IDM's comfortable braking b shrinks the desired gap to the
    line, so the expert holds its speed longer and still stops before it."""
    def speed_at(trace, metres):
        to_line, speed = np.array(sorted(trace)).T
        return float(np.interp(metres, to_line, speed))

    firm = replace(EXPERT_PARAMS, stop_braking=2.5 * EXPERT_PARAMS.comfort_braking)
    (_, default), (result, late) = (approach_red(monkeypatch, params) for params in (None, firm))
    for metres in (10.0, 15.0, 20.0):
        assert speed_at(late, metres) > speed_at(default, metres) + 0.1
    assert result["infractions"]["red_light"] == 0
    assert any(speed < 0.1 and 0 < to_line < 6 for to_line, speed in late), "the firmer expert never waited"


def test_lane_keeper_runs_the_red_light(monkeypatch):
    env = make_env(monkeypatch, cross_town())
    hold_red(env)
    result = run(env, LaneKeeper())
    assert result["infractions"]["red_light"] == 1
    assert result["log"][0]["speed"] > 2.0 and result["log"][0]["bearing"] is None
    assert result["infraction_penalty"] == pytest.approx(70.0)


def crossing_pedestrian(env, ahead: float = 35.0) -> Pedestrian:
    """A pedestrian walking slowly across the ego's lane `ahead` metres in front of it."""
    ego = env.world.ego
    lane = env.road_map.lanes[ego.path[0]]
    s = ego.s + ahead
    start, end = lane.position(s, -2.5), lane.position(s, 6.0)
    crowd = env.world.crowd
    p = Pedestrian(999, PolylineLane(np.stack([start, end]), 1.0, 1.5), -1, 0.0, 0.5, None, jaywalking=True,
                   after=(0, 0.0, True))
    crowd.people.append(p)
    return p


def test_expert_yields_to_crossing_pedestrian(monkeypatch):
    env = make_env(monkeypatch, cross_town())
    env.world.signals.plans.clear()  # no lights: only the pedestrian can stop the car
    crossing_pedestrian(env)
    slowest = []
    result = run(env, Expert(), steps=80, each=lambda e: slowest.append(e.world.ego.speed))
    assert result["infractions"]["collision_pedestrian"] == 0
    assert min(slowest[10:]) < 1.0  # from 6 m/s to a crawl: it let the pedestrian pass


def test_lane_keeper_hits_crossing_pedestrian(monkeypatch):
    env = make_env(monkeypatch, cross_town())
    env.world.signals.plans.clear()
    crossing_pedestrian(env)
    result = run(env, LaneKeeper(), steps=80)
    assert result["infractions"]["collision_pedestrian"] == 1
    hit = next(e for e in result["log"] if e["type"] == "collision_pedestrian")
    assert hit["speed"] > 2.0 and abs(hit["bearing"]) < 45.0  # it drove into someone ahead of it


def test_same_seed_same_drive(monkeypatch):
    town = cross_town(vehicles=(40, 40), pedestrians=(40, 40))
    results = []
    for _ in range(2):
        env = make_env(monkeypatch, town, seed=3)
        positions = []
        result = run(env, Expert(), steps=150, each=lambda e: positions.append(
            np.concatenate([e.world.ego.position] + [c.position for c in e.world.cars])))
        results.append((result, positions))
    assert results[0][0] == results[1][0]
    assert all(np.array_equal(a, b) for a, b in zip(results[0][1], results[1][1]))
    assert len(results[0][1][-1]) > 2  # there was traffic to reproduce


def test_blocked_agent_terminates(monkeypatch):
    env = make_env(monkeypatch, cross_town())
    result = run(env, lambda world: np.array([-1.0, 0.0], np.float32), steps=1000)
    assert result["termination"] == "agent_blocked"
    assert result["sim_time"] == pytest.approx(90.2, abs=0.25)  # slow from the first tick at 0.2 s


def test_stop_sign_expert_stops_lane_keeper_does_not(monkeypatch):
    town = cross_town(junction="priority")  # major road N-S: the route W -> E has a stop sign
    env = make_env(monkeypatch, town)
    assert env.road_map.arms["J"]["W"].stop_sign and not env.road_map.arms["J"]["N"].stop_sign
    assert run(env, Expert())["infractions"]["stop_sign"] == 0
    env = make_env(monkeypatch, town)
    result = run(env, LaneKeeper())
    assert result["infractions"]["stop_sign"] == 1
    assert result["infraction_penalty"] == pytest.approx(80.0)
