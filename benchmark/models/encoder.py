"""Observation encoder: image -> stride-8 (or 4) features and depth -> lift-splat -> BEV, with the route
map and speed broadcast onto it -> a BEV ResNet that compresses to the embedding x_t.

`no 3D lifting` (an ablation) encodes the image straight to the embedding instead.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn

from benchmark.models.blocks import ResNet
from benchmark.models.lift_splat import LiftConfig, LiftSplat
from benchmark.typed import DERIVED, late

SPEED_SCALE = 5.0  # m/s: speeds are divided by this before embedding, as the released code


@dataclass(frozen=True)
class EncoderConfig:
    widths: tuple[int, ...] = (64, 128, 256, 512)  # ResNet-18 stage widths
    feature_channels: int = 64  # lifted feature channels
    embedding: int = 512  # x_t
    route_channels: int = 16
    speed_channels: int = 16
    bev_widths: tuple[int, ...] = (64, 128, 256, 512)
    # The stride of the image features lift-splat lifts: 8, the paper's, or 4. Each feature column is
    # one ray, so at small's 208-pixel-wide crop stride 8 reaches 644 of the 48 x 48 grid's cells and
    # the paper's 832 pixels reach 1,176; stride 4 reaches 1,022 at small (docs/experiments.md).
    feature_stride: int = late(8)
    lift: bool = True  # False: the "no 3D" ablation
    # (C, H, W) latent grid instead of a vector: the RSSM's `rssm.spatial`, set by Mile, never configured
    spatial: tuple[int, int, int] | None = field(default=None, metadata={DERIVED: True})


class ImageEncoder(nn.Module):
    """ResNet features at strides 8, 16, 32 (and 4 where `feature_stride` is 4) fused at the
    feature stride; heads for features and depth."""

    def __init__(self, cfg: EncoderConfig, depth_bins: int) -> None:
        super().__init__()
        self.backbone = ResNet(3, cfg.widths)
        fuse = cfg.widths[2]
        self.first = {8: 1, 4: 0}[cfg.feature_stride]  # the backbone's first stage fused
        self.lateral = nn.ModuleList(nn.Conv2d(w, fuse, 1) for w in cfg.widths[self.first:])
        self.head = nn.Sequential(nn.Conv2d(fuse, fuse, 3, padding=1, bias=False), nn.BatchNorm2d(fuse),
                                  nn.ReLU(inplace=True), nn.Conv2d(fuse, fuse, 3, padding=1, bias=False),
                                  nn.BatchNorm2d(fuse), nn.ReLU(inplace=True),
                                  nn.Conv2d(fuse, cfg.feature_channels + depth_bins, 1))
        self.feature_channels = cfg.feature_channels

    def forward(self, image: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """image (B, 3, H, W) in [0, 1] -> features (B, C, H/s, W/s), depth logits (B, D, H/s, W/s)
        at the feature stride s: logits, not probabilities, for the optional depth loss's cross-entropy."""
        stages = self.backbone(image)[self.first:]
        x = self.lateral[0](stages[0])
        for lat, f in zip(self.lateral[1:], stages[1:]):
            x = x + F.interpolate(lat(f), size=x.shape[-2:], mode="bilinear", align_corners=False)
        out = self.head(x)
        features, depth = out.split([self.feature_channels, out.shape[1] - self.feature_channels], dim=1)
        return features, depth


class RouteEncoder(nn.Module):
    """The route map (B, 1, R, R) to a small vector. The last map is flattened, not pooled: where
    the route lies relative to the ego (the lateral offset the steering corrects) is position in
    the map, which a global average would erase."""

    def __init__(self, channels: int) -> None:
        super().__init__()
        self.net = nn.Sequential(nn.Conv2d(1, 16, 5, 2, 2), nn.ReLU(inplace=True), nn.Conv2d(16, 32, 5, 2, 2),
                                 nn.ReLU(inplace=True), nn.Conv2d(32, 32, 3, 2, 1), nn.ReLU(inplace=True),
                                 nn.AdaptiveAvgPool2d(8), nn.Flatten(), nn.Linear(32 * 64, channels))

    def forward(self, route: torch.Tensor) -> torch.Tensor:
        return self.net(route)  # (B, channels)


