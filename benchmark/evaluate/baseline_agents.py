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

from benchmark.evaluate.agent import Agent
from benchmark.evaluate.agents import stack_frames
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


class BaselineAgent(Agent):
    """A baseline driving `slots` routes at once: one forward pass per tick at batch `slots` (idle
    slots get zero inputs), a controller and a stuck detector per slot."""

    def __init__(self, model: torch.nn.Module, sensors: SensorConfig, policy_hz: int,
                 pid: PidConfig = PidConfig(), slots: int = 1) -> None:
        self.model, self.slots, self.policy_hz = model, slots, policy_hz
        # Only the sensors the network reads are rendered (labels and lidar cost time every tick).
        self.sensors = replace(sensors, bev=None, lidar=sensors.lidar if "lidar" in model.inputs else None)
        if hasattr(model, "speed_intervals"):  # its published agent reads the desired speed its own way
            pid = replace(pid, speed_intervals=model.speed_intervals)
        self.pid, self.lidar = pid, sensors.lidar
        self.waypoints = getattr(model.cfg, "waypoints", None)
        self.blank: dict | None = None  # an idle slot's inputs, zeros shaped as the first observation's
        self.controllers: list = [None] * slots
        self.creeps: list = [None] * slots
        self.seconds: list[list[float]] = [[] for _ in range(slots)]
        for k in range(slots):
            self.reset(k)

    def reset(self, slot: int = 0) -> None:
        """A new route in `slot`: fresh controller and stuck detector."""
        if self.waypoints:
            self.controllers[slot] = WaypointController(self.pid, self.waypoints.interval, 1.0 / self.policy_hz)
        if getattr(self.model, "creeps", False):
            self.creeps[slot] = Creep(CreepConfig(), self.lidar, self.policy_hz)
        self.seconds[slot] = []

    @torch.no_grad()
    def act(self, observations: list[dict | None], envs: list) -> list[np.ndarray | None]:
        """One tick of every slot; None marks an idle slot (its action is None)."""
        start = time.perf_counter()
        live = [k for k, o in enumerate(observations) if o is not None]
        frames = [frame_of(o, self.model.inputs) if o is not None else None for o in observations]
        if getattr(self.model, "acts_in_batches", True):
            if self.blank is None:
                self.blank = {key: torch.zeros_like(v) for key, v in frames[live[0]].items()}
            out = self.model.act(**stack_frames([f or self.blank for f in frames]))
            outs = {k: {key: v[k] for key, v in out.items()} for k in live}
        else:  # a network whose act() reads one frame (LAV: a variable number of detected agents)
            outs = {k: {key: v[0] for key, v in self.model.act(**frames[k]).items()} for k in live}
        seconds = (time.perf_counter() - start) / max(len(live), 1)
        actions: list[np.ndarray | None] = [None] * self.slots
        for k in live:
            self.seconds[k].append(seconds)
            actions[k] = self._action(outs[k], observations[k], k)
        return actions

    def _action(self, out: dict[str, torch.Tensor], obs: dict, slot: int) -> np.ndarray:
        if "action" in out:
            return out["action"].float().clamp(-1, 1).numpy()
        action = self.controllers[slot](out["waypoints"].float().numpy(), float(obs["speed"][0]))
        if "brake" in out and bool(out["brake"]):
            action[0] = -self.pid.brake
        if self.creeps[slot] is not None:
            action[0] = self.creeps[slot](float(action[0]), float(obs["speed"][0]), obs["lidar"])
        return action

    def summary(self, slot: int = 0) -> dict:
        """Inference frequency (Hz, network time only, a batched tick's shared among its routes)."""
        seconds = self.seconds[slot]
        return {"inference_hz": 1.0 / float(np.mean(seconds)) if seconds else 0.0}
