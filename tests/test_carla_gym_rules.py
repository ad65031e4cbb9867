"""Conformance of the scores with carla_gym's criteria (zhejz/carla-roach, the code wayveai/mile
vendors), rule by rule, on scripted tick traces.

Each case scripts the ego's poses, speeds, the light's state and the contacts tick by tick,
drives them through our criteria, and asserts the number carla_gym's code gives for the same
trace; the carla_gym function it follows is named beside it (paths under
`carla_gym/core/task_actor/`). The world is the real one, on the hand-made Cross town: a single
junction J at the origin, the route W -> J -> E along y = -1.75 (eastward lane, 3.5 m wide),
its stop line at x = -11, the ego 5 m long (tail segment 2.0-3.5 m behind its centre).
"""

from __future__ import annotations

import numpy as np
import pytest

from benchmark import metrics
from benchmark.metrics import CollisionFilter, Infraction, RouteMetrics, TerminationMonitor
from benchmark.sim import env as env_module
from benchmark.sim import hazards
from benchmark.sim.criteria import LaneCriterion
from benchmark.sim.env import UrbanDrivingEnv
from benchmark.sim.road_map import build_road_map
from benchmark.sim.signals import GREEN, RED, YELLOW
from benchmark.sim.town import parse_town
from benchmark.sim.vehicle import Car
from tests.conftest import cross_town

LANE_Y = -1.75  # the route's eastward lane on W -> J
DT = 0.1  # CARLA's and our physics tick


def world_of(monkeypatch, junction: str = "signalised"):
    road_map = build_road_map(parse_town(cross_town(junction=junction)))
    monkeypatch.setattr(env_module, "road_map_of", lambda name: road_map)
    env = UrbanDrivingEnv(town="Cross", weather="ClearNoon", route="r0", seed=0)
    env.reset(seed=0)
    return env.world


def place(world, x: float, y: float = LANE_Y, heading: float = 0.0, speed: float = 5.0) -> None:
    ego = world.ego
    ego.position = np.array([x, y], float)
    ego.heading, ego.speed = heading, speed
    ego.on_state_update()


def script_light(world, states) -> None:
    """The W arm's light follows `states` (a callable of the tick); the others stay green."""
    world.signals.state = lambda j, nb: states() if (j, nb) == ("J", "W") else GREEN


def drive(world, xs, light=lambda x: RED, speed: float = 5.0) -> list[tuple[float, str]]:
    """Ticks with the ego's centre at each x (and the W light at light(x)); the (x, event) of
    every red light or stop sign run."""
    now = {"x": xs[0]}
    script_light(world, lambda: light(now["x"]))
    runs = []
    for x in xs:
        now["x"] = x
        place(world, x, speed=speed if not callable(speed) else speed(x))
        if world.red_lights.tick(world) is not None:
            runs.append((x, "red_light"))
        if world.stop_signs.tick(world) is not None:
            runs.append((x, "stop_sign"))
    return runs


def ticks(start: float, end: float, step: float = 0.5) -> np.ndarray:
    return np.arange(start, end + 1e-9, step)


# --- red light: criteria/run_red_light.py, RunRedLight.tick ------------------------------------


def test_red_light_is_run_when_the_tail_crosses_the_line(monkeypatch):
    """Tail segment (-0.8 x extent to -(extent + 1 m)) over the stop line while red: one run, at
    the first tick the segment touches the line (centre at x = -9.0), counted once."""
    world = world_of(monkeypatch)
    assert drive(world, ticks(-40.0, 20.0)) == [(-9.0, "red_light")]


def test_a_stop_with_the_nose_over_the_line_is_no_run(monkeypatch):
    """Stopped with the centre at -9.5 (the front 4 m past the line, the tail segment from -11.5 to
    -13.0): carla_gym tests the tail only, so nothing is run; the front-crossing rule counted it."""
    world = world_of(monkeypatch)
    assert drive(world, list(ticks(-40.0, -9.5)) + [-9.5] * 50) == []


