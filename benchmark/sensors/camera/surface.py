"""The ground as the camera sees it: each ground pixel's class looked up in the town's raster (road,
lane markings, kerbs, sidewalks, grass) where its ray meets the ground, its albedo and grain, the
shadows the boxes cast on it and, on wet surfaces, the sky and the sun reflected."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from benchmark.sensors.camera.atmosphere import FrameLight
from benchmark.sensors.camera.rays import PixelRays
from benchmark.sensors.camera.scene import CORNER_PAIRS, VIEW_DISTANCE, box_corners
from benchmark.sensors.camera.shading import WETTABLE, textures
from benchmark.sensors.camera.world_view import EgoPose
from benchmark.sensors.ground import Ground, GroundRaster


class GroundHits(NamedTuple):
    """Per ground pixel (N - n_sky,): the raster's row and column, the `Ground` class, the brightness."""

    row: np.ndarray
    col: np.ndarray
    cls: np.ndarray
    bright: np.ndarray


class GroundSurface:
    """Draws the ground pixels (the tail `[n_sky:]` of the planar image) of the raster `ground`."""

    def __init__(self, rays: PixelRays, ground: GroundRaster) -> None:
        self.rays, self.ground = rays, ground

    def draw(self, g: np.ndarray, light: FrameLight, pose: EgoPose) -> GroundHits:
        """Fill `g` (3, N - n_sky) with the lit ground: the class's colour times its grain, and
        the grass mottled with the smooth noise."""
        r = self.rays
        grain_tex, smooth, _ = textures()
        c32, s32 = np.float32(pose.cos), np.float32(pose.sin)
        wx = r.g_x * c32 - r.g_y * s32 + np.float32(pose.x)
        wy = r.g_x * s32 + r.g_y * c32 + np.float32(pose.y)
        row, col = self.ground.pixel_of(wx, wy)
        cls = self.ground.lookup(row, col).astype(np.intp)
        bright = grain_tex[((row & 255) << 8) | (col & 255)] * light.look.grain[cls]
        bright += np.float32(1.0)
        offroad = np.nonzero(cls == Ground.OFFROAD)[0]
        if len(offroad):
            ro, co = row[offroad], col[offroad]
            bright[offroad] += np.float32(0.35) * (smooth[(((ro >> 2) & 1023) << 10) | ((co >> 2) & 1023)] -
                                                   np.float32(0.5))
        np.multiply(np.take(light.arrays["palette"], cls, axis=1), bright, out=g)
        return GroundHits(row, col, cls, bright)

    def shade(self, g: np.ndarray, hits: GroundHits, boxes: dict, light: FrameLight) -> None:
        """Where a box hides the sun, only the ambient light (when the sun is out)."""
        if light.arrays["shadow"] is None:
            return
        shade = self._shadows(boxes, light.sun)
        if len(shade):
            g[:, shade] = np.take(light.arrays["shadow"], hits.cls[shade], axis=1) * hits.bright[shade]

    def wet(self, g: np.ndarray, hits: GroundHits, light: FrameLight) -> None:
        """Wet surfaces, more so in the puddles, reflect the sky and the sun's glint (Fresnel)."""
        look, pre, sun = light.look, light.arrays, light.sun
        if look.wet <= 0:
            return
        smooth_u8 = textures()[2]
        puddle = pre["puddle"][smooth_u8[((hits.row & 1023) << 10) | (hits.col & 1023)].astype(np.intp)]
        refl = WETTABLE[hits.cls] * (pre["refl_a"] + pre["refl_b"] * puddle)
        mirror = np.array([sun[0], sun[1], -sun[2]], np.float32)
        ms = self.rays.rays[self.rays.n_sky:] @ mirror - np.float32(1)
        glint = np.exp(ms * np.float32(6.0)) * np.float32(look.glow * 1.5)
        if look.disc > 0:
            glint += np.exp(ms * np.float32(400.0)) * np.float32(look.disc * 0.6)
        g *= 1 - refl
        g += (pre["refl_sky"] + light.colour * glint) * refl

    def _shadows(self, b: dict, sun_e: np.ndarray) -> np.ndarray:
        """Ground pixels (indices into the ground part) from which the sun is hidden by a box."""
        r = self.rays
        cam, n = r.cam, r.n_sky
        sx, sy, sz = (float(v) for v in sun_e)
        px, py, pz = box_corners(b["bx"], b["by"], b["cos"], b["sin"], b["hx"], b["hy"], b["z0"], b["z1"])
        # The shadow prism on the ground: footprint and the top corners cast along -sun.
        gx = np.concatenate([px[:, :4], px[:, 4:] - pz[:, 4:] * sx / sz], axis=1)
        gy = np.concatenate([py[:, :4], py[:, 4:] - pz[:, 4:] * sy / sz], axis=1)
        near = (np.hypot(gx - cam[0], gy - cam[1]).min(axis=1) < VIEW_DISTANCE) & ((gx > cam[0]).any(axis=1))
        if not near.any():
            return np.zeros(0, np.int64)
        sel = np.nonzero(near)[0]
        X, Y, Z = -(gy[sel] - cam[1]), np.full((len(sel), 8), cam[2]), gx[sel] - cam[0]
        c0, c1, r0, r1, ok = r.screen_bounds(X, Y, Z, CORNER_PAIRS)
        r0 = np.maximum(r0, n // r.shape[1])  # ground rows only
        ok &= r1 > r0
        if not ok.any():
            return np.zeros(0, np.int64)
        obj, pix = r.windows(c0, c1, r0, r1, ok)
        gi = pix - n
        keep = gi >= 0
        obj, gi = obj[keep], gi[keep]
        bi = sel[obj]
        co, so = b["cos"][bi].astype(np.float32), b["sin"][bi].astype(np.float32)
        rx = r.g_x[gi] - b["bx"][bi].astype(np.float32)
        ry = r.g_y[gi] - b["by"][bi].astype(np.float32)
        ox, oy = co * rx + so * ry, -so * rx + co * ry
        dx, dy = co * np.float32(sx) + so * np.float32(sy), -so * np.float32(sx) + co * np.float32(sy)
        tiny = np.float32(1e-9)
        ix = 1 / np.where(np.abs(dx) < tiny, tiny, dx)
        iy = 1 / np.where(np.abs(dy) < tiny, tiny, dy)
        hxo, hyo = b["hx"][bi].astype(np.float32), b["hy"][bi].astype(np.float32)
        tx1, tx2 = (-hxo - ox) * ix, (hxo - ox) * ix
        ty1, ty2 = (-hyo - oy) * iy, (hyo - oy) * iy
        inv_z = np.float32(1 / sz)
        tz1, tz2 = b["z0"][bi].astype(np.float32) * inv_z, b["z1"][bi].astype(np.float32) * inv_z
        tnear = np.maximum(np.maximum(np.minimum(tx1, tx2), np.minimum(ty1, ty2)), tz1)
        tfar = np.minimum(np.minimum(np.maximum(tx1, tx2), np.maximum(ty1, ty2)), tz2)
        return gi[(tnear <= tfar) & (tfar > 0)]
