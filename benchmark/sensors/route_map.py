"""The route map (paper: route_t), a small grayscale image of the route ahead in the ego frame,
as Roach's and MILE's: it tells the agent where to go at junctions."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from PIL import Image, ImageDraw

from benchmark.sensors.frames import to_pixels, world_to_ego


@dataclass(frozen=True)
class RouteMapConfig:
    size: int = 64
    resolution: float = 0.75  # m per pixel: 48 m of road
    behind: float = 8.0  # m of route behind the ego that stay visible
    width: float = 2.5  # m, the drawn route's width


def route_map(cfg: RouteMapConfig, reference, progress: float, position: np.ndarray, heading: float) -> np.ndarray:
    """(size, size) uint8: 255 on the route from `behind` metres back to the edge of the view."""
    ahead = cfg.size * cfg.resolution
    s = np.arange(max(progress - cfg.behind, 0.0), min(progress + 1.5 * ahead, reference.length), 1.0)
    image = Image.new("L", (cfg.size, cfg.size), 0)
    if len(s) >= 2:
        pts = to_pixels(world_to_ego(reference.positions(s), position, heading), cfg.size, cfg.resolution, cfg.behind)
        ImageDraw.Draw(image).line([tuple(p) for p in pts], fill=255, width=max(1, round(cfg.width / cfg.resolution)))
    return np.asarray(image)
