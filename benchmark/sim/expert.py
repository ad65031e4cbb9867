"""Privileged agents that drive the ego through the env's action interface.

`Expert` is the data source of every model and the "Expert" row of every table: the background
drivers' rules (lights, stop signs, right of way, pedestrians, car following) applied on the
ego's route, plus the lane changes the route needs, at Roach's target speed. It computes one
command per policy step, so its recorded actions replay exactly.
`LaneKeeper` is a diagnostic: it follows the route at constant speed and ignores everything.
"""

from __future__ import annotations

import numpy as np

from benchmark.metrics import V_MAX
from benchmark.sim import lane_change
from benchmark.sim.driver import Driver, DriverParams
from benchmark.sim.privileged import PRIVILEGED
from benchmark.sim.vehicle import MAX_ACCELERATION, MAX_STEERING

EXPERT_PARAMS = DriverParams(max_speed=V_MAX)  # the background drivers' rules at Roach's target speed


def to_action(acceleration: float, wheel_angle: float) -> np.ndarray:
    """Physical command -> env action [acceleration, steering] in [-1, 1] (steering + = right, as CARLA)."""
    return np.clip(np.array([acceleration / MAX_ACCELERATION, -wheel_angle / MAX_STEERING], dtype=np.float32), -1, 1)


def from_action(action: np.ndarray) -> tuple[float, float]:
    a = np.clip(np.asarray(action, dtype=np.float64), -1, 1)
    return float(a[0] * MAX_ACCELERATION), float(-a[1] * MAX_STEERING)


class Expert:
    def __init__(self, params: DriverParams | None = None) -> None:
        self.driver = Driver(params or EXPERT_PARAMS)

    def __call__(self, world) -> np.ndarray:
        ego = world.ego
        pending = ego.k + 1 < len(ego.path) and ego.is_lane_change(ego.k + 1)
        if pending and lane_change.is_safe(self.driver, world, ego, ego.path[ego.k + 1]):
            ego.k += 1
            ego.on_state_update()
        acceleration, wheel = self.driver.control(ego, world)
        if ego.k + 1 < len(ego.path) and ego.is_lane_change(ego.k + 1):
            to_end = world.road_map.lanes[ego.path[ego.k]].length - ego.s - ego.LENGTH / 2
            acceleration = min(acceleration, self.driver.idm(ego.speed, V_MAX, max(to_end - 6.0, 0.05), 0.0, 0.5))
        return to_action(ego.command_for(acceleration), wheel)


class LaneKeeper:
    """Follows the route centreline at a constant 6 m/s; ignores lights, traffic and pedestrians."""

    def __init__(self, speed: float = V_MAX) -> None:
        self.speed = speed
        self.driver = Driver()

    def __call__(self, world) -> np.ndarray:
        ego = world.ego
        if ego.k + 1 < len(ego.path) and ego.is_lane_change(ego.k + 1):
            ego.k += 1
            ego.on_state_update()
        pts, dist, _ = self.driver.path_samples(ego)
        acceleration = 1.0 * (self.speed - ego.speed)
        return to_action(ego.command_for(acceleration), self.driver.steering(ego, pts, dist))


AGENTS = dict(zip(PRIVILEGED, (Expert, LaneKeeper), strict=True))  # their names: benchmark/sim/privileged.py
