"""Bird's-eye-view labels, the paper's 8 classes around the ego, with instance targets.

Classes: background, road, lane marking, vehicle, pedestrian, green, yellow, red light (lights
are drawn as their stop-line areas, coloured by state, as in Roach's BEV that MILE used). The
grid is x forward, y left, with the ego `behind` metres above the bottom edge (paper: 192x192 at
0.2 m, 6.4 m behind, so 32 m ahead are visible). Instance targets follow Panoptic-DeepLab:
a Gaussian centre heatmap and per-pixel offsets to the instance centre.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from benchmark.sensors.camera import CameraConfig, intrinsics
from benchmark.sensors.frames import grid_centres, to_pixels, world_to_ego
from benchmark.sensors.ground import ground_of
from benchmark.sim.signals import GREEN, RED, YELLOW

CLASSES = ("background", "road", "lane_marking", "vehicle", "pedestrian", "green_light", "yellow_light", "red_light")
BACKGROUND, ROAD, LANE_MARKING, VEHICLE, PEDESTRIAN, GREEN_LIGHT, YELLOW_LIGHT, RED_LIGHT = range(8)
LIGHT_CLASS = {GREEN: GREEN_LIGHT, YELLOW: YELLOW_LIGHT, RED: RED_LIGHT}
# Paper Fig. 2 colours; the ego is drawn black in pictures only (it is not a label).
PALETTE = np.array([[255, 255, 255], [150, 150, 150], [80, 80, 80], [40, 90, 220], [0, 200, 220],
                    [30, 180, 40], [240, 200, 0], [220, 30, 30]], np.uint8)
PEDESTRIAN_SIZE = 0.7  # m: drawn footprint, bigger than the body so small grids keep it
# Where a light's stop-line area is the ego's own light: metres ahead (from, to) and to either side,
# the ego's lane (read by the light probe and MILE's light head).
LIGHT_STRIP = (1.0, 32.0, 2.4)


@dataclass(frozen=True)
class BevConfig:
    size: int = 192
    resolution: float = 0.2
    behind: float = 6.4
    sigma: float = 2.0  # pixels, of the instance centre Gaussian


def _boxes(world) -> list[tuple[int, int, np.ndarray, float, float, float]]:
    """(class, instance id, position, heading, length, width) of every vehicle and pedestrian."""
    out = [(VEHICLE, c.id, c.position, c.heading, c.LENGTH, c.WIDTH) for c in world.cars]
    out += [(VEHICLE, 10_000 + i, o.position, o.heading, o.length, o.width)
            for i, o in enumerate(world.obstacles) if o.kind == "parked_car"]
    out += [(PEDESTRIAN, 100_000 + p.id, p.position, 0.0, PEDESTRIAN_SIZE, PEDESTRIAN_SIZE) for p in world.crowd.people]
    return out


class BevRenderer:
    def __init__(self, road_map, cfg: BevConfig) -> None:
        self.cfg = cfg
        self.road_map = road_map
        self.grid = grid_centres(cfg.size, cfg.resolution, cfg.behind)  # (S, S, 2) ego frame
        self.ground = ground_of(road_map)
        self.lights = [(j, nb, arm) for j, arms in road_map.arms.items() for nb, arm in arms.items()
                       if arm.signal_group is not None and arm.stop_line is not None]

    def render(self, world) -> dict[str, np.ndarray]:
        """{"bev": (S, S) uint8 classes, "centre": (S, S) uint8 heatmap x255, "offset": (2, S, S) int8
        pixels (row, column) to the instance centre}."""
        cfg, ego = self.cfg, world.ego
        c, s = np.cos(ego.heading), np.sin(ego.heading)
        g = self.grid
        world_pts = np.stack([ego.position[0] + g[..., 0] * c - g[..., 1] * s,
                              ego.position[1] + g[..., 0] * s + g[..., 1] * c], axis=-1)
        labels = self.ground.bev_classes(world_pts)  # road / lane marking / background
        self._draw_lights(world, labels)
        instance = np.zeros((cfg.size, cfg.size), np.int32)
        centres = []
        for cls, ident, pos, heading, length, width in _boxes(world):
            mask, window = self._box_mask(ego, pos, heading, length, width)
            if mask is None:
                continue
            rs, cs = window
            labels[rs, cs][mask] = cls
            instance[rs, cs][mask] = len(centres) + 1
            centres.append(to_pixels(world_to_ego(pos, ego.position, ego.heading), cfg.size, cfg.resolution,
                                     cfg.behind)[::-1] - 0.5)  # (row, col)
        centre, offset = instance_targets(instance, np.array(centres).reshape(-1, 2), cfg.sigma)
        return {"bev": labels, "centre": centre, "offset": offset}

    def _box_mask(self, ego, pos, heading, length, width):
        """Boolean mask of grid cells inside a rotated box, over the box's pixel window only."""
        cfg = self.cfg
        centre = world_to_ego(pos, ego.position, ego.heading)
        rel = heading - ego.heading
        half = np.array([length, width]) / 2
        corners = centre + np.array([[1, 1], [1, -1], [-1, -1], [-1, 1]]) * half @ np.array(
            [[np.cos(rel), np.sin(rel)], [-np.sin(rel), np.cos(rel)]])
        px = to_pixels(corners, cfg.size, cfg.resolution, cfg.behind)
        c0, r0 = np.floor(px.min(axis=0)).astype(int)
        c1, r1 = np.ceil(px.max(axis=0)).astype(int)
        c0, r0, c1, r1 = max(c0, 0), max(r0, 0), min(c1 + 1, cfg.size), min(r1 + 1, cfg.size)
        if c0 >= c1 or r0 >= r1:
            return None, None
        local = self.grid[r0:r1, c0:c1] - centre  # (h, w, 2)
        along = local[..., 0] * np.cos(rel) + local[..., 1] * np.sin(rel)
        across = -local[..., 0] * np.sin(rel) + local[..., 1] * np.cos(rel)
        # Anything smaller than a cell still marks the cell it stands in.
        pad = cfg.resolution / 2
        mask = (np.abs(along) <= max(half[0], pad)) & (np.abs(across) <= max(half[1], pad))
        if not mask.any():
            return None, None
        return mask, (slice(r0, r1), slice(c0, c1))

    def _draw_lights(self, world, labels: np.ndarray) -> None:
        """The stop-line area (1.5 m deep, across the incoming lanes) of every light, by state."""
        ego = world.ego
        for j, nb, arm in self.lights:
            p, q = arm.stop_line
            if np.linalg.norm(p - ego.position) > 60:
                continue
            state = world.signals.state(j, nb)
            back = arm.u * 1.5  # the area lies before the line, on the approach
            pos = (p + q) / 2 + back / 2
            length = float(np.linalg.norm(q - p))
            heading = float(np.arctan2(q[1] - p[1], q[0] - p[0]))
            mask, window = self._box_mask(ego, pos, heading, length, 1.5)
            if mask is not None:
                labels[window][mask] = LIGHT_CLASS[state]


