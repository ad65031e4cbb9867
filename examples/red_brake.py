"""A rule-based agent that reads only its sensors: it follows the route map's centreline by pure
pursuit at a cruise speed and brakes while red lamp pixels fill a window of the camera ahead.
An example of an `Agent` of your own (docs/agents.md):

    python -m benchmark.drive --agent examples/red_brake.py:RedBrake --town Town05 --routes 0,1
    python -m benchmark.drive --agent examples.red_brake:RedBrake --agent-kwargs '{"cruise": 4.0}' ...
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from benchmark.evaluate.agent import Agent
from benchmark.sensors.frames import grid_centres

WHEELBASE = 2.5  # m
MAX_STEER = np.pi / 3  # front-wheel angle at steering action 1


class RedBrake(Agent):
    privileged = False  # gets no env: its observations only

    def __init__(self, sensors, policy_hz: int, cruise: float = 5.0, lookahead: float = 8.0,
                 red_share: float = 0.001) -> None:
        self.sensors = replace(sensors, bev=None, lidar=None)  # camera, route map and speed are enough
        route = sensors.route
        self.cells = grid_centres(route.size, route.resolution, route.behind)  # (R, R, 2) ego metres, x ahead, y left
        self.cruise, self.lookahead, self.red_share = cruise, lookahead, red_share

    def reset(self, slot: int = 0) -> None:
        """Nothing to forget: each tick's action reads that tick's observation alone."""

    def act(self, observations: list[dict | None], envs: list) -> list[np.ndarray | None]:
        return [None if obs is None else self.drive(obs) for obs in observations]

    def drive(self, obs: dict) -> np.ndarray:
        """One route's tick: steer onto the route ahead, hold the cruise speed, brake for red."""
        points = self.cells[obs["route_map"] > 127]
        ahead = points[points[:, 0] > 1.0]
        steer = 0.0
        if len(ahead):
            x, y = ahead[np.argmin(np.abs(np.hypot(ahead[:, 0], ahead[:, 1]) - self.lookahead))]
            angle = np.arctan2(2 * WHEELBASE * y, x * x + y * y)  # pure pursuit; + turns left
            steer = float(np.clip(-angle / MAX_STEER, -1, 1))  # the action's + steers right
        speed = float(obs["speed"][0])
        acceleration = float(np.clip(0.5 * (self.cruise - speed), -1, 1))
        if self.red_ahead(obs["image"]):
            acceleration = -1.0
        return np.array([acceleration, steer], dtype=np.float32)

    def red_ahead(self, image: np.ndarray) -> bool:
        """Lit red lamps in the upper middle of the image: bright red, little green and blue."""
        h, w, _ = image.shape
        window = image[: h // 2, w // 4: 3 * w // 4].astype(np.int16)
        red = (window[..., 0] > 150) & (window[..., 1] < 100) & (window[..., 2] < 100)
        return int(red.sum()) >= max(2, self.red_share * red.size)
