"""A ray-cast lidar on the ego's roof and its BEV point histogram (TransFuser's and LAV's input).

Rays hit the ground plane and the boxes of vehicles, pedestrians, static obstacles and traffic
light poles; each ray keeps its nearest hit within range. The histogram counts points per cell in
two height bins (at ground, above ground), as TransFuser's lidar BEV does.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from benchmark.sensors.frames import to_pixels, world_to_ego
from benchmark.typed import late


@dataclass(frozen=True)
class LidarConfig:
    height: float = late(2.5)  # m above the ground
    range: float = late(32.0)
    azimuths: int = 360
    elevations: tuple[float, ...] = late((-20.0, -14.0, -10.0, -7.0, -5.0, -3.0, -1.5, 0.0, 2.0))  # degrees
    size: int = 64  # histogram cells per side
    resolution: float = 0.5
    behind: float = 8.0
    ground_split: float = late(0.2)  # m: points below are "ground"


def boxes(world) -> np.ndarray:
    """(N, 7) boxes in the world frame: x, y, heading, length, width, z_bottom, z_top."""
    rows = [(c.position[0], c.position[1], c.heading, c.LENGTH, c.WIDTH, 0.0, 1.5) for c in world.cars]
    rows += [(p.position[0], p.position[1], 0.0, 0.5, 0.5, 0.0, 1.8) for p in world.crowd.people]
    rows += [(o.position[0], o.position[1], o.heading, o.length, o.width, 0.0, 1.0 if o.kind == "barrier" else 1.5)
             for o in world.obstacles]
    return np.array(rows, dtype=np.float64).reshape(-1, 7)


class Lidar:
    def __init__(self, cfg: LidarConfig) -> None:
        self.cfg = cfg
        az = np.linspace(-np.pi, np.pi, cfg.azimuths, endpoint=False)
        el = np.radians(np.asarray(cfg.elevations))
        a, e = np.meshgrid(az, el, indexing="ij")
        self.dirs = np.stack([np.cos(e) * np.cos(a), np.cos(e) * np.sin(a), np.sin(e)], axis=-1).reshape(-1, 3)  # (R, 3)

    def points(self, world) -> np.ndarray:
        """(P, 3) hit points in the ego frame (x forward, y left, z up)."""
        cfg, d = self.cfg, self.dirs
        t = np.full(len(d), np.inf)
        down = d[:, 2] < 0
        t[down] = cfg.height / -d[down, 2]  # ground plane z = 0
        ego = world.ego
        b = boxes(world)
        if len(b):
            centre = world_to_ego(b[:, :2], ego.position, ego.heading)  # (N, 2)
            near = np.linalg.norm(centre, axis=1) < cfg.range + 5
            b, centre = b[near], centre[near]
        if len(b):
            rel_h = b[:, 2] - ego.heading
            c, s = np.cos(rel_h), np.sin(rel_h)
            # Ray origin (0, 0) and direction in each box's frame: (N,) and (N, R).
            ox = -(centre[:, 0] * c + centre[:, 1] * s)
            oy = -(-centre[:, 0] * s + centre[:, 1] * c)
            dx = d[None, :, 0] * c[:, None] + d[None, :, 1] * s[:, None]
            dy = -d[None, :, 0] * s[:, None] + d[None, :, 1] * c[:, None]
            with np.errstate(divide="ignore", invalid="ignore"):
                t1x, t2x = (-b[:, 3:4] / 2 - ox[:, None]) / dx, (b[:, 3:4] / 2 - ox[:, None]) / dx
                t1y, t2y = (-b[:, 4:5] / 2 - oy[:, None]) / dy, (b[:, 4:5] / 2 - oy[:, None]) / dy
                near_t = np.maximum(np.minimum(t1x, t2x), np.minimum(t1y, t2y))  # (N, R)
                far_t = np.minimum(np.maximum(t1x, t2x), np.maximum(t1y, t2y))
                z = cfg.height + near_t * d[None, :, 2]
                hit = (near_t <= far_t) & (near_t > 0) & (z >= b[:, 5:6]) & (z <= b[:, 6:7])
            t = np.minimum(t, np.where(hit, near_t, np.inf).min(axis=0))
        keep = t <= cfg.range
        pts = d[keep] * t[keep, None]
        pts[:, 2] += cfg.height
        return pts

    def histogram(self, points: np.ndarray) -> np.ndarray:
        """(2, size, size) uint8 point counts: [ground, above ground]."""
        cfg = self.cfg
        px = np.floor(to_pixels(points[:, :2], cfg.size, cfg.resolution, cfg.behind)).astype(int)
        inside = (px[:, 0] >= 0) & (px[:, 0] < cfg.size) & (px[:, 1] >= 0) & (px[:, 1] < cfg.size)
        above = (points[:, 2] >= cfg.ground_split).astype(int)
        hist = np.zeros((2, cfg.size, cfg.size), np.int32)
        np.add.at(hist, (above[inside], px[inside, 1], px[inside, 0]), 1)
        return np.minimum(hist, 255).astype(np.uint8)