def instance_targets(instance: np.ndarray, centres: np.ndarray, sigma: float) -> tuple[np.ndarray, np.ndarray]:
    """Centre heatmap (uint8, 255 at a centre) and offsets (int8 pixels, row/col) of each
    instance's pixels to its centre."""
    size = instance.shape
    rows, cols = np.indices(size, dtype=np.float32)
    heat = np.zeros(size, np.float32)
    offset = np.zeros((2,) + size, np.float32)
    for k, (r, c) in enumerate(centres, start=1):
        r0, r1 = max(int(r - 3 * sigma), 0), min(int(r + 3 * sigma) + 2, size[0])
        c0, c1 = max(int(c - 3 * sigma), 0), min(int(c + 3 * sigma) + 2, size[1])
        if r0 < r1 and c0 < c1:
            g = np.exp(-((rows[r0:r1, c0:c1] - r) ** 2 + (cols[r0:r1, c0:c1] - c) ** 2) / (2 * sigma**2))
            heat[r0:r1, c0:c1] = np.maximum(heat[r0:r1, c0:c1], g)
        mine = instance == k
        offset[0][mine] = r - rows[mine]
        offset[1][mine] = c - cols[mine]
    return (heat * 255).round().astype(np.uint8), np.clip(np.round(offset), -127, 127).astype(np.int8)


def camera_view(cfg: BevConfig, camera: CameraConfig) -> np.ndarray:
    """(S, S) bool: the cells a camera-only model can be asked to draw, those ahead of the camera
    whose direction falls within the cropped image's columns. MILE sets the labels elsewhere to
    background before its losses and metrics (wayveai/mile: `get_out_of_view_mask` in
    mile/utils/geometry_utils.py, applied in `PreProcess.prepare_bev_labels`, mile/models/preprocess.py);
    like it, rows the image cuts off below are kept."""
    g = grid_centres(cfg.size, cfg.resolution, cfg.behind)
    forward = g[..., 0] - camera.position[0]
    right = camera.position[1] - g[..., 1]
    ahead = forward > 0
    K = intrinsics(camera)
    u = K[0, 0] * right / np.where(ahead, forward, 1.0) + K[0, 2]
    return ahead & (u >= 0) & (u < camera.shape[1])


def light_strip(cfg: BevConfig) -> np.ndarray:
    """(S, S) metres ahead of each cell of the grid within LIGHT_STRIP, infinite outside it."""
    g = grid_centres(cfg.size, cfg.resolution, cfg.behind)
    near, far, side = LIGHT_STRIP
    inside = (g[..., 0] > near) & (g[..., 0] < far) & (np.abs(g[..., 1]) < side)
    return np.where(inside, g[..., 0], np.inf).astype(np.float32)


def colourise(labels: np.ndarray) -> np.ndarray:
    return PALETTE[labels]


def ego_box(cfg: BevConfig, image, scale: int, length: float = 5.0, width: float = 2.0) -> None:
    """Draw the ego in black on a PIL picture of a BEV grid of `cfg`, scaled `scale` times."""
    from PIL import ImageDraw

    corners = np.array([[1, 1], [1, -1], [-1, -1], [-1, 1]]) * [length / 2, width / 2]
    px = to_pixels(corners, cfg.size, cfg.resolution, cfg.behind) * scale
    ImageDraw.Draw(image).polygon([tuple(p) for p in px], fill=(0, 0, 0))
