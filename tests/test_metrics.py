"""Driving metrics on hand-made logs whose scores are known in advance."""

from __future__ import annotations

import json
import math

import pytest

from benchmark.metrics import (
    INFRACTION_TYPES,
    PENALTY,
    PER_KM_FLOOR,
    V_MAX,
    Infraction,
    RouteMetrics,
    TerminationMonitor,
    aggregate,
    collision_sides,
    desired_speed,
    driving_score,
    infraction_penalty,
    recompute,
    step_reward,
)


def _route(length: float, km: float, infractions: list[str], progress: float | None = None) -> dict:
    """A route driven straight in 100 ticks, with the given infractions logged."""
    metrics = RouteMetrics(length)
    step = km * 1000.0 / 100
    for i in range(100):
        done = progress if progress is not None else length
        metrics.tick(0.1 * i, (step * i, 0.0), step, done * (i + 1) / 100, False, 0.5)
    for i, kind in enumerate(infractions):
        metrics.add(Infraction(kind, float(i), (float(i), 0.0), actor=i))
    return metrics.result("route_completed" if progress is None else "timeout")


# --- penalty and score -------------------------------------------------------


def test_coefficients_are_leaderboard_1_0() -> None:
    assert PENALTY == {
        "collision_pedestrian": 0.50,
        "collision_vehicle": 0.60,
        "collision_static": 0.65,
        "red_light": 0.70,
        "stop_sign": 0.80,
    }
    assert INFRACTION_TYPES[-3:] == ("outside_lane", "route_deviation", "agent_blocked")


@pytest.mark.parametrize("kind", sorted(PENALTY))
def test_single_infraction_gives_its_coefficient(kind: str) -> None:
    assert infraction_penalty([Infraction(kind, 1.0, (0.0, 0.0))], 0.0) == pytest.approx(PENALTY[kind])


@pytest.mark.parametrize("kind", ["outside_lane", "route_deviation", "agent_blocked"])
def test_events_without_coefficient_leave_ip_alone(kind: str) -> None:
    assert infraction_penalty([Infraction(kind, 1.0, (0.0, 0.0))], 0.0) == 1.0


def test_unknown_infraction_type_is_rejected() -> None:
    with pytest.raises(ValueError, match="unknown infraction type"):
        Infraction("speeding", 0.0, (0.0, 0.0))


def test_driving_score_product_on_hand_log() -> None:
    log = [
        Infraction("collision_vehicle", 3.0, (1.0, 2.0), 7),
        Infraction("collision_vehicle", 20.0, (50.0, 2.0), 8),
        Infraction("red_light", 30.0, (80.0, 0.0)),
    ]
    ip = infraction_penalty(log, 0.0)
    assert ip == pytest.approx(0.6 * 0.6 * 0.7)
    assert driving_score(0.8, ip) == pytest.approx(0.8 * 0.6 * 0.6 * 0.7)


def test_outside_lane_factor_is_not_clipped() -> None:
    red = [Infraction("red_light", 0.0, (0.0, 0.0))]
    assert infraction_penalty(red, 0.25) == pytest.approx(0.7 * 0.75)
    assert infraction_penalty([], 1.7) == pytest.approx(-0.7)  # carla_gym's score_penalty
    assert driving_score(1.0, -0.7) == 0.0  # its score_composed: max(RC x IP, 0)


def test_penalty_reads_json_log() -> None:
    log = [Infraction("collision_pedestrian", 1.234, (1.005, -2.349), 3).to_dict()]
    log = json.loads(json.dumps(log))
    assert log[0] == {"type": "collision_pedestrian", "time": 1.23, "position": [1.0, -2.35], "actor": 3,
                      "speed": None, "bearing": None}
    assert infraction_penalty(log, 0.1) == pytest.approx(0.5 * 0.9)


# --- RouteMetrics, aggregate, recompute --------------------------------------


