"""All sensors in one place: their configuration, and the observation dict they give the env.

`make_urban_env` is the entry point behind `gymnasium.make("mile-bench/UrbanDriving-v0", ...)`:
the world's env, wrapped so its observations come from the configured sensors.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import gymnasium as gym
import numpy as np

from benchmark.sensors.bev import BevConfig, BevRenderer
from benchmark.sensors.camera import CameraConfig, CameraRenderer, intrinsics
from benchmark.sensors.lidar import Lidar, LidarConfig
from benchmark.sensors.route_map import RouteMapConfig, route_map
from benchmark.sim.env import UrbanDrivingEnv
from benchmark.sim.world import WorldConfig


@dataclass(frozen=True)
class SensorConfig:
    """None switches a sensor off. Privileged state (the world env's own observation) is always in."""

    camera: CameraConfig | None = field(default_factory=CameraConfig)
    bev: BevConfig | None = field(default_factory=BevConfig)
    route: RouteMapConfig = field(default_factory=RouteMapConfig)
    lidar: LidarConfig | None = field(default_factory=LidarConfig)


class SensorSuite:
    def __init__(self, road_map, cfg: SensorConfig) -> None:
        self.cfg = cfg
        self.camera = CameraRenderer(road_map, cfg.camera) if cfg.camera else None
        self.bev = BevRenderer(road_map, cfg.bev) if cfg.bev else None
        self.lidar = Lidar(cfg.lidar) if cfg.lidar else None

    def spaces(self) -> dict[str, gym.Space]:
        cfg, out = self.cfg, {}
        if cfg.camera:
            h, w = cfg.camera.shape
            out["image"] = gym.spaces.Box(0, 255, (h, w, 3), np.uint8)
        r = cfg.route.size
        out["route_map"] = gym.spaces.Box(0, 255, (r, r), np.uint8)
        if cfg.bev:
            s = cfg.bev.size
            out["bev"] = gym.spaces.Box(0, 7, (s, s), np.uint8)
            out["centre"] = gym.spaces.Box(0, 255, (s, s), np.uint8)
            out["offset"] = gym.spaces.Box(-127, 127, (2, s, s), np.int8)
        if cfg.lidar:
            out["lidar"] = gym.spaces.Box(0, 255, (2, cfg.lidar.size, cfg.lidar.size), np.uint8)
        return out

    def observe(self, env: UrbanDrivingEnv) -> dict[str, np.ndarray]:
        world, ego = env.world, env.world.ego
        out = {"route_map": route_map(self.cfg.route, env.plan.reference, env.progress, ego.position, ego.heading)}
        if self.camera:
            out["image"] = self.camera.render(world)
        if self.bev:
            out.update(self.bev.render(world))
        if self.lidar:
            out["lidar"] = self.lidar.histogram(self.lidar.points(world))
        return out


class SensorObservation(gym.ObservationWrapper):
    """Adds the sensors' readings to the privileged observation."""

    def __init__(self, env: UrbanDrivingEnv, cfg: SensorConfig) -> None:
        super().__init__(env)
        self.suite = SensorSuite(env.road_map, cfg)
        self.observation_space = gym.spaces.Dict({**env.observation_space.spaces, **self.suite.spaces()})
        self.intrinsics = intrinsics(cfg.camera) if cfg.camera else None

    def observation(self, observation: dict) -> dict:
        return {**observation, **self.suite.observe(self.env.unwrapped)}


def make_urban_env(sensors: SensorConfig | None = None, world: WorldConfig | dict | None = None,
                   **kwargs) -> gym.Env:
    """The world env; with `sensors`, observations also carry the sensors' readings."""
    env = UrbanDrivingEnv(world=world, **kwargs)
    return SensorObservation(env, sensors) if sensors is not None else env
