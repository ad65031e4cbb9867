"""`Agent`, the one interface of everything that drives: the privileged agents, MILE, the baselines
and a user's own class. The closed loop, the skills suite and on-policy collection call it alone, so
that a route is driven, batched and scored the same whoever is at the wheel;
`benchmark.evaluate.factory.agent_factory` builds any of them from the name `benchmark.drive --agent`
takes."""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # the class itself needs the standard library only: a spec naming a user's agent
    import numpy as np  # checks it against Agent without NumPy (benchmark/evaluate/agent_import.py)

    from benchmark.sensors.suite import SensorConfig


class Agent(ABC):
    """Drives `slots` routes at once, one `act` per 5 Hz tick for all of them; `reset(slot)` tells
    it a new route starts in a slot. What it declares:

      sensors     what the env renders for it (benchmark/sensors/suite.py), set by its constructor;
                  None: no sensor, the privileged state only
      privileged  it reads the world: it gets each route's env and the observation's privileged
                  state (a user's agent without it gets its sensors only and env None)
    """

    sensors: SensorConfig | None
    privileged: bool = False

    @abstractmethod
    def reset(self, slot: int = 0) -> None:
        """A new route starts in `slot`: forget what the one before left there."""

    @abstractmethod
    def act(self, observations: list[dict | None], envs: list) -> list[np.ndarray | None]:
        """One tick of every slot: an observation and an env per slot (None: an idle slot) -> an
        action per slot, [acceleration, steering] in [-1, 1] (None for an idle slot)."""

    def summary(self, slot: int = 0) -> dict:
        """Numbers added to the record of the route that has just ended in `slot`."""
        return {}

    def video_overlay(self, slot: int = 0) -> tuple[np.ndarray | None, bool]:
        """What a drive's video shows of the agent in `slot` (benchmark/evaluate/video.py): the BEV it
        last decoded, (S, S) classes or None, and whether it imagined its last tick."""
        return None, False

    def __call__(self, obs: dict, env) -> np.ndarray:
        """One route, in slot 0."""
        return self.act([obs], [env])[0]
