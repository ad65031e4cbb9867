"""The front RGB camera: a vectorised ray caster over the town's ground raster and object boxes.

MILE's camera is 600 x 960 with a 100 degree horizontal field of view, 1.5 m behind the ego's
centre and 2 m up, cropped to 320 x 832 (`CameraConfig`). Each output pixel has a fixed ray in the
ego frame (computed once per config); the ground is flat (z = 0), so where each downward ray meets
the ground is fixed in the ego frame too, and a frame only rotates those points by the ego pose and
looks their class up in the ground raster (`benchmark.sensors.ground`). Vehicles, pedestrians,
static obstacles and traffic lights are boxes; every box is intersected (slab test) with the rays
of its screen bounding box only, and the nearest hit per pixel wins (a z-buffer).

Weathers (`benchmark.sim.weather`) set the sun (altitude, colour; boxes cast shadows on the ground
when the sun is out), the sky (gradient, cloud cover), ambient and direct light (faces are shaded
by their orientation to the sun), fog and haze that grow with depth, wet roads (darker, reflecting
the sky and the sun, with puddles), rain streaks and sensor noise. Streaks and noise are drawn from a generator
seeded by the world's seed and tick, so the same world state gives the same image bytes.

Frames: ego x forward, y left, z up (z = 0 on the ground); camera OpenCV style, x right, y down,
z forward. `extrinsics(cfg)` is camera -> ego; `intrinsics(cfg)` is the cropped image's K.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np

from benchmark.config import ConfigError, mile_crop
from benchmark.sensors.ground import Ground, ground_of

# Label codes of `render(world, labels=True)` (int32): 0 is sky or ground; a vehicle pixel holds
# the car's id (>= 1, the ego is not drawn); the others are a base plus an index.
LABEL_NONE = 0
LABEL_PEDESTRIAN = 1_000_000  # + pedestrian id (as the world's pedestrian collision actors)
LABEL_TRAFFIC_LIGHT = 2_000_000  # + index into traffic_light_poses(road_map), pole and head
LABEL_OBSTACLE = 3_000_000  # + index into world.obstacles (-1 - obstacle.id)

VIEW_DISTANCE = 80.0  # m: objects farther than this are not drawn
GROUND_DISTANCE = 120.0  # m: ground farther than this fades into the horizon haze
NEAR = 0.05  # m: nearest hit along a ray

CAR_HEIGHT = 1.5
PEDESTRIAN_SIZE = (0.5, 0.5, 1.8)
BARRIER_HEIGHT = 1.0
# Signal heads at twice a real signal's size (docs/deviations.md): at the small profile's
# resolution a 0.22 m lamp is about a pixel at 20 m. The pole is low enough that the red lamp
# stays in MILE's crop while the car waits at the stop line.
POLE_WIDTH, POLE_HEIGHT = 0.15, 2.4
HEAD_SIZE = (0.5, 0.7, 1.9)  # depth (along its facing), width, height; on top of the pole
LAMP_RADIUS = 0.25
LAMP_SPACING = 0.6
LIGHT_SETBACK = 1.5  # m from the incoming lanes' right edge, out onto the kerb strip
SUN_AZIMUTH = np.radians(200.0)  # world direction towards the sun, counter-clockwise from east

_CAR, _PED, _POLE, _HEAD, _BARRIER, _CABIN = range(6)
BODY_HEIGHT = 0.95  # a car is a body box up to here and a shorter, narrower cabin box above
_STATE = {"red": 0, "yellow": 1, "green": 2}
_EDGES = (np.array([0, 1, 2, 3, 4, 5, 6, 7, 0, 1, 2, 3]), np.array([1, 2, 3, 0, 5, 6, 7, 4, 4, 5, 6, 7]))
_ALL_PAIRS = tuple(np.array(v) for v in zip(*[(i, j) for i in range(8) for j in range(i + 1, 8)]))


@dataclass(frozen=True)
class CameraConfig:
    """Full image size, horizontal field of view (degrees), mount in the ego frame (x forward,
    y left, z up, no rotation) and the crop (left, top, right, bottom) of the full image."""

    height: int = 600
    width: int = 960
    fov: float = 100.0
    position: tuple[float, float, float] = (-1.5, 0.0, 2.0)
    crop: tuple[int, int, int, int] | None = (64, 138, 896, 458)

    def __post_init__(self) -> None:
        """Size, field of view and crop are one geometry: a crop outside the image (the paper's
        crop kept at a smaller size, say) would shift the intrinsics and render an empty frame."""
        if self.height < 1 or self.width < 1:
            raise ConfigError(f"sensors.camera: height and width must be positive, got {self.height} x {self.width}")
        if not 0 < self.fov < 180:
            raise ConfigError(f"sensors.camera.fov: degrees in (0, 180), got {self.fov}")
        if self.crop is not None:
            left, top, right, bottom = self.crop
            if not (0 <= left < right <= self.width and 0 <= top < bottom <= self.height):
                raise ConfigError(f"sensors.camera.crop: {list(self.crop)} (left, top, right, bottom) does not lie in the "
                                 f"{self.height} x {self.width} image; change height, width and crop together "
                                 f"(MILE's crop at {self.height} x {self.width}: {list(mile_crop(self.height, self.width))}), "
                                 "or crop: null")

    @classmethod
    def at_resolution(cls, height: int, width: int, **kwargs) -> "CameraConfig":
        """MILE's camera at another full size, its crop scaled with it (150 x 240 -> 80 x 208)."""
        return cls(height=height, width=width, crop=mile_crop(height, width), **kwargs)

    @property
    def shape(self) -> tuple[int, int]:
        """(height, width) of the output (cropped) image."""
        if self.crop is None:
            return self.height, self.width
        left, top, right, bottom = self.crop
        return bottom - top, right - left