def test_route_result_on_hand_log() -> None:
    metrics = RouteMetrics(200.0)
    # 10 ticks of 10 m driven and 16 m of route made; ticks 2 and 3 are outside the lane: 32 m of
    # the 160 m completed (20 %; the old rule, metres driven over the route length, gave 10 %).
    for i in range(10):
        metrics.tick(float(i), (10.0 * i, 0.0), 10.0, 16.0 * (i + 1), i in (2, 3), 0.3)
    metrics.tick(10.0, (100.0, 0.0), 0.0, 50.0, False, 0.9)  # progress never goes back
    metrics.add(Infraction("collision_vehicle", 2.0, (20.0, 0.0), 5))
    metrics.add(Infraction("collision_vehicle", 6.0, (60.0, 0.0), 6))
    metrics.add(Infraction("red_light", 8.0, (80.0, 0.0)))
    result = metrics.result("timeout")
    assert result["route_completion"] == pytest.approx(80.0)
    assert result["outside_lane_fraction"] == pytest.approx(0.2)
    assert result["infraction_penalty"] == pytest.approx(100 * 0.6 * 0.6 * 0.7 * 0.8)
    assert result["driving_score"] == pytest.approx(100 * 0.8 * 0.6 * 0.6 * 0.7 * 0.8)
    assert result["km"] == pytest.approx(0.1)
    assert result["ticks"] == 11
    assert result["reward"] == pytest.approx(3.9)
    assert result["norm_reward"] == pytest.approx(3.9 / 11)
    assert result["termination"] == "timeout"
    assert set(PENALTY) <= set(result["infractions"])
    assert result["infractions"]["collision_vehicle"] == 2
    assert result["infractions"]["collision_pedestrian"] == 0
    # per completed route km (0.16 km), not per km driven (0.1 km)
    assert result["infractions_per_km"]["collision_vehicle"] == pytest.approx(2 / 0.16)
    assert result["infractions_per_km"]["red_light"] == pytest.approx(1 / 0.16)
    assert len(result["log"]) == 3


def test_route_completed_is_exactly_100() -> None:
    metrics = RouteMetrics(100.0)
    metrics.tick(0.0, (0.0, 0.0), 99.0, 99.0, False, 1.0)
    assert metrics.result("route_completed")["route_completion"] == 100.0
    assert metrics.result("timeout")["route_completion"] == pytest.approx(99.0)


def test_empty_route_has_zero_rates() -> None:
    result = RouteMetrics(100.0).result("timeout")
    assert result["norm_reward"] == 0.0
    assert result["km"] == 0.0
    assert all(rate == 0.0 for rate in result["infractions_per_km"].values())
    assert result["driving_score"] == 0.0


def test_per_km_is_mean_of_route_rates() -> None:
    short = _route(500.0, 0.6, ["collision_vehicle"])  # 1 per 0.5 completed km: 2
    long = _route(4000.0, 4.5, ["collision_vehicle", "collision_vehicle"])  # 2 per 4 km: 0.5
    summary = aggregate([short, long])
    assert short["infractions_per_km"]["collision_vehicle"] == pytest.approx(2.0)
    assert long["infractions_per_km"]["collision_vehicle"] == pytest.approx(0.5)
    assert summary["infractions_per_km"]["collision_vehicle"] == pytest.approx(1.25)
    total_over_total = summary["infractions"]["collision_vehicle"] / summary["km"]
    assert total_over_total == pytest.approx(3 / 5.1)
    assert not math.isclose(summary["infractions_per_km"]["collision_vehicle"], total_over_total)
    assert "mean over routes" in summary["per_km_convention"]


