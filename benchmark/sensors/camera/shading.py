"""How the camera's pictures look in a weather: the sun, sky, ambient and direct light, fog, wet
roads and rain turned into parameters (`look_of`), the ground's albedo and grain per class, the
noise textures, the colours of pedestrians and lamps, and the details painted on boxes
(`paint_details`)."""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np

from benchmark.sensors.camera.scene import (HEAD_SIZE, KIND_BARRIER, KIND_CABIN, KIND_CAR, KIND_HEAD, KIND_PEDESTRIAN,
                                            LAMP_RADIUS, LAMP_SPACING)
from benchmark.sensors.ground import Ground

SUN_AZIMUTH = np.radians(200.0)  # world direction towards the sun, counter-clockwise from east


def lerp(a, b, t):
    return np.asarray(a, np.float32) * (1 - t) + np.asarray(b, np.float32) * t


def smoothstep(e0, e1, x):
    t = np.clip((x - e0) / (e1 - e0), 0.0, 1.0)
    return t * t * (3 - 2 * t)


@dataclass
class Look:
    """A weather turned into light, sky and surface parameters."""

    sun: np.ndarray  # (3,) world unit vector towards the sun
    sun_colour: np.ndarray
    ambient: np.ndarray  # (3,) light from the sky
    direct: np.ndarray  # (3,) light from the sun
    zenith: np.ndarray
    horizon: np.ndarray
    glow: float  # sun halo strength in the sky
    disc: float  # sun disc brightness (0 when overcast)
    cloud: float
    cloud_colour: np.ndarray
    beta: float  # fog extinction per metre
    wet: float
    rain: float
    noise: float  # sensor noise sigma (0-255 units)
    albedo: np.ndarray = field(default=None)  # (classes, 3)
    grain: np.ndarray = field(default=None)  # (classes,) texture amplitude


# Ground albedo per class (linear-ish 0-1) and texture amplitude.
_ALBEDO = {Ground.OFFROAD: (0.20, 0.33, 0.12), Ground.ROAD: (0.22, 0.22, 0.23), Ground.KERB: (0.33, 0.33, 0.33),
           Ground.SIDEWALK: (0.52, 0.50, 0.46), Ground.LANE_DASHED: (0.80, 0.80, 0.78),
           Ground.LANE_CENTRE: (0.78, 0.62, 0.12), Ground.CROSSWALK: (0.82, 0.82, 0.80),
           Ground.STOP_LINE: (0.82, 0.82, 0.80)}
_GRAIN = {Ground.OFFROAD: 0.30, Ground.ROAD: 0.10, Ground.KERB: 0.08, Ground.SIDEWALK: 0.10}
WETTABLE = np.array([c in (Ground.ROAD, Ground.KERB, Ground.LANE_DASHED, Ground.LANE_CENTRE, Ground.CROSSWALK,
                            Ground.STOP_LINE, Ground.SIDEWALK) for c in Ground], np.float32)


@lru_cache(maxsize=32)
def look_of(weather) -> Look:
    alt = np.radians(weather.sun_altitude)
    sun = np.array([np.cos(alt) * np.cos(SUN_AZIMUTH), np.cos(alt) * np.sin(SUN_AZIMUTH), np.sin(alt)])
    warm = float(np.clip(1 - (weather.sun_altitude - 5) / 40, 0, 1))
    cloud = weather.cloudiness / 100
    rain = weather.precipitation / 100
    wet = weather.wetness / 100
    fog = weather.fog_density / 100
    sun_colour = lerp((1.0, 0.97, 0.90), (1.0, 0.52, 0.24), warm)
    overcast = lerp((0.62, 0.64, 0.67), (0.56, 0.50, 0.50), warm) * (1 - 0.35 * rain)
    k = min(1.0, cloud ** 0.8 * 0.95)
    zenith = lerp(lerp((0.22, 0.45, 0.85), (0.21, 0.30, 0.56), warm), overcast * 0.92, k)
    horizon = lerp(lerp((0.70, 0.82, 0.95), (1.00, 0.60, 0.32), warm), overcast, k)
    clear = 1 - 0.92 * cloud
    direct = sun_colour * (0.85 * clear * (1 - 0.3 * rain))
    amb_strength = (0.42 + 0.05 * warm) * (1 - 0.25 * rain) * (1 + 0.25 * cloud)
    ambient = amb_strength * lerp((1.0, 1.0, 1.0), horizon / max(horizon.max(), 1e-3), 0.35)
    cloud_colour = lerp((0.96, 0.96, 0.97), (1.0, 0.78, 0.62), 0.7 * warm) * (0.95 - 0.35 * cloud - 0.2 * rain)
    look = Look(sun=sun, sun_colour=sun_colour, ambient=ambient.astype(np.float32), direct=direct.astype(np.float32),
                 zenith=zenith, horizon=horizon, glow=(0.15 + 0.55 * warm) * (1 - 0.85 * cloud),
                 disc=3.0 * max(0.0, 1 - 1.4 * cloud), cloud=cloud, cloud_colour=cloud_colour,
                 beta=0.0007 + 0.020 * fog + 0.012 * rain, wet=wet, rain=rain, noise=1.8 + 3.0 * rain)
    albedo = np.array([_ALBEDO[c] for c in Ground], np.float32)
    albedo *= (1 - (0.6 * wet) * WETTABLE)[:, None]  # wet surfaces are darker
    look.albedo = albedo
    look.grain = np.array([_GRAIN.get(c, 0.04) for c in Ground], np.float32)
    return look


