"""The ego frame that every sensor grid shares: x forward, y left, z up (right-handed, as the
world's x east / y north). BEV-like grids put the ego `behind` metres above the bottom edge."""

from __future__ import annotations

import numpy as np


def world_to_ego(points: np.ndarray, position: np.ndarray, heading: float) -> np.ndarray:
    """(..., 2) world points -> ego frame."""
    c, s = np.cos(heading), np.sin(heading)
    rel = np.asarray(points, dtype=np.float64) - position
    return np.stack([rel[..., 0] * c + rel[..., 1] * s, -rel[..., 0] * s + rel[..., 1] * c], axis=-1)


def grid_centres(size: int, resolution: float, behind: float) -> np.ndarray:
    """(size, size, 2) ego-frame centres of a grid whose row 0 is farthest ahead and column 0
    leftmost, with the ego `behind` metres above the bottom edge, centred laterally."""
    rows = (size - 0.5 - np.arange(size)) * resolution - behind  # forward x of each row
    cols = (size / 2 - 0.5 - np.arange(size)) * resolution  # left y of each column
    return np.stack(np.meshgrid(rows, cols, indexing="ij"), axis=-1)


def to_pixels(points_ego: np.ndarray, size: int, resolution: float, behind: float) -> np.ndarray:
    """(..., 2) ego points -> (..., 2) float (column, row) pixel coordinates of the same grid."""
    col = size / 2 - points_ego[..., 1] / resolution
    row = size - (points_ego[..., 0] + behind) / resolution
    return np.stack([col, row], axis=-1)
