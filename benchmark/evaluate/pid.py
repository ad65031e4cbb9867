"""Waypoints to actions: a lateral PID on the angle to an aim point on the waypoints and a
longitudinal PID on the speed the waypoints' spacing asks for, as LBC, TransFuser and LAV
follow their predicted waypoints (their controllers run at 20 Hz in CARLA; these gains are
tuned for our 5 Hz agent and the kinematic bicycle of `benchmark.sim.vehicle`).
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import numpy as np

from benchmark.sim.vehicle import MAX_ACCELERATION, MAX_STEERING, RESISTANCE


@dataclass(frozen=True)
class PidConfig:
    # lateral: wheel angle (rad) per rad of angle to the aim point
    turn_kp: float = 1.1
    turn_ki: float = 0.05
    turn_kd: float = 0.05
    lookahead: float = 4.0  # m along the waypoints to the aim point
    # longitudinal: m/s^2 per m/s of speed error
    speed_kp: float = 1.5
    speed_ki: float = 0.5
    speed_kd: float = 0.1
    window: int = 10  # ticks the integral term remembers (2 s at 5 Hz)
    max_throttle: float = 0.75  # of the acceleration range, as TransFuser's
    stop_speed: float = 0.4  # m/s: a desired speed below this brakes to a stop
    brake_ratio: float = 1.15  # brake when driving this much faster than desired
    brake: float = 0.5  # acceleration action of a brake
    # waypoint intervals (from the ego on) the desired speed averages: the first two for TransFuser
    # and LAV (TransFuser's released agent reads the second alone), None for all (LBC's released agent)
    speed_intervals: int | None = 2


class Pid:
    """A PID with an integral over a sliding window (TransFuser's), so it cannot wind up for ever."""

    def __init__(self, kp: float, ki: float, kd: float, window: int, dt: float) -> None:
        self.kp, self.ki, self.kd, self.dt = kp, ki, kd, dt
        self.errors: deque[float] = deque(maxlen=window)

    def __call__(self, error: float) -> float:
        self.errors.append(error)
        integral = sum(self.errors) * self.dt
        derivative = (self.errors[-1] - self.errors[-2]) / self.dt if len(self.errors) > 1 else 0.0
        return self.kp * error + self.ki * integral + self.kd * derivative


def point_along(waypoints: np.ndarray, distance: float) -> np.ndarray:
    """The point `distance` metres along the polyline origin -> waypoints (K, 2), extended past the last one."""
    path = np.vstack([np.zeros((1, 2)), waypoints])
    seg = np.linalg.norm(np.diff(path, axis=0), axis=1)
    arc = np.concatenate([[0.0], np.cumsum(seg)])
    k = int(np.clip(np.searchsorted(arc, distance) - 1, 0, len(seg) - 1))
    if seg[k] < 1e-6:
        return path[-1]
    return path[k] + (path[k + 1] - path[k]) * (distance - arc[k]) / seg[k]


class WaypointController:
    """Waypoints (K, 2) in the ego frame (x forward, y left, `interval` seconds apart) and the
    speed -> the env's action [acceleration, steering]. Stateful (integral terms): one per route."""

    def __init__(self, cfg: PidConfig, interval: float, dt: float) -> None:
        self.cfg, self.interval = cfg, interval
        self.turn = Pid(cfg.turn_kp, cfg.turn_ki, cfg.turn_kd, cfg.window, dt)
        self.speed = Pid(cfg.speed_kp, cfg.speed_ki, cfg.speed_kd, cfg.window, dt)

    def desired_speed(self, waypoints: np.ndarray) -> float:
        """The mean speed over the first `speed_intervals` waypoint intervals (all when None)."""
        path = np.vstack([np.zeros((1, 2)), waypoints[:self.cfg.speed_intervals]])
        return float(np.linalg.norm(np.diff(path, axis=0), axis=1).mean() / self.interval)

    def __call__(self, waypoints: np.ndarray, speed: float) -> np.ndarray:
        cfg = self.cfg
        waypoints = np.asarray(waypoints, dtype=np.float64)
        desired = self.desired_speed(waypoints)
        aim = point_along(waypoints, cfg.lookahead)
        # Waypoints bunched at the ego (a stop) give no direction: keep the wheels straight.
        angle = float(np.arctan2(aim[1], aim[0])) if aim[0] > 0.5 else 0.0
        wheel = float(np.clip(self.turn(angle), -MAX_STEERING, MAX_STEERING))
        if desired < cfg.stop_speed or speed > cfg.brake_ratio * desired:
            self.speed(0.0)
            acceleration = -cfg.brake
        else:
            # The rolling resistance at the desired speed is fed forward (CARLA agents learn a
            # throttle map instead); the PID only corrects the error.
            command = self.speed(desired - speed) + RESISTANCE * desired
            acceleration = float(np.clip(command / MAX_ACCELERATION, 0.0, cfg.max_throttle))
        return np.array([acceleration, -wheel / MAX_STEERING], dtype=np.float32)  # steering + = right