@lru_cache(maxsize=1)
def _noise_texture(size: int = 256) -> np.ndarray:
    """Tileable smooth value noise, rank-normalised to uniform [0, 1) (clouds, grass, puddles)."""
    from scipy.ndimage import gaussian_filter

    rng = np.random.default_rng(12345)
    base = rng.standard_normal((size, size))
    n = gaussian_filter(base, 8, mode="wrap") + 0.15 * gaussian_filter(base, 2.5, mode="wrap")
    n += 0.5 * gaussian_filter(rng.standard_normal((size, size)), 4, mode="wrap")
    ranks = np.argsort(np.argsort(n, axis=None)).reshape(size, size)
    return (ranks / ranks.size).astype(np.float32)


@lru_cache(maxsize=1)
def textures() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Flat textures: per-pixel grain (256 x 256, uniform -0.5..0.5) and the smooth noise
    upsampled bilinearly to 1024 x 1024 (so that a nearest lookup is as smooth as bilinear), as
    float and quantised to uint8 (for per-weather lookup tables)."""
    from scipy.ndimage import zoom

    grain = np.random.default_rng(777).uniform(-0.5, 0.5, 256 * 256).astype(np.float32)
    smooth = zoom(_noise_texture(), 4, order=1, mode="grid-wrap", grid_mode=True).astype(np.float32).reshape(-1)
    return grain, smooth, np.clip(np.round(smooth * 255), 0, 255).astype(np.uint8)


SHIRTS = np.array([(0.70, 0.12, 0.12), (0.15, 0.30, 0.65), (0.85, 0.75, 0.20), (0.20, 0.55, 0.25),
                    (0.85, 0.85, 0.85), (0.45, 0.20, 0.55), (0.90, 0.45, 0.10), (0.12, 0.12, 0.14)], np.float32)
TROUSERS = np.array([(0.10, 0.12, 0.25), (0.20, 0.20, 0.20), (0.40, 0.32, 0.22), (0.55, 0.55, 0.58)], np.float32)
SKIN = np.array([(0.85, 0.68, 0.55), (0.60, 0.42, 0.30), (0.38, 0.25, 0.18)], np.float32)
LAMP_ON = np.array([(1.6, 0.12, 0.08), (1.6, 1.05, 0.10), (0.15, 1.5, 0.45)], np.float32)
LAMP_OFF = np.array([(0.16, 0.04, 0.04), (0.16, 0.13, 0.03), (0.03, 0.14, 0.06)], np.float32)


def paint_details(kind, extra, axis, sgn, lx, ly, lz, hx, hy, base, emit, look: Look) -> None:
    """Windows, lights, wheels on cars; clothes on pedestrians; lamps on light heads; stripes on
    barriers: per hit (k,), the box's kind and extra, the face's axis (0 ends, 1 sides, 2 top or
    bottom) and side, the hit in the box's frame (lz from its bottom) and its half sizes; sets the
    base colour `base` and the emitted light `emit` (k, 3) in place."""
    car = kind == KIND_CAR
    side = axis == 1
    ends = axis == 0
    if car.any():
        wheel = car & side & (lz < 0.62) & ((np.abs(lx - (hx - 1.0)) < 0.36) | (np.abs(lx + (hx - 1.0)) < 0.36))
        base[wheel] = (0.04, 0.04, 0.04)
        sill = car & (side | ends) & (lz < 0.25) & ~wheel
        base[sill] *= 0.45
        lamp = car & ends & (lz > 0.55) & (lz < 0.8) & (np.abs(ly) > hy - 0.42) & (np.abs(ly) < hy - 0.06)
        back = lamp & (sgn < 0)
        front = lamp & (sgn > 0)
        base[back] = (0.5, 0.03, 0.03)
        emit[back] = (0.25, 0.0, 0.0)
        base[front] = (0.85, 0.85, 0.78)
        emit[front] = (0.2, 0.2, 0.18)
    cab = kind == KIND_CABIN
    if cab.any():
        # Glass all round below the roof, between pillars 0.12 m wide.
        glass = cab & (side | ends) & (lz > 0.05) & (lz < 0.5) & np.where(side, np.abs(lx) < hx - 0.12,
                                                                          np.abs(ly) < hy - 0.12)
        base[glass] = (0.07, 0.09, 0.12)
        emit[glass] = 0.22 * look.horizon * (0.6 + 0.8 * lz[glass, None])
    ped = kind == KIND_PEDESTRIAN
    if ped.any():
        pid = extra[ped]
        z = lz[ped]
        col = np.where((z < 0.85)[:, None], TROUSERS[pid % len(TROUSERS)],
                       np.where((z < 1.52)[:, None], SHIRTS[pid % len(SHIRTS)], SKIN[(pid // 3) % len(SKIN)]))
        hair = (z > 1.72)
        col[hair] = (0.08, 0.06, 0.05)
        base[ped] = col
    bar = kind == KIND_BARRIER
    if bar.any():
        stripe = (np.floor((ly[bar] + lz[bar] + 5.0) / 0.35).astype(np.int64) % 2) == 0
        base[np.nonzero(bar)[0][stripe]] = (0.9, 0.9, 0.88)
    head = (kind == KIND_HEAD)
    if head.any():
        face = head & ends & (sgn > 0)  # the face towards the approaching traffic
        if face.any():
            fi = np.nonzero(face)[0]
            zc = HEAD_SIZE[2] / 2
            slot = np.clip(np.round((zc - lz[fi]) / LAMP_SPACING).astype(np.int64) + 1, 0, 2)  # 0 top
            dzl = lz[fi] - (zc - (slot - 1) * LAMP_SPACING)
            inside = ly[fi] ** 2 + dzl ** 2 < LAMP_RADIUS ** 2
            fi, slot = fi[inside], slot[inside]
            on = extra[fi] == slot
            base[fi] = 0.0
            emit[fi] = np.where(on[:, None], LAMP_ON[slot], LAMP_OFF[slot])
