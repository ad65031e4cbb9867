"""What the camera reads of a world (`CameraWorld`; `benchmark.sim.world.World` is one) and the
ego's pose in the form each frame's transforms take it (`EgoPose`)."""

from __future__ import annotations

from typing import TYPE_CHECKING, NamedTuple, Protocol

import numpy as np

if TYPE_CHECKING:
    from benchmark.sim.pedestrians import Crowd
    from benchmark.sim.signals import Signals
    from benchmark.sim.vehicle import Car
    from benchmark.sim.weather import Weather
    from benchmark.sim.world import StaticObstacle


class CameraWorld(Protocol):
    """The attributes `CameraRenderer.render` reads; tests build small stand-ins with these."""

    ego: Car  # position (2,), heading
    cars: list[Car]  # position, heading, LENGTH, WIDTH, color (0-255), id; the ego is not among them
    crowd: Crowd  # its people: position, id
    obstacles: list[StaticObstacle]  # kind ("barrier" or "parked_car"), position, heading, length, width
    signals: Signals | None  # state(junction, arm); None: a world without signal states, every lamp dark
    weather: Weather
    seed: int  # with ticks, seeds the frame's rain streaks and sensor noise
    ticks: int  # physics steps so far
    time: float  # s; the clouds drift with it


class EgoPose(NamedTuple):
    """The ego's position (m), heading (rad) and the heading's cosine and sine."""

    x: float
    y: float
    heading: float
    cos: float
    sin: float

    @classmethod
    def of(cls, ego) -> "EgoPose":
        x, y = (float(v) for v in ego.position)
        heading = float(ego.heading)
        return cls(x, y, heading, np.cos(heading), np.sin(heading))