def test_a_late_yellow_entry_is_run_if_red_before_the_tail_crosses(monkeypatch):
    """Front over the line at yellow (centre -8.5 at -11 + 2.5), the light red from x = -9.5 on:
    the tail then crosses at red, a run."""
    world = world_of(monkeypatch)
    light = lambda x: YELLOW if x < -9.5 else RED  # noqa: E731
    assert drive(world, ticks(-40.0, 20.0), light) == [(-9.0, "red_light")]
    world = world_of(monkeypatch)
    assert drive(world, ticks(-40.0, 20.0), lambda x: YELLOW if x < -7.0 else RED) == []  # tail over at yellow


def test_the_same_red_light_counts_once_until_another_is_run(monkeypatch):
    """`_last_red_light_id`: driving over the same red light's line twice counts it once."""
    world = world_of(monkeypatch)
    assert drive(world, list(ticks(-40.0, 0.0)) + list(ticks(-40.0, 0.0))) == [(-9.0, "red_light")]


def test_a_red_light_is_not_run_leaving_the_junction(monkeypatch):
    """`dot_ve_wp > 0`: a car driving west over the W arm's stop line is not entering by it."""
    world = world_of(monkeypatch)
    script_light(world, lambda: RED)
    for x in ticks(20.0, -40.0, -0.5):
        place(world, x, heading=np.pi)
        assert world.red_lights.tick(world) is None


# --- stop sign: criteria/run_stop_sign.py, RunStopSign.tick --------------------------------------


def test_a_stop_anywhere_in_the_look_ahead_counts(monkeypatch):
    """Queued 15 m short of the sign's volume (behind a car, say): the volume is within the 20 m
    of lane ahead (`is_affected_by_stop`), so that stop completes it and no run is scored. The
    5 m rule at the line scored it."""
    world = world_of(monkeypatch, "priority")
    speed = lambda x: 0.0 if x == -30.0 else 5.0  # noqa: E731
    assert drive(world, ticks(-60.0, 20.0), speed=speed) == []


def test_a_stop_sign_is_run_on_leaving_its_volume(monkeypatch):
    """No stop: the run is scored when the volume (x in (-14.5, -11)) is behind the car, at the
    first tick its centre is at -11.0, not when the front crosses the line."""
    world = world_of(monkeypatch, "priority")
    assert drive(world, ticks(-60.0, 20.0)) == [(-11.0, "stop_sign")]


def test_a_stop_before_the_look_ahead_does_not_count(monkeypatch):
    """Stopped at x = -40: the volume (from -14.5) is more than 20 m ahead, no sign is targeted
    yet, so the stop does not complete it and the sign is run."""
    world = world_of(monkeypatch, "priority")
    speed = lambda x: 0.0 if x == -40.0 else 5.0  # noqa: E731
    assert drive(world, ticks(-60.0, 20.0), speed=speed) == [(-11.0, "stop_sign")]


def test_a_stop_sign_never_entered_is_not_run(monkeypatch):
    """`_affected_by_stop` stays False while the centre never enters the volume: no run."""
    world = world_of(monkeypatch, "priority")
    assert drive(world, ticks(-60.0, -15.0)) == []


# --- outside and wrong lane: criteria/outside_route_lane.py -------------------------------------


def test_outside_lane_beyond_half_width_plus_1_3_m(cross_map):
    """`_is_outside_driving_lanes`: outside when farther than width / 2 + 1.3 m = 3.05 m from the
    nearest driving lane's centre. South of the eastward lane (nothing beyond it)."""
    lanes = LaneCriterion(cross_map, np.array([-60.0, LANE_Y]))
    assert lanes.tick(np.array([-60.0, LANE_Y - 3.0]), 0.0) == (False, False)
    assert lanes.tick(np.array([-60.0, LANE_Y - 3.1]), 0.0)[0] is True
    assert lanes.tick(np.array([-60.0, LANE_Y - 1.0]), 0.0)[0] is False  # the 0.25 m rule said outside