def intrinsics(cfg: CameraConfig) -> np.ndarray:
    """K (3, 3) of the output image: pixel (u, v) has its centre at (u + 0.5, v + 0.5)."""
    f = (cfg.width / 2) / np.tan(np.radians(cfg.fov) / 2)
    left, top = (cfg.crop[0], cfg.crop[1]) if cfg.crop else (0, 0)
    return np.array([[f, 0.0, cfg.width / 2 - left], [0.0, f, cfg.height / 2 - top], [0.0, 0.0, 1.0]])


def extrinsics(cfg: CameraConfig) -> np.ndarray:
    """M (4, 4) camera -> ego: ego = M[:3, :3] @ cam + M[:3, 3] (camera x right, y down, z forward)."""
    m = np.eye(4)
    m[:3, :3] = [[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]]
    m[:3, 3] = cfg.position
    return m


def project(points: np.ndarray, cfg: CameraConfig, position: np.ndarray, heading: float
            ) -> tuple[np.ndarray, np.ndarray]:
    """World points (N, 3) -> (pixel coordinates (N, 2) as continuous (u, v), depth along the
    optical axis (N,)), for an ego at `position` (2,) with `heading`."""
    p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    c, s = np.cos(heading), np.sin(heading)
    rel = p[:, :2] - np.asarray(position, dtype=np.float64)
    ego = np.stack([rel[:, 0] * c + rel[:, 1] * s, -rel[:, 0] * s + rel[:, 1] * c, p[:, 2]], axis=1)
    m = extrinsics(cfg)
    cam = (ego - m[:3, 3]) @ m[:3, :3]  # R^T (p - t) for row vectors
    uvw = cam @ intrinsics(cfg).T
    return uvw[:, :2] / uvw[:, 2:3], cam[:, 2]


def pixel_rays(cfg: CameraConfig) -> np.ndarray:
    """(H, W, 3) unit ray directions in the ego frame through the output pixels' centres."""
    h, w = cfg.shape
    v, u = np.mgrid[0:h, 0:w]
    pix = np.stack([u + 0.5, v + 0.5, np.ones_like(u, dtype=np.float64)], axis=-1)
    d = pix @ np.linalg.inv(intrinsics(cfg)).T @ extrinsics(cfg)[:3, :3].T
    return d / np.linalg.norm(d, axis=-1, keepdims=True)


def traffic_light_poses(road_map) -> list[tuple[str, str, np.ndarray, float]]:
    """(junction, arm, position (2,), facing heading) of every signalised arm's light: on the kerb
    strip to the right of the incoming lanes at the stop line; `facing` is the direction the lamps
    face, out of the junction along the arm (towards the approaching traffic, which drives along -u)."""
    out = []
    for j, arms in road_map.arms.items():
        for nb, arm in arms.items():
            if arm.signal_group is None or arm.stop_line is None:
                continue
            right = np.array([-arm.u[1], arm.u[0]])  # right of the incoming direction -u
            out.append((j, nb, arm.stop_line[0] + LIGHT_SETBACK * right, float(np.arctan2(arm.u[1], arm.u[0]))))
    return out


def car_boxes(position, heading: float, length: float, width: float
              ) -> list[tuple[float, float, float, float, float, float, int]]:
    """The two boxes a car is drawn as, (centre x, centre y, half length, half width, z bottom,
    z top, kind), both along `heading`: the body (the full footprint, up to BODY_HEIGHT) and the
    cabin (from 0.6 m behind the front of the bonnet to 0.6 m before the rear, up to CAR_HEIGHT)."""
    x, y = float(position[0]), float(position[1])
    c, s = np.cos(heading), np.sin(heading)
    hx, hy = length / 2, width / 2
    front, back = hx - 0.3 * length, -hx + 0.12 * length  # cabin extent along the car
    mid, half = (front + back) / 2, (front - back) / 2
    return [(x, y, hx, hy, 0.0, BODY_HEIGHT, _CAR),
            (x + mid * c, y + mid * s, half, hy - 0.08, BODY_HEIGHT, CAR_HEIGHT, _CABIN)]


# ---------------------------------------------------------------- appearance
def _lerp(a, b, t):
    return np.asarray(a, np.float32) * (1 - t) + np.asarray(b, np.float32) * t


