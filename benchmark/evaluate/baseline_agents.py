"""Driving a trained baseline (benchmark/models/baselines): each tick its network reads only the
inputs it deploys with (`model.inputs`: no privileged label reaches a student), and either
acts directly (CILRS, Roach) or predicts waypoints that the PID controller follows (LBC,
TransFuser, LAV; LAV's planner may also call for a brake)."""

from __future__ import annotations

import time
from dataclasses import replace

import numpy as np
import torch

from benchmark.evaluate.pid import PidConfig, WaypointController
from benchmark.sensors.suite import SensorConfig


def frame_of(obs: dict, keys: tuple[str, ...]) -> dict[str, torch.Tensor]:
    """The env's observation -> a batch of one in the layout of the training windows."""
    frame = {k: torch.tensor(np.asarray(obs[k]))[None] for k in keys}
    if "image" in frame:
        frame["image"] = frame["image"].permute(0, 3, 1, 2)  # (1, H, W, 3) -> (1, 3, H, W)
    return frame


class BaselineAgent:
    def __init__(self, model: torch.nn.Module, sensors: SensorConfig, policy_hz: int,
                 pid: PidConfig = PidConfig()) -> None:
        self.model = model
        # Only the sensors the network reads are rendered (labels and lidar cost time every tick).
        self.sensors = replace(sensors, bev=None, lidar=sensors.lidar if "lidar" in model.inputs else None)
        self.pid = pid
        self.seconds: list[float] = []
        waypoints = getattr(model.cfg, "waypoints", None)
        self.controller = WaypointController(pid, waypoints.interval, 1.0 / policy_hz) if waypoints else None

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
        return action

    def summary(self) -> dict:
        """Inference frequency (Hz, network time only)."""
        return {"inference_hz": 1.0 / float(np.mean(self.seconds)) if self.seconds else 0.0}
