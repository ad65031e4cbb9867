"""The weather's part of a frame: the arrays that depend on the weather and the camera only (cached
per weather), the sun in the ego frame and its halo, the sky with its clouds, the fog and haze over
the ground, and the rain streaks and sensor noise that finish the image."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from benchmark.sensors.camera.rays import PixelRays
from benchmark.sensors.camera.shading import Look, lerp, look_of, smoothstep, textures
from benchmark.sensors.camera.world_view import EgoPose


class FrameLight(NamedTuple):
    """The light of one frame: the weather's look and arrays, the sun in the ego frame (3,)
    float32, its colour (3, 1), and per pixel (N,) the cosine to the sun and the sun's halo."""

    look: Look
    arrays: dict
    sun: np.ndarray
    colour: np.ndarray
    cos_sun: np.ndarray
    halo: np.ndarray


class Atmosphere:
    """Sky, fog, rain and noise through the pixel rays `rays`."""

    def __init__(self, rays: PixelRays) -> None:
        self.rays = rays
        h, w = rays.shape
        rng = np.random.default_rng(2024)
        self.noise_tile = rng.standard_normal((3, h + 16, w + 16)).astype(np.float32)
        self._arrays: dict = {}

    def _weather_arrays(self, weather) -> tuple[Look, dict]:
        """What depends on the weather and the config only, computed once per pair. Colours are
        planar, (3, pixels): numpy broadcasts a per-pixel factor over long rows much faster."""
        if weather not in self._arrays:
            if len(self._arrays) >= 4:  # about 11 MB each at 320 x 832: keep the last few
                self._arrays.pop(next(iter(self._arrays)))
            look = look_of(weather)
            r = self.rays
            haze = float(1 - np.exp(-look.beta * 600))
            hz = haze * (1 - r.sky_el)
            grad = lerp(look.horizon[:, None], look.zenith[:, None], r.sky_el[None])
            fog = np.maximum(1 - np.exp(-look.beta * r.g_t), r.g_fade).astype(np.float32)
            dz = r.rays[r.n_sky:, 2]
            q = np.arange(256) / 255.0  # the smooth noise, quantised
            up = np.sqrt(np.clip(-dz, 0, 1))[None]
            self._arrays[weather] = (look, {
                "sky": (grad * (1 - hz) + look.horizon[:, None] * hz).astype(np.float32),
                "sky_disc": (look.disc * (1 - hz)).astype(np.float32),
                "keep": (1 - fog).astype(np.float32),
                "fog": fog,
                "fog_h": (fog[None] * look.horizon[:, None]).astype(np.float32),
                "refl_sky": (lerp(look.horizon[:, None], look.zenith[:, None], up) *
                             (0.85 - 0.3 * look.rain)).astype(np.float32),
                "refl_a": (0.4 * look.wet * np.minimum(2 * r.g_fresnel + 0.1, 1)).astype(np.float32),
                "refl_b": (0.9 * r.g_fresnel).astype(np.float32),
                "palette": np.ascontiguousarray(
                    (look.albedo * (look.ambient + look.direct * max(float(look.sun[2]), 0.0))).T, np.float32),
                "shadow": (np.ascontiguousarray((look.albedo * look.ambient).T, np.float32)
                           if float(look.direct.max()) * look.sun[2] > 0.08 and look.sun[2] > 0.05 else None),
                "noise": (self.noise_tile * np.float32(look.noise / 255.0)),
                "cloud_cover": smoothstep(1 - look.cloud - 0.12, 1 - look.cloud + 0.18, q).astype(np.float32),
                "cloud_shade": np.ascontiguousarray(((0.85 + 0.15 * q)[:, None] * look.cloud_colour).T, np.float32),
                "puddle": smoothstep(1 - 0.35 * look.wet, 1.02 - 0.35 * look.wet, q).astype(np.float32),
            })
        return self._arrays[weather]

    def light(self, weather, pose: EgoPose) -> FrameLight:
        """The frame's light for the ego at `pose`."""
        look, arrays = self._weather_arrays(weather)
        c, s = pose.cos, pose.sin
        sun = np.array([look.sun[0] * c + look.sun[1] * s, -look.sun[0] * s + look.sun[1] * c, look.sun[2]],
                       np.float32)
        cos_sun = self.rays.rays @ sun  # (N,)
        halo = np.exp((cos_sun - 1) * np.float32(6.0)) * np.float32(look.glow)  # sun halo, sky and haze
        return FrameLight(look, arrays, sun, look.sun_colour[:, None], cos_sun, halo)

    def sky(self, sky: np.ndarray, light: FrameLight, pose: EgoPose, time: float) -> None:
        """Draw the sky pixels `sky` (3, n_sky): gradient with haze, sun halo and disc, clouds
        (drifting with `time`)."""
        n, pre = self.rays.n_sky, light.arrays
        np.multiply(light.colour, light.halo[:n] + pre["sky_disc"] * (light.cos_sun[:n] > 0.99985), out=sky)
        sky += pre["sky"]
        r = self.rays
        if light.look.cloud > 0.0 and r.n_cloud:
            c32, s32 = np.float32(pose.cos), np.float32(pose.sin)
            drift = time * 0.05
            i = (r.c_px * c32 - r.c_py * s32 + np.float32((pose.x / 60.0 + drift) * 4)).astype(np.int64) & 1023
            j = (r.c_px * s32 + r.c_py * c32 + np.float32(pose.y / 60.0 * 4)).astype(np.int64) & 1023
            q = textures()[2][(j << 10) | i].astype(np.intp)
            cov = pre["cloud_cover"][q] * r.c_fade
            cs = sky[:, :r.n_cloud]
            cs += (np.take(pre["cloud_shade"], q, axis=1) - cs) * cov

    def fog(self, ground: np.ndarray, light: FrameLight) -> None:
        """Fade the ground pixels `ground` (3, N - n_sky) into the haze with their distance."""
        pre = light.arrays
        ground *= pre["keep"]
        ground += pre["fog_h"]
        ground += light.colour * (pre["fog"] * light.halo[self.rays.n_sky:])

    def finish(self, img: np.ndarray, light: FrameLight, seed: int, ticks: int) -> np.ndarray:
        """The (H, W, 3) uint8 image of the planar (3, N) `img`, with rain streaks and sensor noise
        (deterministic from the world's seed and tick)."""
        h, w = self.rays.shape
        rng = np.random.default_rng([int(seed) & 0xFFFFFFFF, int(ticks) & 0xFFFFFFFF])
        if light.look.rain > 0:
            self._rain(img, light.look, rng)
        oy, ox = rng.integers(0, 16, size=2)
        img = img.reshape(3, h, w)
        img += light.arrays["noise"][:, oy:oy + h, ox:ox + w]
        np.clip(img, 0.0, 1.0, out=img)
        img *= np.float32(255.0)
        return np.ascontiguousarray(img.astype(np.uint8).transpose(1, 2, 0))

    def _rain(self, img: np.ndarray, look: Look, rng: np.random.Generator) -> None:
        """Thin bright streaks, slanted, a tenth of the image high (img is (3, N) planar)."""
        h, w = self.rays.shape
        n = int(look.rain * h * w / 200)
        if n == 0:
            return
        length = max(2, h // 10)
        y0 = rng.integers(-length, h, n)
        x0 = rng.integers(0, w - 1 - int(length * 0.18), n)
        k = np.arange(length)
        ys = y0[:, None] + k[None, :]
        idx = ys * w + x0[:, None] + (k * 0.18).astype(np.int64)[None, :]
        alpha = np.broadcast_to(rng.uniform(0.05, 0.2, n).astype(np.float32)[:, None], idx.shape)
        ok = (ys >= 0) & (ys < h)
        idx, alpha = idx[ok], alpha[ok]
        streak = (np.float32(0.55) + look.ambient * np.float32(0.5))[:, None]
        px = img[:, idx]
        img[:, idx] = px + (streak - px) * alpha
