"""What each pixel sees besides its colour, for geometry checks (tests/test_lift_geometry.py) and
lift-splat's depth target: its depth along the optical axis and the ground class it sees."""

from __future__ import annotations

import numpy as np

from benchmark.sensors.camera.rays import PixelRays


class PixelBuffers:
    """"depth" (H, W) float32, the camera's z (the z_cam of lift-splat's d K^-1 [u, v, 1]; inf for
    the sky), and "ground" (H, W) int8, the `Ground` class where the pixel sees the ground, -1
    where it sees sky or a box; built from the ground's classes `cls` (N - n_sky,)."""

    def __init__(self, rays: PixelRays, cls: np.ndarray) -> None:
        self.rays = rays
        h, w = rays.shape
        n = rays.n_sky
        self.depth = np.full(h * w, np.inf, np.float32)
        self.depth[n:] = rays.g_t * rays.rays[n:, 0]  # unit ray: its forward part is z_cam per metre
        self.ground = np.full(h * w, -1, np.int8)
        self.ground[n:] = cls

    def cover(self, hits: tuple[np.ndarray, np.ndarray] | None) -> None:
        """The boxes' nearest hits (pixel, distance along its unit ray) hide the ground."""
        if hits is not None:
            pixels, t = hits
            self.depth[pixels] = t * self.rays.rays[pixels, 0]
            self.ground[pixels] = -1

    def write(self, buffers: dict) -> None:
        h, w = self.rays.shape
        buffers["depth"], buffers["ground"] = self.depth.reshape(h, w), self.ground.reshape(h, w)
