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
from benchmark.typed import ConfigError

DEPTH_STRIDE = 8  # the image encoder's feature stride: one depth per feature pixel that lift-splat lifts


@dataclass(frozen=True)
class SensorConfig:
    """None switches a sensor off. Privileged state (the world env's own observation) is always in."""

    camera: CameraConfig | None = field(default_factory=CameraConfig)
    bev: BevConfig | None = field(default_factory=BevConfig)
    route: RouteMapConfig = field(default_factory=RouteMapConfig)
    lidar: LidarConfig | None = field(default_factory=LidarConfig)


def block_depth(depth: np.ndarray, stride: int = DEPTH_STRIDE) -> np.ndarray:
    """(H, W) depths along the optical axis (inf: sky) -> (H / stride, W / stride) float16, the
    median of each stride x stride block: the depth of the surface most of the block shows, which
    its pooled feature mostly describes (a minimum would put every ground block at its nearest row,
    metres short at range). inf where half the block or more is sky (or beyond float16's 65,504 m);
    float16's 11-bit mantissa is 2 cm at 37 m, far finer than lift-splat's 1 m bins."""
    h, w = depth.shape[0] // stride, depth.shape[1] // stride
    blocks = depth[:h * stride, :w * stride].reshape(h, stride, w, stride).transpose(0, 2, 1, 3)
    return np.median(blocks.reshape(h, w, -1), axis=-1).astype(np.float16)


class SensorSuite:
    """`depth`: also each frame's camera depth per feature pixel ("depth", `block_depth`), the
    target of lift-splat's optional depth loss (collected with `DataConfig.depth`)."""

    def __init__(self, road_map, cfg: SensorConfig, depth: bool = False) -> None:
        if depth and not cfg.camera:
            raise ConfigError("data.depth: the depth field is the camera's, and sensors.camera is off")
        self.cfg, self.depth = cfg, depth
        self.camera = CameraRenderer(road_map, cfg.camera) if cfg.camera else None
        self.bev = BevRenderer(road_map, cfg.bev) if cfg.bev else None
        self.lidar = Lidar(cfg.lidar) if cfg.lidar else None

    def spaces(self) -> dict[str, gym.Space]:
        cfg, out = self.cfg, {}
        if cfg.camera:
            h, w = cfg.camera.shape
            out["image"] = gym.spaces.Box(0, 255, (h, w, 3), np.uint8)
            if self.depth:
                out["depth"] = gym.spaces.Box(0, np.inf, (h // DEPTH_STRIDE, w // DEPTH_STRIDE), np.float16)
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
        if self.camera and self.depth:
            buffers: dict = {}
            out["image"] = self.camera.render(world, buffers=buffers)  # the same bytes as without buffers
            out["depth"] = block_depth(buffers["depth"])
        elif self.camera:
            out["image"] = self.camera.render(world)
        if self.bev:
            out.update(self.bev.render(world))
        if self.lidar:
            out["lidar"] = self.lidar.histogram(self.lidar.points(world))
        return out


class SensorObservation(gym.ObservationWrapper):
    """Adds the sensors' readings to the privileged observation."""

    def __init__(self, env: UrbanDrivingEnv, cfg: SensorConfig, depth: bool = False) -> None:
        super().__init__(env)
        self.suite = SensorSuite(env.road_map, cfg, depth)
        self.observation_space = gym.spaces.Dict({**env.observation_space.spaces, **self.suite.spaces()})
        self.intrinsics = intrinsics(cfg.camera) if cfg.camera else None

    def observation(self, observation: dict) -> dict:
        return {**observation, **self.suite.observe(self.env.unwrapped)}


def make_urban_env(sensors: SensorConfig | None = None, world: WorldConfig | dict | None = None,
                   depth: bool = False, **kwargs) -> gym.Env:
    """The world env; with `sensors`, observations also carry the sensors' readings (with `depth`,
    the camera's depth per feature pixel too: `SensorSuite`)."""
    env = UrbanDrivingEnv(world=world, **kwargs)
    return SensorObservation(env, sensors, depth) if sensors is not None else env