def _smoothstep(e0, e1, x):
    t = np.clip((x - e0) / (e1 - e0), 0.0, 1.0)
    return t * t * (3 - 2 * t)


@dataclass
class _Look:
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
_WETTABLE = np.array([c in (Ground.ROAD, Ground.KERB, Ground.LANE_DASHED, Ground.LANE_CENTRE, Ground.CROSSWALK,
                            Ground.STOP_LINE, Ground.SIDEWALK) for c in Ground], np.float32)


@lru_cache(maxsize=32)
def _look(weather) -> _Look:
    alt = np.radians(weather.sun_altitude)
    sun = np.array([np.cos(alt) * np.cos(SUN_AZIMUTH), np.cos(alt) * np.sin(SUN_AZIMUTH), np.sin(alt)])
    warm = float(np.clip(1 - (weather.sun_altitude - 5) / 40, 0, 1))
    cloud = weather.cloudiness / 100
    rain = weather.precipitation / 100
    wet = weather.wetness / 100
    fog = weather.fog_density / 100
    sun_colour = _lerp((1.0, 0.97, 0.90), (1.0, 0.52, 0.24), warm)
    overcast = _lerp((0.62, 0.64, 0.67), (0.56, 0.50, 0.50), warm) * (1 - 0.35 * rain)
    k = min(1.0, cloud ** 0.8 * 0.95)
    zenith = _lerp(_lerp((0.22, 0.45, 0.85), (0.21, 0.30, 0.56), warm), overcast * 0.92, k)
    horizon = _lerp(_lerp((0.70, 0.82, 0.95), (1.00, 0.60, 0.32), warm), overcast, k)
    clear = 1 - 0.92 * cloud
    direct = sun_colour * (0.85 * clear * (1 - 0.3 * rain))
    amb_strength = (0.42 + 0.05 * warm) * (1 - 0.25 * rain) * (1 + 0.25 * cloud)
    ambient = amb_strength * _lerp((1.0, 1.0, 1.0), horizon / max(horizon.max(), 1e-3), 0.35)
    cloud_colour = _lerp((0.96, 0.96, 0.97), (1.0, 0.78, 0.62), 0.7 * warm) * (0.95 - 0.35 * cloud - 0.2 * rain)
    look = _Look(sun=sun, sun_colour=sun_colour, ambient=ambient.astype(np.float32), direct=direct.astype(np.float32),
                 zenith=zenith, horizon=horizon, glow=(0.15 + 0.55 * warm) * (1 - 0.85 * cloud),
                 disc=3.0 * max(0.0, 1 - 1.4 * cloud), cloud=cloud, cloud_colour=cloud_colour,
                 beta=0.0007 + 0.020 * fog + 0.012 * rain, wet=wet, rain=rain, noise=1.8 + 3.0 * rain)
    albedo = np.array([_ALBEDO[c] for c in Ground], np.float32)
    albedo *= (1 - (0.6 * wet) * _WETTABLE)[:, None]  # wet surfaces are darker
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
def _textures() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Flat textures: per-pixel grain (256 x 256, uniform -0.5..0.5) and the smooth noise
    upsampled bilinearly to 1024 x 1024 (so that a nearest lookup is as smooth as bilinear), as
    float and quantised to uint8 (for per-weather lookup tables)."""
    from scipy.ndimage import zoom

    grain = np.random.default_rng(777).uniform(-0.5, 0.5, 256 * 256).astype(np.float32)
    smooth = zoom(_noise_texture(), 4, order=1, mode="grid-wrap", grid_mode=True).astype(np.float32).reshape(-1)
    return grain, smooth, np.clip(np.round(smooth * 255), 0, 255).astype(np.uint8)


_SHIRTS = np.array([(0.70, 0.12, 0.12), (0.15, 0.30, 0.65), (0.85, 0.75, 0.20), (0.20, 0.55, 0.25),
                    (0.85, 0.85, 0.85), (0.45, 0.20, 0.55), (0.90, 0.45, 0.10), (0.12, 0.12, 0.14)], np.float32)
_TROUSERS = np.array([(0.10, 0.12, 0.25), (0.20, 0.20, 0.20), (0.40, 0.32, 0.22), (0.55, 0.55, 0.58)], np.float32)
_SKIN = np.array([(0.85, 0.68, 0.55), (0.60, 0.42, 0.30), (0.38, 0.25, 0.18)], np.float32)
_LAMP_ON = np.array([(1.6, 0.12, 0.08), (1.6, 1.05, 0.10), (0.15, 1.5, 0.45)], np.float32)
_LAMP_OFF = np.array([(0.16, 0.04, 0.04), (0.16, 0.13, 0.03), (0.03, 0.14, 0.06)], np.float32)


# ---------------------------------------------------------------- renderer
class CameraRenderer:
    """Renders `world` through the camera of `cfg`; the ground raster is the town's (cached)."""

    def __init__(self, road_map, cfg: CameraConfig | None = None, ground=None) -> None:
        self.cfg = cfg = cfg or CameraConfig()
        self.road_map = road_map
        self.ground = ground if ground is not None else ground_of(road_map)
        self.shape = cfg.shape
        h, w = self.shape
        self.K = intrinsics(cfg)
        self.M = extrinsics(cfg)
        self.cam = np.asarray(cfg.position, np.float64)
        d = pixel_rays(cfg).reshape(-1, 3)
        self.rays = d.astype(np.float32)  # (N, 3) ego frame
        # No pitch or roll: a ray's height depends on its row only, so the rows below the horizon
        # (the ground) are one contiguous tail of the flat pixel array and the sky its head.
        dz = d[:, 2]
        self.n_sky = n = int(np.count_nonzero(dz >= -1e-6))
        assert not (dz[n:] >= -1e-6).any()
        t = np.minimum(-self.cam[2] / np.minimum(dz[n:], -1e-6), 1e5)
        gp = self.cam + d[n:] * t[:, None]
        self.g_x = gp[:, 0].astype(np.float32)
        self.g_y = gp[:, 1].astype(np.float32)
        self.g_t = t.astype(np.float32)
        self.g_fresnel = (0.02 + 0.98 * (1 + dz[n:]) ** 5).astype(np.float32)  # Schlick, water
        self.g_fade = _smoothstep(0.7 * GROUND_DISTANCE, GROUND_DISTANCE, self.g_t).astype(np.float32)
        self.sky_el = (np.clip(dz[:n], 0.0, 1.0) ** 0.5).astype(np.float32)
        self.n_cloud = nc = int(np.count_nonzero(dz > 0.01))
        dist = 1000.0 / dz[:nc]  # to the cloud layer, 1 km up; offsets in fine texels (60 m per base texel)
        self.c_px = (d[:nc, 0] * dist * (4 / 60.0)).astype(np.float32)
        self.c_py = (d[:nc, 1] * dist * (4 / 60.0)).astype(np.float32)
        self.c_fade = _smoothstep(0.01, 0.12, dz[:nc]).astype(np.float32)
        rng = np.random.default_rng(2024)
        self.noise_tile = rng.standard_normal((3, h + 16, w + 16)).astype(np.float32)
        self._looks: dict = {}
        self._lights = self._light_boxes(road_map)

    # ------------------------------------------------------------ static boxes
    def _light_boxes(self, road_map) -> dict[str, np.ndarray]:
        poses = traffic_light_poses(road_map)
        self.light_poses = poses
        n = len(poses)
        pos = np.array([p[2] for p in poses]).reshape(n, 2)
        yaw = np.array([p[3] for p in poses])
        d, wd, ht = HEAD_SIZE
        return {"pos": pos, "yaw": yaw,
                "pole": np.array([POLE_WIDTH / 2, POLE_WIDTH / 2, 0.0, POLE_HEIGHT]),
                "head": np.array([d / 2, wd / 2, POLE_HEIGHT, POLE_HEIGHT + ht])}

    def _weather_arrays(self, weather) -> tuple[_Look, dict]:
        """What depends on the weather and the config only, computed once per pair. Colours are
        planar, (3, pixels): numpy broadcasts a per-pixel factor over long rows much faster."""
        if weather not in self._looks:
            if len(self._looks) >= 4:  # about 11 MB each at 320 x 832: keep the last few
                self._looks.pop(next(iter(self._looks)))
            look = _look(weather)
            n = self.n_sky
            haze = float(1 - np.exp(-look.beta * 600))
            hz = haze * (1 - self.sky_el)
            grad = _lerp(look.horizon[:, None], look.zenith[:, None], self.sky_el[None])
            fog = np.maximum(1 - np.exp(-look.beta * self.g_t), self.g_fade).astype(np.float32)
            dz = self.rays[n:, 2]
            q = np.arange(256) / 255.0  # the smooth noise, quantised
            up = np.sqrt(np.clip(-dz, 0, 1))[None]
            self._looks[weather] = (look, {
                "sky": (grad * (1 - hz) + look.horizon[:, None] * hz).astype(np.float32),
                "sky_disc": (look.disc * (1 - hz)).astype(np.float32),
                "keep": (1 - fog).astype(np.float32),
                "fog": fog,
                "fog_h": (fog[None] * look.horizon[:, None]).astype(np.float32),
                "refl_sky": (_lerp(look.horizon[:, None], look.zenith[:, None], up) *
                             (0.85 - 0.3 * look.rain)).astype(np.float32),
                "refl_a": (0.4 * look.wet * np.minimum(2 * self.g_fresnel + 0.1, 1)).astype(np.float32),
                "refl_b": (0.9 * self.g_fresnel).astype(np.float32),
                "palette": np.ascontiguousarray(
                    (look.albedo * (look.ambient + look.direct * max(float(look.sun[2]), 0.0))).T, np.float32),
                "shadow": (np.ascontiguousarray((look.albedo * look.ambient).T, np.float32)
                           if float(look.direct.max()) * look.sun[2] > 0.08 and look.sun[2] > 0.05 else None),
                "noise": (self.noise_tile * np.float32(look.noise / 255.0)),
                "cloud_cover": _smoothstep(1 - look.cloud - 0.12, 1 - look.cloud + 0.18, q).astype(np.float32),
                "cloud_shade": np.ascontiguousarray(((0.85 + 0.15 * q)[:, None] * look.cloud_colour).T, np.float32),
                "puddle": _smoothstep(1 - 0.35 * look.wet, 1.02 - 0.35 * look.wet, q).astype(np.float32),
            })
        return self._looks[weather]

    # ------------------------------------------------------------ frame
    def render(self, world, labels: bool = False):
        """(H, W, 3) uint8 image; with `labels`, also the (H, W) int32 label map (LABEL_* codes)."""
        h, w = self.shape
        look, pre = self._weather_arrays(world.weather)
        ex, ey = (float(v) for v in world.ego.position)
        heading = float(world.ego.heading)
        c, s = np.cos(heading), np.sin(heading)
        c32, s32 = np.float32(c), np.float32(s)
        sun_e = np.array([look.sun[0] * c + look.sun[1] * s, -look.sun[0] * s + look.sun[1] * c, look.sun[2]],
                         np.float32)
        sc = look.sun_colour[:, None]
        cos_sun = self.rays @ sun_e  # (N,)
        halo = np.exp((cos_sun - 1) * np.float32(6.0)) * np.float32(look.glow)  # sun halo, sky and haze
        n = self.n_sky
        img = np.empty((3, h * w), np.float32)
        grain_tex, smooth, smooth_u8 = _textures()
        # Sky: gradient with haze, sun halo and disc, clouds.
        sky = img[:, :n]
        np.multiply(sc, halo[:n] + pre["sky_disc"] * (cos_sun[:n] > 0.99985), out=sky)
        sky += pre["sky"]
        if look.cloud > 0.0 and self.n_cloud:
            nc = self.n_cloud
            drift = getattr(world, "time", 0.0) * 0.05
            i = (self.c_px * c32 - self.c_py * s32 + np.float32((ex / 60.0 + drift) * 4)).astype(np.int64) & 1023
            j = (self.c_px * s32 + self.c_py * c32 + np.float32(ey / 60.0 * 4)).astype(np.int64) & 1023
            q = smooth_u8[(j << 10) | i].astype(np.intp)
            cov = pre["cloud_cover"][q] * self.c_fade
            cs = sky[:, :nc]
            cs += (np.take(pre["cloud_shade"], q, axis=1) - cs) * cov
        # Ground.
        g = img[:, n:]
        wx = self.g_x * c32 - self.g_y * s32 + np.float32(ex)
        wy = self.g_x * s32 + self.g_y * c32 + np.float32(ey)
        gr = self.ground
        row, col = gr.pixel_of(wx, wy)
        cls = gr.lookup(row, col).astype(np.intp)
        bright = grain_tex[((row & 255) << 8) | (col & 255)] * look.grain[cls]
        bright += np.float32(1.0)
        offroad = np.nonzero(cls == Ground.OFFROAD)[0]
        if len(offroad):
            ro, co = row[offroad], col[offroad]
            bright[offroad] += np.float32(0.35) * (smooth[(((ro >> 2) & 1023) << 10) | ((co >> 2) & 1023)] -
                                                   np.float32(0.5))
        np.multiply(np.take(pre["palette"], cls, axis=1), bright, out=g)
        boxes = self._boxes(world, c, s, ex, ey, heading)
        if boxes is not None and pre["shadow"] is not None:
            shade = self._shadows(boxes, sun_e)
            if len(shade):
                g[:, shade] = np.take(pre["shadow"], cls[shade], axis=1) * bright[shade]
        if look.wet > 0:
            puddle = pre["puddle"][smooth_u8[((row & 1023) << 10) | (col & 1023)].astype(np.intp)]
            refl = _WETTABLE[cls] * (pre["refl_a"] + pre["refl_b"] * puddle)
            mirror = np.array([sun_e[0], sun_e[1], -sun_e[2]], np.float32)
            ms = self.rays[n:] @ mirror - np.float32(1)
            glint = np.exp(ms * np.float32(6.0)) * np.float32(look.glow * 1.5)
            if look.disc > 0:
                glint += np.exp(ms * np.float32(400.0)) * np.float32(look.disc * 0.6)
            g *= 1 - refl
            g += (pre["refl_sky"] + sc * glint) * refl
        g *= pre["keep"]
        g += pre["fog_h"]
        g += sc * (pre["fog"] * halo[n:])
        # Objects.
        label = np.zeros(h * w, np.int32) if labels else None
        self._objects(boxes, img, label, look, sun_e, halo)
        # Rain and sensor noise (deterministic from the world's seed and tick).
        ticks = getattr(world, "ticks", None)
        ticks = int(round(getattr(world, "time", 0.0) * 1000)) if ticks is None else int(ticks)
        rng = np.random.default_rng([int(getattr(world, "seed", 0)) & 0xFFFFFFFF, ticks & 0xFFFFFFFF])
        if look.rain > 0:
            self._rain(img, look, rng)
        oy, ox = rng.integers(0, 16, size=2)
        img = img.reshape(3, h, w)
        img += pre["noise"][:, oy:oy + h, ox:ox + w]
        np.clip(img, 0.0, 1.0, out=img)
        img *= np.float32(255.0)
        out = np.ascontiguousarray(img.astype(np.uint8).transpose(1, 2, 0))
        if labels:
            return out, label.reshape(h, w)
        return out

    def _rain(self, img: np.ndarray, look: _Look, rng: np.random.Generator) -> None:
        """Thin bright streaks, slanted, a tenth of the image high (img is (3, N) planar)."""
        h, w = self.shape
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

    # ------------------------------------------------------------ boxes
    def _gather(self, world, ex: float, ey: float) -> dict[str, np.ndarray] | None:
        """Every box near enough: position (M, 2), yaw, half sizes, z range, kind, label, colour, state."""
        rows = []  # x, y, yaw, hx, hy, z0, z1, kind, label, r, g, b, extra
        lim2 = (VIEW_DISTANCE + 5.0) ** 2
        for car in world.cars:
            x, y = car.position
            if (x - ex) ** 2 + (y - ey) ** 2 > lim2:
                continue
            r, g, b = car.color
            for bx, by, hx, hy, z0, z1, kind in car_boxes(car.position, car.heading, car.LENGTH, car.WIDTH):
                rows.append((bx, by, car.heading, hx, hy, z0, z1, kind, car.id, r / 255, g / 255, b / 255, 0))
        for p in world.crowd.people:
            x, y = p.position
            if (x - ex) ** 2 + (y - ey) ** 2 > lim2:
                continue
            rows.append((x, y, 0.0, PEDESTRIAN_SIZE[0] / 2, PEDESTRIAN_SIZE[1] / 2, 0.0, PEDESTRIAN_SIZE[2], _PED,
                         LABEL_PEDESTRIAN + p.id, 0, 0, 0, p.id))
        for i, o in enumerate(getattr(world, "obstacles", ())):
            x, y = o.position
            if (x - ex) ** 2 + (y - ey) ** 2 > lim2:
                continue
            if o.kind == "barrier":
                rows.append((x, y, o.heading, o.length / 2, o.width / 2, 0.0, BARRIER_HEIGHT, _BARRIER,
                             LABEL_OBSTACLE + i, 0.9, 0.4, 0.05, 0))
            else:
                for bx, by, hx, hy, z0, z1, kind in car_boxes(o.position, o.heading, o.length, o.width):
                    rows.append((bx, by, o.heading, hx, hy, z0, z1, kind, LABEL_OBSTACLE + i, 0.45, 0.47, 0.50, 0))
        L = self._lights
        if len(L["pos"]):
            d2 = ((L["pos"] - (ex, ey)) ** 2).sum(axis=1)
            signals = getattr(world, "signals", None)
            for k in np.nonzero(d2 < lim2)[0]:
                j, nb, (x, y), yaw = self.light_poses[k]
                state = signals.state(j, nb) if signals is not None else None
                code = _STATE.get(state, -1)
                hp, hh = L["pole"], L["head"]
                code_k = LABEL_TRAFFIC_LIGHT + int(k)
                rows.append((x, y, yaw, hp[0], hp[1], hp[2], hp[3], _POLE, code_k, 0.28, 0.28, 0.30, 0))
                rows.append((x, y, yaw, hh[0], hh[1], hh[2], hh[3], _HEAD, code_k, 0.12, 0.12, 0.11, code))
        if not rows:
            return None
        a = np.array(rows, np.float64)
        return {"x": a[:, 0], "y": a[:, 1], "yaw": a[:, 2], "hx": a[:, 3], "hy": a[:, 4], "z0": a[:, 5],
                "z1": a[:, 6], "kind": a[:, 7].astype(np.int64), "label": a[:, 8].astype(np.int64),
                "colour": a[:, 9:12].astype(np.float32), "extra": a[:, 12].astype(np.int64)}

    def _boxes(self, world, c: float, s: float, ex: float, ey: float, heading: float) -> dict | None:
        """The boxes near enough, in the ego frame: centre bx, by, yaw (cos, sin), half sizes, z range."""
        b = self._gather(world, ex, ey)
        if b is None:
            return None
        rx, ry = b["x"] - ex, b["y"] - ey
        b["bx"], b["by"] = rx * c + ry * s, -rx * s + ry * c
        yaw = b["yaw"] - heading
        b["cos"], b["sin"] = np.cos(yaw), np.sin(yaw)
        return b

    def _screen_bounds(self, X, Y, Z, pairs) -> tuple[np.ndarray, ...]:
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

    def _windows(self, c0, c1, r0, r1, ok) -> tuple[np.ndarray, np.ndarray]:
        """(box index, flat pixel index) of every pixel of every box's window."""
        w = self.shape[1]
        bw = c1 - c0
        size = np.where(ok, bw * (r1 - r0), 0)
        obj = np.repeat(np.arange(len(size)), size)
        start = np.cumsum(size) - size
        k = np.arange(int(size.sum())) - start[obj]
        return obj, (r0[obj] + k // bw[obj]) * w + c0[obj] + k % bw[obj]

    @staticmethod
    def _corners(bx, by, cy_, sy_, hx, hy, z0, z1) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(m, 8) ego-frame corners of boxes: 0-3 at the bottom, 4-7 above them."""
        sx = np.array([1, 1, -1, -1, 1, 1, -1, -1], np.float64)
        sy = np.array([1, -1, -1, 1, 1, -1, -1, 1], np.float64)
        top = np.array([0, 0, 0, 0, 1, 1, 1, 1], bool)
        lx, ly = sx[None] * hx[:, None], sy[None] * hy[:, None]
        px = bx[:, None] + lx * cy_[:, None] - ly * sy_[:, None]
        py = by[:, None] + lx * sy_[:, None] + ly * cy_[:, None]
        pz = np.where(top[None], z1[:, None], z0[:, None])
        return px, py, pz

    def _shadows(self, b: dict, sun_e: np.ndarray) -> np.ndarray:
        """Ground pixels (indices into the ground part) from which the sun is hidden by a box."""
        cam = self.cam
        n = self.n_sky
        sx, sy, sz = (float(v) for v in sun_e)
        px, py, pz = self._corners(b["bx"], b["by"], b["cos"], b["sin"], b["hx"], b["hy"], b["z0"], b["z1"])
        # The shadow prism on the ground: footprint and the top corners cast along -sun.
        gx = np.concatenate([px[:, :4], px[:, 4:] - pz[:, 4:] * sx / sz], axis=1)
        gy = np.concatenate([py[:, :4], py[:, 4:] - pz[:, 4:] * sy / sz], axis=1)
        near = (np.hypot(gx - cam[0], gy - cam[1]).min(axis=1) < VIEW_DISTANCE) & ((gx > cam[0]).any(axis=1))
        if not near.any():
            return np.zeros(0, np.int64)
        sel = np.nonzero(near)[0]
        X, Y, Z = -(gy[sel] - cam[1]), np.full((len(sel), 8), cam[2]), gx[sel] - cam[0]
        c0, c1, r0, r1, ok = self._screen_bounds(X, Y, Z, _ALL_PAIRS)
        r0 = np.maximum(r0, n // self.shape[1])  # ground rows only
        ok &= r1 > r0
        if not ok.any():
            return np.zeros(0, np.int64)
        obj, pix = self._windows(c0, c1, r0, r1, ok)
        gi = pix - n
        keep = gi >= 0
        obj, gi = obj[keep], gi[keep]
        bi = sel[obj]
        co, so = b["cos"][bi].astype(np.float32), b["sin"][bi].astype(np.float32)
        rx = self.g_x[gi] - b["bx"][bi].astype(np.float32)
        ry = self.g_y[gi] - b["by"][bi].astype(np.float32)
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

    def _objects(self, b, img, label, look, sun_e, halo) -> None:
        if b is None:
            return
        cam = self.cam
        bx, by, cy_, sy_ = b["bx"], b["by"], b["cos"], b["sin"]
        hx, hy, z0, z1 = b["hx"], b["hy"], b["z0"], b["z1"]
        reach = np.hypot(hx, hy)
        keep = (bx + reach > cam[0]) & (np.hypot(bx - cam[0], by - cam[1]) < VIEW_DISTANCE + reach)
        if not keep.any():
            return
        sel = np.nonzero(keep)[0]
        bx, by, cy_, sy_, hx, hy, z0, z1 = (v[sel] for v in (bx, by, cy_, sy_, hx, hy, z0, z1))
        # Corners in the camera frame (x right = -y_ego, y down = -z_ego, z forward = x_ego).
        px, py, pz = self._corners(bx, by, cy_, sy_, hx, hy, z0, z1)
        X, Y, Z = -(py - cam[1]), -(pz - cam[2]), px - cam[0]  # (m, 8)
        c0, c1, r0, r1, ok = self._screen_bounds(X, Y, Z, _EDGES)
        if not ok.any():
            return
        obj, pix = self._windows(c0, c1, r0, r1, ok)
        near = NEAR
        # Slab test in each box's frame.
        d = np.take(self.rays, pix, axis=0)
        co, so = cy_[obj].astype(np.float32), sy_[obj].astype(np.float32)
        dx = co * d[:, 0] + so * d[:, 1]
        dy = -so * d[:, 0] + co * d[:, 1]
        dz = d[:, 2]
        ox_all = (cam[0] - bx) * cy_ + (cam[1] - by) * sy_
        oy_all = -(cam[0] - bx) * sy_ + (cam[1] - by) * cy_
        ox, oy = ox_all[obj].astype(np.float32), oy_all[obj].astype(np.float32)
        oz = np.float32(cam[2])
        tiny = np.float32(1e-9)
        with np.errstate(divide="ignore", invalid="ignore"):
            ix = 1 / np.where(np.abs(dx) < tiny, tiny, dx)
            iy = 1 / np.where(np.abs(dy) < tiny, tiny, dy)
            iz = 1 / np.where(np.abs(dz) < tiny, tiny, dz)
            hxo, hyo = hx[obj].astype(np.float32), hy[obj].astype(np.float32)
            tx1, tx2 = (-hxo - ox) * ix, (hxo - ox) * ix
            ty1, ty2 = (-hyo - oy) * iy, (hyo - oy) * iy
            tz1, tz2 = (z0[obj].astype(np.float32) - oz) * iz, (z1[obj].astype(np.float32) - oz) * iz
        nx, ny, nz = np.minimum(tx1, tx2), np.minimum(ty1, ty2), np.minimum(tz1, tz2)
        tnear = np.maximum(np.maximum(nx, ny), nz)
        tfar = np.minimum(np.minimum(np.maximum(tx1, tx2), np.maximum(ty1, ty2)), np.maximum(tz1, tz2))
        hit = (tnear <= tfar) & (tnear > near)
        if not hit.any():
            return
        hi = np.nonzero(hit)[0]
        t = tnear[hi]
        p = pix[hi]
        order = np.lexsort((t, p))
        first = np.ones(len(order), bool)
        first[1:] = p[order][1:] != p[order][:-1]
        win = hi[order[first]]
        t = tnear[win]
        p = pix[win]
        o = obj[win]
        # Face hit: the axis whose entry time is the latest.
        axis = np.where(nx[win] >= ny[win], np.where(nx[win] >= nz[win], 0, 2), np.where(ny[win] >= nz[win], 1, 2))
        lxh = ox[win] + t * dx[win]
        lyh = oy[win] + t * dy[win]
        lzh = oz + t * dz[win]
        sgn = np.where(axis == 0, -np.sign(dx[win]), np.where(axis == 1, -np.sign(dy[win]), -np.sign(dz[win])))
        # Face normal in the ego frame.
        cyo, syo = cy_[o].astype(np.float32), sy_[o].astype(np.float32)
        nxe = np.where(axis == 0, cyo, np.where(axis == 1, -syo, 0.0)) * sgn
        nye = np.where(axis == 0, syo, np.where(axis == 1, cyo, 0.0)) * sgn
        nze = np.where(axis == 2, sgn, 0.0)
        lam = np.maximum(nxe * sun_e[0] + nye * sun_e[1] + nze * sun_e[2], 0.0).astype(np.float32)
        amb = np.where(axis == 2, 1.0, 0.8).astype(np.float32)
        light = look.ambient * amb[:, None] + look.direct * lam[:, None]
        kind = b["kind"][sel][o]
        base = np.take(b["colour"], sel[o], axis=0) * np.float32(0.85)
        emit = np.zeros_like(base)
        hxw, hyw = hx[o].astype(np.float32), hy[o].astype(np.float32)
        z0w = z0[o].astype(np.float32)
        self._texture(kind, b["extra"][sel][o], axis, sgn, lxh, lyh, lzh - z0w, hxw, hyw, base, emit, look, light)
        colour = base * light + emit
        fog = (1 - np.exp(-look.beta * t))[:, None]
        haze = look.horizon + halo[p][:, None] * look.sun_colour
        img[:, p] = (colour * (1 - fog) + haze * fog).T
        if label is not None:
            label[p] = b["label"][sel][o]

    def _texture(self, kind, extra, axis, sgn, lx, ly, lz, hx, hy, base, emit, look, light) -> None:
        """Windows, lights, wheels on cars; clothes on pedestrians; lamps on light heads; stripes."""
        car = kind == _CAR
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
        cab = kind == _CABIN
        if cab.any():
            # Glass all round below the roof, between pillars 0.12 m wide.
            glass = cab & (side | ends) & (lz > 0.05) & (lz < 0.5) & np.where(side, np.abs(lx) < hx - 0.12,
                                                                              np.abs(ly) < hy - 0.12)
            base[glass] = (0.07, 0.09, 0.12)
            emit[glass] = 0.22 * look.horizon * (0.6 + 0.8 * lz[glass, None])
        ped = kind == _PED
        if ped.any():
            pid = extra[ped]
            z = lz[ped]
            col = np.where((z < 0.85)[:, None], _TROUSERS[pid % len(_TROUSERS)],
                           np.where((z < 1.52)[:, None], _SHIRTS[pid % len(_SHIRTS)], _SKIN[(pid // 3) % len(_SKIN)]))
            hair = (z > 1.72)
            col[hair] = (0.08, 0.06, 0.05)
            base[ped] = col
        bar = kind == _BARRIER
        if bar.any():
            stripe = (np.floor((ly[bar] + lz[bar] + 5.0) / 0.35).astype(np.int64) % 2) == 0
            base[np.nonzero(bar)[0][stripe]] = (0.9, 0.9, 0.88)
        head = (kind == _HEAD)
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
                emit[fi] = np.where(on[:, None], _LAMP_ON[slot], _LAMP_OFF[slot])


