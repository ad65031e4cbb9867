"""The camera's geometry: its config (full size, field of view, mount, MILE's crop), the cropped
image's intrinsics K, the extrinsics M (camera -> ego) and the rays of the output pixels.

Frames: ego x forward, y left, z up (z = 0 on the ground); camera OpenCV style, x right, y down,
z forward."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from benchmark.typed import ConfigError


def mile_crop(height: int, width: int) -> tuple[int, int, int, int]:
    """MILE's crop (64, 138, 896, 458) of its 600 x 960 image (left, top, right, bottom), scaled
    to another full size. The sensors configs derive their crop with it, `${mile_crop:${.height},${.width}}`
    (benchmark.config registers it), so that a new height and width (Table 4's resolutions) bring their crop along."""
    sy, sx = height / 600, width / 960
    return int(64 * sx), int(138 * sy), int(896 * sx), int(458 * sy)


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
