"""Agents that are not in the package, by import path: `module:Class` (importable, e.g.
`examples.red_brake:RedBrake`) or `path/to/file.py:Class` (docs/agents.md has the protocol;
benchmark/evaluate/agent_import.py finds the class).

A user's class is built per route as `Class(sensors, policy_hz, **kwargs)` and driven as
`agent(obs, env) -> action` once per tick; `Slots` keeps one per slot so that the closed loop
drives it as it drives the package's own agents, several routes at once. Each action is checked:
an array of two finite numbers, `[acceleration, steering]`, each in [-1, 1]."""

from __future__ import annotations

from typing import Any

import numpy as np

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


class Slots:
    """A user's single-route agent, one per slot, in the closed loop's batched protocol."""

    def __init__(self, spec: str, sensors: SensorConfig, policy_hz: int, kwargs: dict | None = None,
                 slots: int = 1) -> None:
        self.spec, self.cls = spec, load_class(spec)
        self.args = (sensors, policy_hz)
        self.kwargs = dict(kwargs or {})
        try:
            probe = self.cls(*self.args, **self.kwargs)
        except TypeError as err:
            raise AgentError(f"agent {spec}: {self.cls.__name__}(sensors, policy_hz, **kwargs) failed: {err}") from None
        self.sensors = getattr(probe, "sensors", sensors)
        if self.sensors is not None and not isinstance(self.sensors, SensorConfig):
            raise AgentError(f"agent {spec}: its sensors is a {type(self.sensors).__name__}, expected a SensorConfig "
                             "(benchmark.sensors.suite) or None")
        self.privileged = bool(getattr(probe, "privileged", False))
        self.agents = [probe] + [None] * (slots - 1)

    def reset(self, slot: int = 0) -> None:
        self.agents[slot] = self.cls(*self.args, **self.kwargs)

    def __call__(self, obs: dict, env) -> np.ndarray:
        return self.act([obs], [env])[0]

    def act(self, observations: list[dict | None], envs: list) -> list[np.ndarray | None]:
        """One tick of every slot; a non-privileged agent gets its sensors only: no env, and none
        of the observation's privileged state."""
        return [None if obs is None else check_action(agent(*self._inputs(obs, env)), self.spec)
                for obs, env, agent in zip(observations, envs, self.agents)]

    def _inputs(self, obs: dict, env) -> tuple[dict, Any]:
        if self.privileged:
            return obs, env
        return {k: v for k, v in obs.items() if k in SENSED}, None

    def summary(self, slot: int = 0) -> dict:
        own = getattr(self.agents[slot], "summary", None)
        return dict(own()) if callable(own) else {}
