"""The three scales, one code path: `ci` (minutes on 2 cores), `small` (the default, a laptop
CPU), `paper` (the paper's sizes). Each stage reads its part of a profile."""

from __future__ import annotations

from dataclasses import dataclass, field

from benchmark.data.collect import DataConfig
from benchmark.sensors.bev import BevConfig
from benchmark.sensors.camera import CameraConfig
from benchmark.sensors.lidar import LidarConfig
from benchmark.sensors.route_map import RouteMapConfig
from benchmark.sensors.suite import SensorConfig
from benchmark.sim.town import TownError, unknown
from benchmark.sim.world import WorldConfig


@dataclass(frozen=True)
class Profile:
    name: str
    world: WorldConfig = field(default_factory=WorldConfig)
    sensors: SensorConfig = field(default_factory=SensorConfig)
    data: DataConfig = field(default_factory=DataConfig)
    max_route_length: float | None = None  # evaluation routes are cut to this length (m)


def _profile(name: str, world: WorldConfig, sensors: SensorConfig, episodes: int, frames: int,
             max_route_length: float | None) -> Profile:
    return Profile(name, world, sensors, DataConfig(episodes=episodes, frames=frames, world=world, sensors=sensors),
                   max_route_length)


# The BEV always spans the paper's 38.4 m (6.4 m behind the ego, 32 m ahead); coarser grids
# for the smaller profiles, as the decoder's output shrinks with them.
PROFILES = {
    "ci": _profile("ci", WorldConfig(radius=50.0, traffic_scale=0.6),
                   SensorConfig(CameraConfig.at_resolution(75, 120), BevConfig(24, 1.6, 6.4, sigma=1.0),
                                RouteMapConfig(32, 1.5, 8.0, 3.0), LidarConfig(size=16, resolution=2.0, azimuths=180)),
                   episodes=8, frames=40, max_route_length=250.0),
    "small": _profile("small", WorldConfig(radius=60.0),
                      SensorConfig(CameraConfig.at_resolution(150, 240), BevConfig(48, 0.8, 6.4, sigma=1.0),
                                   RouteMapConfig(), LidarConfig(size=32, resolution=1.0)),
                      episodes=128, frames=200, max_route_length=600.0),
    "paper": _profile("paper", WorldConfig(radius=80.0), SensorConfig(), episodes=2900, frames=200,
                      max_route_length=None),
}


def get_profile(name: str) -> Profile:
    if name not in PROFILES:
        raise TownError(unknown("profile", name, list(PROFILES)))
    return PROFILES[name]