class Flatten(nn.Module):
    """The last BEV (or image) feature map to the embedding with one linear layer, as the released code."""

    def __init__(self, channels: int, cells: int, embedding: int) -> None:
        super().__init__()
        self.fc = nn.Linear(channels * cells, embedding)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.fc(x.flatten(1))


class ObservationEncoder(nn.Module):
    def __init__(self, cfg: EncoderConfig, lift: LiftConfig, K: np.ndarray, M: np.ndarray,
                 image_shape: tuple[int, int]) -> None:
        super().__init__()
        self.cfg, self.lift_cfg = cfg, lift
        self.route = RouteEncoder(cfg.route_channels)
        self.speed = nn.Sequential(nn.Linear(1, cfg.speed_channels), nn.ReLU(inplace=True),
                                   nn.Linear(cfg.speed_channels, cfg.speed_channels))
        h, w = image_shape
        if cfg.lift:
            self.image = ImageEncoder(cfg, lift.depth_bins)
            s = cfg.feature_stride
            self.splat = LiftSplat(lift, K, M, (h // s, w // s), stride=s)
            c_in = cfg.feature_channels + cfg.route_channels + cfg.speed_channels
            if cfg.spatial is None:
                # Downsample the BEV 8x only (48 -> 6 cells a side), so the flattened map keeps layout.
                self.bev = ResNet(c_in, cfg.bev_widths, stem_stride=2, strides=(1, 2, 2, 1))
                cells = int(np.ceil(lift.grid / 8)) ** 2
                self.out = Flatten(cfg.bev_widths[-1], cells, cfg.embedding)
            else:
                self.bev = _SpatialBev(c_in, lift.grid, cfg.spatial)
        else:
            self.image_only = ResNet(3, cfg.widths)
            cells = int(np.ceil(h / 32)) * int(np.ceil(w / 32))
            self.out = Flatten(cfg.widths[-1], cells, cfg.embedding - cfg.route_channels - cfg.speed_channels)

    def forward(self, image: torch.Tensor, route: torch.Tensor, speed: torch.Tensor,
                with_depth: bool = False) -> torch.Tensor | tuple[torch.Tensor, torch.Tensor]:
        """image (B, 3, H, W) uint8-scaled to [0, 1], route (B, Cr) the route map's feature r_t
        (`self.route` of the map), speed (B, 1) m/s -> embedding (B, E) or, with a spatial latent,
        (B, C, H', W'); `with_depth`: and the depth head's logits (B, D, H/8, W/8), which the
        optional depth loss and the perception probe read."""
        m = self.speed(speed / SPEED_SCALE)  # (B, Cs)
        if not self.cfg.lift:
            if with_depth:
                raise ValueError("the no-3D encoder has no depth head")
            x = self.out(self.image_only(image)[-1])
            return torch.cat([x, route, m], dim=1)
        features, logits = self.image(image)
        bev = self.splat(features, logits.softmax(dim=1))  # (B, C, G, G)
        g = bev.shape[-1]
        extra = torch.cat([route, m], dim=1)[:, :, None, None].expand(-1, -1, g, g).to(bev.dtype)
        x = torch.cat([bev, extra], dim=1)
        x = self.bev(x) if self.cfg.spatial is not None else self.out(self.bev(x)[-1])
        return (x, logits) if with_depth else x


class _SpatialBev(nn.Module):
    """For spatial latent states: BEV features downsampled to the latent grid (C, H, W)."""

    def __init__(self, c_in: int, grid: int, spatial: tuple[int, int, int]) -> None:
        super().__init__()
        c, h, _ = spatial
        layers, channels, size = [], c_in, grid
        while size > h:
            layers += [nn.Conv2d(channels, 2 * c, 3, 2, 1), nn.BatchNorm2d(2 * c), nn.ReLU(inplace=True)]
            channels, size = 2 * c, (size + 1) // 2
        layers += [nn.Conv2d(channels, c, 3, 1, 1)]
        self.net = nn.Sequential(*layers)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.net(x)