def test_per_km_divides_by_completed_route_km() -> None:
    """A 1 km route completed at 40 % (0.45 km driven, weaving) with 3 infractions: 3 / 0.4 km."""
    route = _route(1000.0, 0.45, ["collision_vehicle", "red_light", "collision_vehicle"], progress=400.0)
    assert route["route_completion"] == pytest.approx(40.0)
    assert route["infractions_per_km"]["collision_vehicle"] == pytest.approx(2 / 0.4)
    assert route["infractions_per_km"]["red_light"] == pytest.approx(1 / 0.4)
    assert not math.isclose(route["infractions_per_km"]["red_light"], 1 / route["km"])  # the old rule: per km driven


def test_per_km_floor_on_a_route_barely_started() -> None:
    route = _route(1000.0, 0.002, ["collision_vehicle"], progress=0.0)
    assert route["route_completion"] == 0.0
    assert route["infractions_per_km"]["collision_vehicle"] == pytest.approx(1 / PER_KM_FLOOR)


def test_outside_lane_counts_route_progress_not_metres() -> None:
    """An incomplete route (60 m of 300 m): 50 m in lane, then a drift out of it, 40 m driven while
    making 10 m of route, and blocked there. 10 / 60 of the completed route is outside (the old
    rule: 40 m driven / 300 m of route)."""
    metrics = RouteMetrics(300.0)
    progress = 0.0
    for i in range(10):  # in lane: 5 m of route a tick
        progress += 5.0
        metrics.tick(float(i), (progress, 0.0), 5.0, progress, False, 0.0)
    for i in range(8):  # drifting, weaving: 5 m driven, 1.25 m of route a tick
        progress += 1.25
        metrics.tick(10.0 + i, (progress, 3.0), 5.0, progress, True, 0.0)
    result = metrics.result("agent_blocked")
    assert result["route_completion"] == pytest.approx(20.0)
    assert result["outside_lane_fraction"] == pytest.approx(10.0 / 60.0)
    assert not math.isclose(result["outside_lane_fraction"], 40.0 / 300.0)
    assert result["infraction_penalty"] == pytest.approx(100 * (1 - 10.0 / 60.0))


def test_aggregate_means_and_sums() -> None:
    clean = _route(100.0, 1.0, [])
    crashed = _route(100.0, 2.0, ["collision_pedestrian"], progress=50.0)
    summary = aggregate([clean, crashed])
    assert summary["routes"] == 2
    assert summary["route_completion"] == pytest.approx(75.0)
    assert summary["infraction_penalty"] == pytest.approx(75.0)
    assert summary["driving_score"] == pytest.approx((100.0 + 25.0) / 2)
    assert summary["km"] == pytest.approx(3.0)
    assert summary["infractions"]["collision_pedestrian"] == 1
    assert summary["reward"] == pytest.approx(50.0)
    assert summary["norm_reward"] == pytest.approx(0.5)


def test_aggregate_empty_raises() -> None:
    with pytest.raises(ValueError, match="at least one route"):
        aggregate([])


def test_recompute_matches_result_from_json() -> None:
    metrics = RouteMetrics(300.0)
    for i in range(30):
        metrics.tick(0.5 * i, (7.0 * i, 0.0), 7.0, 7.0 * (i + 1), 10 <= i < 13, -0.2)
    metrics.add(Infraction("collision_static", 4.0, (28.0, 1.0)))
    metrics.add(Infraction("stop_sign", 9.0, (63.0, 0.0)))
    metrics.add(Infraction("outside_lane", 5.0, (70.0, 3.0)))
    result = json.loads(json.dumps(metrics.result("agent_blocked")))
    rebuilt = recompute(result)
    assert rebuilt["infraction_penalty"] == pytest.approx(result["infraction_penalty"])
    assert rebuilt["driving_score"] == pytest.approx(result["driving_score"])
    assert rebuilt["driving_score"] == pytest.approx(100 * 0.7 * 0.65 * 0.8 * (1 - 21.0 / 210.0))


# --- Roach reward -------------------------------------------------------------


def test_desired_speed_without_hazard_is_v_max() -> None:
    assert desired_speed(None, None, None) == V_MAX == 6.0


