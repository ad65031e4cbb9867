"""Driving a trained baseline (benchmark/models/baselines): each tick its network reads only the
inputs it deploys with (`model.inputs`: no privileged label reaches a student), and either
acts directly (CILRS, Roach) or predicts waypoints that the PID controller follows (LBC,
TransFuser, LAV; LAV's planner may also call for a brake). TransFuser keeps its released agent's
stuck detector (`Creep`)."""

from __future__ import annotations

import time
from dataclasses import dataclass, replace

import numpy as np
import torch

from benchmark.evaluate.pid import PidConfig, WaypointController
from benchmark.sensors.frames import grid_centres
from benchmark.sensors.lidar import LidarConfig
from benchmark.sensors.suite import SensorConfig


def frame_of(obs: dict, keys: tuple[str, ...]) -> dict[str, torch.Tensor]:
    """The env's observation -> a batch of one in the layout of the training windows."""
    frame = {k: torch.tensor(np.asarray(obs[k]))[None] for k in keys}
    if "image" in frame:
        frame["image"] = frame["image"].permute(0, 3, 1, 2)  # (1, H, W, 3) -> (1, 3, H, W)
    return frame


@dataclass(frozen=True)
class CreepConfig:
    """TransFuser's released agent: after standing still for `stuck_seconds` (longer than any
    red phase) it creeps forward with `throttle` for `seconds`, unless lidar points above the
    ground lie in the box ahead of its bumper (x forward, y left, metres from the car's centre)."""
    stuck_seconds: float = 55.0
    seconds: float = 1.5
    throttle: float = 0.4  # acceleration action
    box: tuple[float, float, float] = (2.0, 7.0, 1.3)  # x from, x to, |y| up to
    still_speed: float = 0.1  # m/s


class Creep:
    def __init__(self, cfg: CreepConfig, lidar: LidarConfig, policy_hz: int) -> None:
        self.cfg = cfg
        self.stuck_ticks, self.creep_ticks = round(cfg.stuck_seconds * policy_hz), round(cfg.seconds * policy_hz)
        x = grid_centres(lidar.size, lidar.resolution, lidar.behind)  # (size, size, 2)
        x0, x1, half = cfg.box
        self.box = (x[..., 0] >= x0) & (x[..., 0] <= x1) & (np.abs(x[..., 1]) <= half)
        self.still, self.left = 0, 0

    def __call__(self, acceleration: float, speed: float, lidar: np.ndarray) -> float:
        """The acceleration action, raised to the creep's throttle while creeping onto a free road."""
        self.still = self.still + 1 if speed < self.cfg.still_speed else 0
        if self.still > self.stuck_ticks:
            self.still, self.left = 0, self.creep_ticks
        if self.left > 0:
            self.left -= 1
            if not np.asarray(lidar)[1][self.box].any():  # channel 1: points above the ground
                return max(acceleration, self.cfg.throttle)
        return acceleration


class BaselineAgent:
    def __init__(self, model: torch.nn.Module, sensors: SensorConfig, policy_hz: int,
                 pid: PidConfig = PidConfig()) -> None:
        self.model = model
        # Only the sensors the network reads are rendered (labels and lidar cost time every tick).
        self.sensors = replace(sensors, bev=None, lidar=sensors.lidar if "lidar" in model.inputs else None)
        if hasattr(model, "speed_intervals"):  # its published agent reads the desired speed its own way
            pid = replace(pid, speed_intervals=model.speed_intervals)
        self.pid = pid
        self.seconds: list[float] = []
        waypoints = getattr(model.cfg, "waypoints", None)
        self.controller = WaypointController(pid, waypoints.interval, 1.0 / policy_hz) if waypoints else None
        self.creep = Creep(CreepConfig(), sensors.lidar, policy_hz) if getattr(model, "creeps", False) else None

    @torch.no_grad()
    def __call__(self, obs: dict, env) -> np.ndarray:
        start = time.perf_counter()
        out = self.model.act(**frame_of(obs, self.model.inputs))
        self.seconds.append(time.perf_counter() - start)
        if "action" in out:
            return out["action"][0].float().clamp(-1, 1).numpy()
        action = self.controller(out["waypoints"][0].float().numpy(), float(obs["speed"][0]))
        if "brake" in out and bool(out["brake"][0]):
            action[0] = -self.pid.brake
        if self.creep is not None:
            action[0] = self.creep(float(action[0]), float(obs["speed"][0]), obs["lidar"])
        return action

    def summary(self) -> dict:
        """Inference frequency (Hz, network time only)."""
        return {"inference_hz": 1.0 / float(np.mean(self.seconds)) if self.seconds else 0.0}