def test_wrong_lane_toggles_on_a_jump_of_the_lane_direction(cross_map):
    """`_is_at_wrong_lane`: into the westward lane (its direction 180 deg from the last lane's)
    the flag turns on, and back it turns off; a car in the junction is never in a wrong lane."""
    lanes = LaneCriterion(cross_map, np.array([-60.0, LANE_Y]))
    assert lanes.tick(np.array([-60.0, LANE_Y]), 0.0) == (False, False)
    assert lanes.tick(np.array([-58.0, 1.75]), 0.0) == (False, True)
    assert lanes.tick(np.array([-56.0, 1.75]), 0.0) == (False, True)  # same lane: unchanged
    assert lanes.tick(np.array([-54.0, LANE_Y]), 0.0) == (False, False)
    lanes = LaneCriterion(cross_map, np.array([-60.0, 1.75]))
    assert lanes.tick(np.array([0.0, 0.0]), 0.0)[1] is False  # in J


def test_wrong_lane_after_a_junction_is_the_car_against_its_lane(cross_map):
    """Leaving J into a road: wrong when the car points more than 120 deg off the lane's way."""
    lanes = LaneCriterion(cross_map, np.array([0.0, 0.0]))
    assert lanes.tick(np.array([0.0, 0.0]), 0.0) == (False, False)
    assert lanes.tick(np.array([20.0, 1.75]), 0.0) == (False, True)  # the westward lane, driven east
    lanes = LaneCriterion(cross_map, np.array([0.0, 0.0]))
    lanes.tick(np.array([0.0, 0.0]), 0.0)
    assert lanes.tick(np.array([20.0, 1.75]), np.radians(70.0)) == (False, False)  # 110 deg off: not wrong


# --- the penalty: ego_vehicle_handler.py, EgoVehicleHandler.tick (score_penalty) ----------------


def _route(length: float, outside_and_wrong: float) -> dict:
    metrics_ = RouteMetrics(length)
    for i in range(int(length)):  # 1 m of route a tick; the first `outside_and_wrong` m both flags
        both = i < outside_and_wrong
        metrics_.tick(0.1 * i, (float(i), 0.0), 1.0, float(i + 1), both, 0.0, both)
    return metrics_.result("route_completed")


def test_outside_and_wrong_lane_metres_both_count_and_are_not_clipped():
    """300 of 500 m both outside and wrong: 1 - (300 + 300) / 500 = -0.2, DS max(RC x IP, 0) = 0."""
    route = _route(500.0, 300.0)
    assert route["infraction_penalty"] == pytest.approx(-20.0)
    assert route["driving_score"] == 0.0
    assert route["wrong_lane_fraction"] == pytest.approx(0.6)
    assert metrics.recompute(route)["driving_score"] == 0.0


def test_per_km_rates_divide_by_route_progress():
    """`completed_length`: route_completed_in_m / 1000, at least 0.001 km, even for a completed
    route (995 m of a 1,000 m route completed: 1 / 0.995 km)."""
    metrics_ = RouteMetrics(1000.0)
    metrics_.tick(0.0, (0.0, 0.0), 995.0, 995.0, False, 0.0)
    metrics_.add(Infraction("red_light", 1.0, (0.0, 0.0)))
    route = metrics_.result("route_completed")
    assert route["route_completion"] == 100.0
    assert route["infractions_per_km"]["red_light"] == pytest.approx(1 / 0.995)


# --- collisions: criteria/collision.py, Collision._on_collision and Collision.tick ---------------


def scrape(actor: int, metres: float, step: float = 0.5) -> int:
    """Contacts with `actor` every tick while the ego slides `metres` along it: the count."""
    collisions, count = CollisionFilter(), 0
    for x in ticks(0.0, metres, step):
        collisions.register(actor, (x, 0.0), {"x": x})
        count += collisions.tick((x, 0.0)) is not None
    return count


