"""The camera's fixed per-pixel geometry: each output pixel's ray in the ego frame, where the ground
rays meet the ground and the sky rays the cloud layer, and the pixel windows that point sets in the
camera frame cover (their screen bounds)."""

from __future__ import annotations

import numpy as np

from benchmark.sensors.camera.geometry import CameraConfig, intrinsics, pixel_rays
from benchmark.sensors.camera.scene import GROUND_DISTANCE, NEAR
from benchmark.sensors.camera.shading import smoothstep


class PixelRays:
    """The rays of `cfg`'s output pixels and what depends on them only, computed once per config.

    No pitch or roll: a ray's height depends on its row only, so the rows below the horizon (the
    ground) are one contiguous tail of the flat pixel array, `[n_sky:]`, and the sky its head."""

    def __init__(self, cfg: CameraConfig) -> None:
        self.shape = cfg.shape
        self.K = intrinsics(cfg)
        self.cam = np.asarray(cfg.position, np.float64)  # the camera in the ego frame
        d = pixel_rays(cfg).reshape(-1, 3)
        self.rays = d.astype(np.float32)  # (N, 3) ego frame
        dz = d[:, 2]
        self.n_sky = n = int(np.count_nonzero(dz >= -1e-6))
        assert not (dz[n:] >= -1e-6).any()
        # The ground (z = 0) where each ground ray meets it, ego frame, and the distance along the ray.
        t = np.minimum(-self.cam[2] / np.minimum(dz[n:], -1e-6), 1e5)
        gp = self.cam + d[n:] * t[:, None]
        self.g_x = gp[:, 0].astype(np.float32)
        self.g_y = gp[:, 1].astype(np.float32)
        self.g_t = t.astype(np.float32)
        self.g_fresnel = (0.02 + 0.98 * (1 + dz[n:]) ** 5).astype(np.float32)  # Schlick, water
        self.g_fade = smoothstep(0.7 * GROUND_DISTANCE, GROUND_DISTANCE, self.g_t).astype(np.float32)
        self.sky_el = (np.clip(dz[:n], 0.0, 1.0) ** 0.5).astype(np.float32)
        # The cloud layer, 1 km up, seen by the rays above the horizon: offsets in fine texels
        # (60 m per base texel) and a fade towards the horizon.
        self.n_cloud = nc = int(np.count_nonzero(dz > 0.01))
        dist = 1000.0 / dz[:nc]
        self.c_px = (d[:nc, 0] * dist * (4 / 60.0)).astype(np.float32)
        self.c_py = (d[:nc, 1] * dist * (4 / 60.0)).astype(np.float32)
        self.c_fade = smoothstep(0.01, 0.12, dz[:nc]).astype(np.float32)

    def screen_bounds(self, X, Y, Z, pairs) -> tuple[np.ndarray, ...]:
        """Pixel windows (c0, c1, r0, r1, ok) of convex point sets (m, P) in the camera frame: the
        points before the near plane and where the segments `pairs` cross it bound the visible part."""
        h, w = self.shape
        e0, e1 = pairs
        za, zb = Z[:, e0], Z[:, e1]
        near = NEAR
        cross = (za - near) * (zb - near) < 0
        f = np.where(cross, (near - za) / np.where(cross, zb - za, 1.0), 0.0)
        allx = np.concatenate([X, X[:, e0] + f * (X[:, e1] - X[:, e0])], axis=1)
        ally = np.concatenate([Y, Y[:, e0] + f * (Y[:, e1] - Y[:, e0])], axis=1)
        zz = np.concatenate([np.maximum(Z, near), np.full(cross.shape, near)], axis=1)
        valid = np.concatenate([Z >= near, cross], axis=1)
        K = self.K
        u = K[0, 0] * allx / zz + K[0, 2]
        v = K[1, 1] * ally / zz + K[1, 2]
        big = 1e9
        c0 = np.clip(np.floor(np.where(valid, u, big).min(axis=1) - 0.5), 0, w).astype(np.int64)
        c1 = np.clip(np.ceil(np.where(valid, u, -big).max(axis=1) - 0.5) + 1, 0, w).astype(np.int64)
        r0 = np.clip(np.floor(np.where(valid, v, big).min(axis=1) - 0.5), 0, h).astype(np.int64)
        r1 = np.clip(np.ceil(np.where(valid, v, -big).max(axis=1) - 0.5) + 1, 0, h).astype(np.int64)
        ok = valid.any(axis=1) & (c1 > c0) & (r1 > r0)
        return c0, c1, r0, r1, ok

    def windows(self, c0, c1, r0, r1, ok) -> tuple[np.ndarray, np.ndarray]:
        """(window index, flat pixel index) of every pixel of every window."""
        w = self.shape[1]
        bw = c1 - c0
        size = np.where(ok, bw * (r1 - r0), 0)
        obj = np.repeat(np.arange(len(size)), size)
        start = np.cumsum(size) - size
        k = np.arange(int(size.sum())) - start[obj]
        return obj, (r0[obj] + k // bw[obj]) * w + c0[obj] + k % bw[obj]
