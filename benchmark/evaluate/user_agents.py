"""Agents that are not in the package, by import path: `module:Class` (importable, e.g.
`examples.red_brake:RedBrake`) or `path/to/file.py:Class`, a subclass of `Agent`
(benchmark/evaluate/agent.py; docs/agents.md); benchmark/evaluate/agent_import.py finds the class.

A user's class is built once per drive as `Class(sensors, policy_hz, **kwargs)` and driven as the
package's agents are, several routes at once; `UserAgent` hands it its sensors only, unless it is
privileged, and checks each action: an array of two finite numbers, `[acceleration, steering]`,
each in [-1, 1]."""

from __future__ import annotations

from typing import Any

import numpy as np

from benchmark.evaluate.agent import Agent
from benchmark.evaluate.agent_import import AgentError, load_class
from benchmark.sensors.suite import SensorConfig

SENSED = ("image", "route_map", "speed", "bev", "lidar", "route")  # what a car's own sensors and its
# navigation give; the env's "vehicles" and "light" are privileged state, for privileged agents only


def check_action(action: Any, spec: str) -> np.ndarray:
    """The action as a float32 array (2,), or AgentError naming what is wrong with it."""
    try:
        a = np.asarray(action, dtype=np.float32)
    except (TypeError, ValueError):
        raise AgentError(f"agent {spec}: returned {action!r}, not an [acceleration, steering] array") from None
    if a.shape != (2,):
        raise AgentError(f"agent {spec}: returned an action of shape {a.shape}, expected (2,): [acceleration, steering]")
    if not np.isfinite(a).all() or (np.abs(a) > 1).any():
        raise AgentError(f"agent {spec}: returned {a.tolist()}, expected finite values in [-1, 1]")
    return a


class UserAgent(Agent):
    """A user's agent in the closed loop: one instance for all slots, given its sensors only (no env,
    none of the observation's privileged state) unless it is privileged, its actions checked."""

    def __init__(self, spec: str, sensors: SensorConfig, policy_hz: int, kwargs: dict | None = None) -> None:
        self.spec, cls = spec, load_class(spec)
        try:
            self.agent = cls(sensors, policy_hz, **dict(kwargs or {}))
        except TypeError as err:
            raise AgentError(f"agent {spec}: {cls.__name__}(sensors, policy_hz, **kwargs) failed: {err}") from None
        self.sensors = getattr(self.agent, "sensors", sensors)  # one that sets none gets all of the profile's
        if self.sensors is not None and not isinstance(self.sensors, SensorConfig):
            raise AgentError(f"agent {spec}: its sensors is a {type(self.sensors).__name__}, expected a SensorConfig "
                             "(benchmark.sensors.suite) or None")
        self.privileged = bool(self.agent.privileged)

    def reset(self, slot: int = 0) -> None:
        self.agent.reset(slot)

    def act(self, observations: list[dict | None], envs: list) -> list[np.ndarray | None]:
        if not self.privileged:
            observations = [None if obs is None else {k: v for k, v in obs.items() if k in SENSED}
                            for obs in observations]
            envs = [None] * len(envs)
        actions = self.agent.act(observations, envs)
        if not isinstance(actions, (list, tuple)) or len(actions) != len(observations):
            raise AgentError(f"agent {self.spec}: act returned {actions!r:.60}, expected a list of one action "
                             f"per slot ({len(observations)} slots, None for an idle one)")
        return [None if obs is None else check_action(action, self.spec) for obs, action in zip(observations, actions)]

    def summary(self, slot: int = 0) -> dict:
        return dict(self.agent.summary(slot))

    def video_overlay(self, slot: int = 0) -> tuple[np.ndarray | None, bool]:
        return self.agent.video_overlay(slot)