def test_desired_speed_vehicle() -> None:
    """The 9.5 m range is the hazard finder's (benchmark.sim.hazards); the ramp is the formula's."""
    assert desired_speed(9.0, None, None) == pytest.approx(6.0 * 1.0 / 5.0)
    assert desired_speed(9.5, None, None) == pytest.approx(6.0 * 1.5 / 5.0)
    assert desired_speed(13.0, None, None) == V_MAX
    assert desired_speed(7.0, None, None) == 0.0


def test_desired_speed_pedestrian_and_light() -> None:
    assert desired_speed(None, 8.0, None) == pytest.approx(6.0 * 2.0 / 5.0)
    assert desired_speed(None, 20.0, None) == V_MAX
    assert desired_speed(None, None, 6.0) == pytest.approx(6.0 * 1.0 / 5.0)
    assert desired_speed(None, None, 4.0) == 0.0


def test_desired_speed_takes_the_nearest_hazard() -> None:
    assert desired_speed(9.0, 9.0, 9.0) == pytest.approx(6.0 * 1.0 / 5.0)  # vehicle: 1 m past margin
    assert desired_speed(9.0, 6.5, 9.0) == pytest.approx(6.0 * 0.5 / 5.0)  # pedestrian: 0.5 m


def test_step_reward_terms() -> None:
    terms = step_reward(speed=4.0, desired=6.0, lateral_offset=-1.0, heading_error=0.2, steer=0.3, previous_steer=0.1)
    assert terms["speed"] == pytest.approx(1 - 2.0 / 6.0)
    assert terms["position"] == pytest.approx(-0.5)
    assert terms["rotation"] == pytest.approx(-0.2)
    assert terms["action"] == pytest.approx(-0.1)
    assert terms["total"] == pytest.approx(1 - 2.0 / 6.0 - 0.5 - 0.2 - 0.1)


def test_step_reward_small_steer_change_and_wrap() -> None:
    terms = step_reward(6.0, 6.0, 0.0, 2 * math.pi - 0.1, 0.105, 0.1)
    assert terms["action"] == 0.0
    assert terms["rotation"] == pytest.approx(-0.1)
    assert terms["total"] == pytest.approx(0.9)


# --- termination (the rules one by one: tests/test_carla_gym_rules.py) -------------------------


def test_termination_order() -> None:
    monitor = TerminationMonitor(100.0)
    monitor.update(0.0, 0.0, 0.0, 0.0, 100.0)
    # Everything true at once: completion wins, then blocked, then deviation, then the guard.
    assert monitor.update(95.0, 0.0, 100.0, 31.0, 0.0) == "route_completed"
    assert monitor.update(96.0, 0.0, 50.0, 31.0, 50.0) == "agent_blocked"
    assert monitor.update(97.0, 5.0, 50.0, 31.0, 50.0) == "route_deviation"
    monitor = TerminationMonitor(100.0)
    assert monitor.update(monitor.guard + 1.0, 5.0, 50.0, 0.0, 50.0) == "timeout"


def test_collision_sides_split_rear_endings_from_being_hit():
    log = [Infraction("collision_vehicle", 1.0, (0.0, 0.0), 1, speed=5.0, bearing=10.0).to_dict(),
           Infraction("collision_vehicle", 9.0, (40.0, 0.0), 2, speed=0.0, bearing=-170.0).to_dict(),
           Infraction("collision_vehicle", 19.0, (80.0, 0.0), 3, speed=3.0, bearing=95.0).to_dict(),
           Infraction("red_light", 25.0, (90.0, 0.0), None, speed=4.0).to_dict()]
    sides = collision_sides([{"log": log}, {"log": log[:1]}])
    assert sides["count"] == {"ahead": 2, "side": 1, "behind": 1}
    assert sides["median_speed"] == {"ahead": 5.0, "side": 3.0, "behind": 0.0}
