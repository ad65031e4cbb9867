"""The camera's renderer: per frame, the sky, the ground looked up where each downward ray meets it,
the boxes of cars, pedestrians, obstacles and lights intersected with their screen bounds' rays (a
z-buffer), shadows, shading, fog, rain and sensor noise (benchmark.sensors.camera)."""

from __future__ import annotations

import numpy as np

from benchmark.sensors.camera.actors import Actors
from benchmark.sensors.camera.atmosphere import Atmosphere
from benchmark.sensors.camera.buffers import PixelBuffers
from benchmark.sensors.camera.geometry import CameraConfig
from benchmark.sensors.camera.objects import ObjectPainter
from benchmark.sensors.camera.rays import PixelRays
from benchmark.sensors.camera.surface import GroundSurface
from benchmark.sensors.camera.world_view import CameraWorld, EgoPose
from benchmark.sensors.ground import ground_of


class CameraRenderer:
    """Renders `world` through the camera of `cfg`; the ground raster is the town's (cached)."""

    def __init__(self, road_map, cfg: CameraConfig | None = None, ground=None) -> None:
        self.cfg = cfg = cfg or CameraConfig()
        self.road_map = road_map
        self.ground = ground if ground is not None else ground_of(road_map)
        self.shape = cfg.shape
        self.rays = PixelRays(cfg)
        self.atmosphere = Atmosphere(self.rays)
        self.surface = GroundSurface(self.rays, self.ground)
        self.actors = Actors(road_map)
        self.objects = ObjectPainter(self.rays)

    def render(self, world: CameraWorld, labels: bool = False, buffers: dict | None = None):
        """(H, W, 3) uint8 image; with `labels`, also the (H, W) int32 label map (LABEL_* codes).

        With `buffers` (a dict, filled in place), also what each pixel sees, for geometry checks
        (tests/test_lift_geometry.py): "depth" (H, W) float32, its depth along the optical axis
        (the camera's z, the z_cam of lift-splat's d K^-1 [u, v, 1]; inf for the sky), and
        "ground" (H, W) int8, the `Ground` class where it sees the ground, -1 where it sees sky
        or a box (`PixelBuffers`). The image and label bytes are the same with or without it."""
        h, w = self.shape
        n = self.rays.n_sky
        pose = EgoPose.of(world.ego)
        light = self.atmosphere.light(world.weather, pose)
        img = np.empty((3, h * w), np.float32)  # planar: the sky is [:n_sky], the ground the rest
        self.atmosphere.sky(img[:, :n], light, pose, world.time)
        g = img[:, n:]
        ground = self.surface.draw(g, light, pose)
        seen = PixelBuffers(self.rays, ground.cls) if buffers is not None else None
        boxes = self.actors.boxes(world, pose)
        if boxes is not None:
            self.surface.shade(g, ground, boxes, light)
        self.surface.wet(g, ground, light)
        self.atmosphere.fog(g, light)
        label = np.zeros(h * w, np.int32) if labels else None
        hits = self.objects.draw(boxes, img, label, light)
        if seen is not None:
            seen.cover(hits)
            seen.write(buffers)
        out = self.atmosphere.finish(img, light, world.seed, world.ticks)
        if labels:
            return out, label.reshape(h, w)
        return out