def test_a_scrape_of_the_map_counts_once_per_3_m():
    """Map geometry (id 0) never arms the same-actor memory: 12 m of wall counts at 0, 3.5, 7.0 and
    10.5 m (each the first contact more than 3 m from every spot kept), 4 collisions, DS 0.65^4."""
    assert scrape(metrics.MAP_ACTOR, 12.0) == 4
    assert 100 * metrics.infraction_penalty([{"type": "collision_static"}] * 4, 0.0) == pytest.approx(17.85, abs=0.01)
    assert scrape(7, 12.0) == 1  # a car: the same actor is not counted again


def test_the_same_actor_is_not_counted_again_until_another_is_hit():
    """carla_gym's 5 s expiry compares the episode clock with the event's absolute timestamp, so it
    never fires: the same car hit again 5.2 s (or a minute) later, far from the first spot, is not
    counted (DS 60, not 36); after another actor it is."""
    collisions = CollisionFilter()
    assert collisions.register(7, (0.0, 0.0))
    collisions.tick((0.0, 0.0))
    for x in (26.0, 300.0):  # 5.2 s at 5 m/s, and much later
        collisions.tick((x, 0.0))
        assert not collisions.register(7, (x, 0.0))
    assert collisions.register(8, (310.0, 0.0))
    collisions.tick((330.0, 0.0))
    assert collisions.register(7, (330.0, 0.0))


def test_collision_area_boundaries_3_m_and_5_m():
    """A contact within 3 m (`<= _min_area_of_collision`) of a kept spot is the same collision; a
    spot is kept while the ego is within 5 m (`<= _max_area_of_collision`)."""
    collisions = CollisionFilter()
    assert collisions.register(metrics.MAP_ACTOR, (0.0, 0.0))
    collisions.tick((0.0, 0.0))
    assert not collisions.register(metrics.MAP_ACTOR, (3.0, 0.0))
    assert collisions.register(metrics.MAP_ACTOR, (3.01, 0.0))
    collisions = CollisionFilter()
    collisions.register(9, (0.0, 0.0))
    collisions.tick((5.0, 0.0))
    assert collisions.locations == [(0.0, 0.0)]
    collisions.tick((5.01, 0.0))
    assert collisions.locations == []


def test_at_most_one_collision_counts_a_tick():
    """`_collision_info` keeps the tick's last event: two new actors hit in one tick count once."""
    collisions = CollisionFilter()
    assert collisions.register(7, (0.0, 0.0), {"actor": 7})
    assert collisions.register(8, (3.5, 0.0), {"actor": 8})
    assert collisions.tick((3.5, 0.0)) == {"actor": 8}
    assert collisions.tick((3.5, 0.0)) is None


# --- termination: terminal/leaderboard.py with the criteria it reads -----------------------------


def test_route_completed_needs_more_than_99_percent_and_less_than_10_m():
    """TaskVehicle._is_route_completed: `> percentage_threshold` and `< distance_threshold`."""
    monitor = TerminationMonitor(100.0)
    assert monitor.update(1.0, 5.0, 99.0, 0.5, 5.0) is None  # exactly 99 %
    assert monitor.update(2.0, 5.0, 99.01, 0.5, 10.0) is None  # exactly 10 m
    assert monitor.update(3.0, 5.0, 99.01, 0.5, 9.99) == "route_completed"


def test_route_deviation_30_m_and_30_percent_of_route_progress():
    """RouteDeviation.tick: farther than 30 m ends it; progress made farther than 15 m off counts
    towards 30 % of the route (strictly more ends it); metres driven without progress do not."""
    monitor = TerminationMonitor(100.0)
    assert monitor.update(1.0, 5.0, 10.0, 30.0, 90.0) is None
    assert monitor.update(2.0, 5.0, 10.0, 30.01, 90.0) == "route_deviation"
    monitor = TerminationMonitor(100.0)
    for i in range(1, 7):  # 5 m of route a tick at 20 m off: 30 m, exactly 30 %
        assert monitor.update(float(i), 5.0, 5.0 * i, 20.0, 90.0) is None
    assert monitor.update(7.0, 5.0, 30.5, 20.0, 90.0) == "route_deviation"
    monitor = TerminationMonitor(500.0)
    for i in range(1, 37):  # 180 m driven 20 m off the route without progress: no deviation
        assert monitor.update(float(i), 5.0, 50.0, 20.0, 450.0) is None


