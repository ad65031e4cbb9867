"""Vehicles: highway-env's kinematic bicycle, following a planned lane path.

highway-env's `Vehicle.on_state_update` searches every lane of the network for the closest one
after each step; in a town that is hundreds of lanes per vehicle per step. A `Car` knows its
planned path and only projects onto the current lane, advancing along the path.
"""

from __future__ import annotations

import numpy as np
from highway_env.vehicle.kinematics import Vehicle

from benchmark.sim.road_map import LaneIndex, RoadMap

MAX_STEERING = np.pi / 3  # front wheel angle at steering action 1 (measured: the expert's commands stay within it)
MAX_ACCELERATION = 6.0  # m/s^2 at acceleration action 1
# Rolling resistance and drag (1/s): holding a speed takes throttle, as in CARLA, so the
# expert's acceleration action is informative while cruising instead of zero.
RESISTANCE = 0.3


class Car(Vehicle):
    """A vehicle that tracks its position along `path` (a list of lane indices)."""

    def __init__(self, road_map: RoadMap, path: list[LaneIndex], s: float, speed: float, ident: int,
                 color: tuple[int, int, int] = (50, 90, 200)) -> None:
        # No path while highway-env's base __init__ runs: it has no road here, and from 1.12.2 on it
        # looks the lane up whenever `lane_index` is set, so that must read None until then.
        self.map = road_map
        self.path: list[LaneIndex] = []
        self.k = 0  # index of the current lane in path
        lane = road_map.lanes[path[0]]
        super().__init__(None, lane.position(s, 0), lane.heading_at(s), speed)
        self.path = list(path)
        self.s = s
        self.lateral = 0.0
        self.id = ident
        self.color = color
        self.stopped_at: str | None = None  # junction where this car came to a stop at a stop sign
        self.committed: LaneIndex | None = None  # junction movement this car has decided to take
        self.last_lane_change = -np.inf

    @property
    def lane_index(self) -> LaneIndex | None:
        return self.path[self.k] if self.path else None

    @lane_index.setter
    def lane_index(self, value) -> None:  # highway-env's RoadObject assigns it once in __init__
        pass

    def step(self, dt: float) -> None:
        command = self.action["acceleration"]
        self.action["acceleration"] = command - RESISTANCE * self.speed
        super().step(dt)
        self.action["acceleration"] = command
        self.speed = max(self.speed, 0.0)  # brakes stop the car; there is no reverse gear

    def command_for(self, acceleration: float) -> float:
        """The pedal command (m/s^2) that gives this net acceleration at the current speed."""
        return acceleration + RESISTANCE * self.speed

    def on_state_update(self) -> None:
        lane = self.map.lanes[self.path[self.k]]
        self.s, self.lateral = lane.local_coordinates(self.position)
        while self.s > lane.length and self.k + 1 < len(self.path):
            nxt = self.k + 1
            while nxt < len(self.path) and self.is_lane_change(nxt):
                nxt += 1  # past the road's end without the planned lane change: follow the path on
            if nxt >= len(self.path):
                break
            self.k = nxt
            lane = self.map.lanes[self.path[self.k]]
            self.s, self.lateral = lane.local_coordinates(self.position)

    def is_lane_change(self, k: int) -> bool:
        """Whether path[k] is a side lane of path[k-1] (same road): a lane change, not a successor."""
        return self.path[k][:2] == self.path[k - 1][:2]

    def remaining(self) -> float:
        """Metres of path left ahead of the car."""
        return sum(self.map.lanes[i].length for i in self.path[self.k:]) - self.s

    def apply(self, acceleration: float, steering: float) -> None:
        """Set the command: pedal acceleration (m/s^2, before resistance) and front wheel angle (rad, + = left)."""
        self.action = {"acceleration": float(np.clip(acceleration, -MAX_ACCELERATION, MAX_ACCELERATION)),
                       "steering": float(np.clip(steering, -MAX_STEERING, MAX_STEERING))}

    def corners(self) -> np.ndarray:
        """(4, 2) corners of the footprint."""
        c, s = np.cos(self.heading), np.sin(self.heading)
        half = np.array([[1, 1], [1, -1], [-1, -1], [-1, 1]]) * [self.LENGTH / 2, self.WIDTH / 2]
        return self.position + half @ np.array([[c, s], [-s, c]])
