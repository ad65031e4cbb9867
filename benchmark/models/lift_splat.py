"""Lift image features to 3D with a depth distribution and sum-pool them onto the BEV grid.

Each stride-8 feature pixel is lifted along its ray, x(d) = M (d K^-1 [u, v, 1]), at D depth
bins, weighted by its depth probabilities (only the top-k bins), and the features falling in a
BEV cell are summed (Lift-Splat-Shoot). With MILE's camera (no rotation, one height bin) a
pixel's BEV cell depends only on its column and depth, so the rows are contracted first and
only D x W points are splatted: exact, and several times faster than splatting every pixel.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch
from torch import nn



@dataclass(frozen=True)
class LiftConfig:
    depth_min: float = 1.0
    depth_max: float = 37.0
    depth_bins: int = 37
    top_k: int = 10
    grid: int = 48  # BEV cells per side of the lifting grid
    resolution: float = 0.8  # m per cell
    behind: float = 6.4  # m of grid behind the ego


def depth_values(cfg: LiftConfig) -> np.ndarray:
    return np.linspace(cfg.depth_min, cfg.depth_max, cfg.depth_bins)


def depth_bin(cfg: LiftConfig, depth: torch.Tensor) -> torch.Tensor:
    """Depths (...) in m along the optical axis -> the index (...) long of the nearest bin of
    `depth_values`, the target of the optional depth loss. Depths beyond the range, the sky's inf
    included, take the far bin rather than being ignored: its points lie outside the lifting grid
    on every profile (MILE's range ends past the grid's front edge), so the head learns to send
    what is too far to place off the BEV instead of smearing it over the near cells."""
    step = (cfg.depth_max - cfg.depth_min) / max(cfg.depth_bins - 1, 1)
    index = torch.round((depth.float() - cfg.depth_min) / step)
    return index.clamp(0, cfg.depth_bins - 1).long()


def lift_points(cfg: LiftConfig, K: np.ndarray, M: np.ndarray, feature_shape: tuple[int, int],
                stride: int) -> np.ndarray:
    """(D, Hf, Wf, 3) ego-frame points of every feature pixel at every depth bin."""
    hf, wf = feature_shape
    v, u = np.meshgrid((np.arange(hf) + 0.5) * stride, (np.arange(wf) + 0.5) * stride, indexing="ij")
    rays = np.stack([u, v, np.ones_like(u)], axis=-1) @ np.linalg.inv(K).T  # (Hf, Wf, 3), z_cam = 1
    d = depth_values(cfg)[:, None, None, None]
    cam = d * rays[None]  # (D, Hf, Wf, 3)
    return cam @ M[:3, :3].T + M[:3, 3]


def cell_index(cfg: LiftConfig, points: np.ndarray) -> np.ndarray:
    """Flat BEV cell (row * grid + col) of ego points (..., 3), -1 outside the grid."""
    row = np.floor(cfg.grid - (points[..., 0] + cfg.behind) / cfg.resolution).astype(np.int64)
    col = np.floor(cfg.grid / 2 - points[..., 1] / cfg.resolution).astype(np.int64)
    inside = (row >= 0) & (row < cfg.grid) & (col >= 0) & (col < cfg.grid)
    return np.where(inside, row * cfg.grid + col, -1)


class LiftSplat(nn.Module):
    def __init__(self, cfg: LiftConfig, K: np.ndarray, M: np.ndarray, feature_shape: tuple[int, int],
                 stride: int = 8) -> None:
        super().__init__()
        self.cfg = cfg
        points = lift_points(cfg, K, M, feature_shape, stride)  # (D, Hf, Wf, 3)
        if not np.allclose(points[:, :1, :, :2], points[:, :, :, :2]):
            raise ValueError("the fast splat needs a camera without pitch or roll (cells must not depend on rows)")
        index = cell_index(cfg, points[:, 0])  # (D, Wf): the same for every row
        self.register_buffer("index", torch.from_numpy(index.reshape(-1)), persistent=False)
        self.register_buffer("valid", torch.from_numpy(index.reshape(-1) >= 0), persistent=False)

    def forward(self, features: torch.Tensor, depth: torch.Tensor) -> torch.Tensor:
        """features (B, C, Hf, Wf), depth probabilities (B, D, Hf, Wf) -> BEV (B, C, G, G)."""
        cfg = self.cfg
        with torch.autocast(features.device.type, enabled=False):  # sums in bf16 lose precision
            features, depth = features.float(), depth.float()
            top = depth.topk(cfg.top_k, dim=1).indices  # (B, k, Hf, Wf)
            mask = torch.zeros_like(depth).scatter_(1, top, 1.0)
            weights = depth * mask  # (B, D, Hf, Wf)
            columns = torch.einsum("bchw,bdhw->bcdw", features, weights)  # (B, C, D, Wf): rows summed
            b, c = columns.shape[:2]
            columns = columns.reshape(b, c, -1)[:, :, self.valid]  # (B, C, P) points inside the grid
            bev = features.new_zeros(b, c, cfg.grid * cfg.grid)
            bev.index_add_(2, self.index[self.valid], columns)
        return bev.view(b, c, cfg.grid, cfg.grid)


def splat_reference(cfg: LiftConfig, K: np.ndarray, M: np.ndarray, features: torch.Tensor, depth: torch.Tensor,
                    stride: int = 8) -> torch.Tensor:
    """Every (pixel, depth) point splatted on its own: the slow definition the fast path must equal."""
    b, c, hf, wf = features.shape
    index = torch.from_numpy(cell_index(cfg, lift_points(cfg, K, M, (hf, wf), stride)))  # (D, Hf, Wf)
    top = depth.topk(cfg.top_k, dim=1).indices
    weights = depth * torch.zeros_like(depth).scatter_(1, top, 1.0)
    bev = torch.zeros(b, c, cfg.grid * cfg.grid, dtype=torch.float64)
    for d in range(cfg.depth_bins):
        for i in range(hf):
            for j in range(wf):
                k = int(index[d, i, j])
                if k >= 0:
                    bev[:, :, k] += (features[:, :, i, j] * weights[:, d, i, j, None]).double()
    return bev.view(b, c, cfg.grid, cfg.grid)