def test_blocked_after_more_than_90_s_since_the_last_moving_tick():
    """Blocked.tick: `relative_simulation_time - _time_last_valid_state > 90`, the last valid
    state being the last tick at 0.1 m/s or more."""
    monitor = TerminationMonitor(1000.0)
    assert monitor.update(10.0, 0.1, 10.0, 0.0, 900.0) is None  # moving (0.1 is not below)
    assert monitor.update(10.2, 0.0, 10.0, 0.0, 900.0) is None
    assert monitor.update(100.0, 0.0, 10.0, 0.0, 900.0) is None  # 90.0 s: not more
    assert monitor.update(100.2, 0.0, 10.0, 0.0, 900.0) == "agent_blocked"


def test_no_timeout_a_drive_at_half_a_metre_a_second_can_reach():
    """terminal/leaderboard.py with MILE's config (no max_time) has no timeout: a car creeping at
    0.5 m/s over 300 m completes; only a slower one meets the guard, and ends unfinished."""
    monitor = TerminationMonitor(300.0)
    t, reason = 0.0, None
    while reason is None:
        t += 0.2
        reason = monitor.update(t, 0.5, 0.5 * t, 0.0, 300.0 - 0.5 * t)
    assert reason == "route_completed"
    monitor, t, reason = TerminationMonitor(300.0), 0.0, None
    while reason is None:
        t += 0.2
        reason = monitor.update(t, 0.2, 0.2 * t, 0.0, 300.0 - 0.2 * t)
    assert reason == "timeout" and t > 300.0 / 0.5


# --- the reward's hazards: reward/valeo_action.py, utils/hazard_actor.py ------------------------


def _car(world, x: float, y: float, heading: float = 0.0) -> None:
    lane = ("W>J", "J<W", 0) if heading == 0.0 else ("J>W", "W<J", 0)
    s = world.road_map.lanes[lane].local_coordinates(np.array([x, y]))[0]
    world.cars = [Car(world.road_map, [lane], s, 0.0, 50)]


def test_a_vehicle_hazard_is_within_9_5_m_in_a_45_deg_cone(monkeypatch):
    """lbc_hazard_vehicle: centre distance <= 9.5 m, |bearing| < 45 deg, heading within 150 deg."""
    world = world_of(monkeypatch)
    place(world, -60.0)
    _car(world, -51.0, LANE_Y)
    assert hazards.vehicle_distance(world) == pytest.approx(9.0)
    _car(world, -50.4, LANE_Y)
    assert hazards.vehicle_distance(world) is None  # 9.6 m
    _car(world, -53.0, 1.75, heading=np.pi)
    assert hazards.vehicle_distance(world) is None  # oncoming, 7.8 m away, 27 deg off ahead
    world.cars = []
    assert metrics.desired_speed(9.0, None, None) == pytest.approx(6.0 * 1.0 / 5.0)


def test_a_red_light_hazard_is_measured_from_the_centre(monkeypatch):
    """get_light_state(offset=-0.8 x extent, dist_threshold=18): the stop line within 18 m of the
    point 2 m behind the centre; the distance from the centre to the lane's point of the line."""
    world = world_of(monkeypatch)
    script_light(world, lambda: RED)
    place(world, -25.0)
    assert hazards.light_distance(world) == pytest.approx(14.0)
    place(world, -30.0)
    assert hazards.light_distance(world) is None  # 21 m from the point behind the centre
    script_light(world, lambda: GREEN)
    place(world, -25.0)
    assert hazards.light_distance(world) is None
