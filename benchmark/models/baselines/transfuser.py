"""TransFuser (Prakash et al., 2021): a camera branch (ResNet-34) and a lidar BEV branch
(ResNet-18) exchange information after each of their four stages through a transformer over the
tokens of both (each map pooled to a few anchors, with positional and speed embeddings; the
outputs are upsampled and added back to each branch). The two pooled feature vectors are joined
and an auto-regressive GRU decodes the waypoints, conditioned on the target point of the route;
PID controllers follow them (benchmark/evaluate/pid.py).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import torch
import torch.nn.functional as F
from torch import nn

from benchmark.models.baselines.common import WaypointConfig, frames_of, normalise, waypoint_scores
from benchmark.models.blocks import ResNet
from benchmark.models.encoder import SPEED_SCALE
from benchmark.models.trainable import Trainable


@dataclass(frozen=True)
class TransfuserConfig:
    widths: tuple[int, ...] = (64, 128, 256, 512)  # stage widths of both branches
    image_blocks: tuple[int, ...] = (3, 4, 6, 3)  # ResNet-34
    lidar_blocks: tuple[int, ...] = (2, 2, 2, 2)  # ResNet-18
    image_anchors: tuple[int, int] = (8, 8)  # tokens per image map (rows, columns)
    lidar_anchors: tuple[int, int] = (8, 8)
    layers: int = 8  # transformer layers per stage
    heads: int = 4
    dropout: float = 0.1
    gru_hidden: int = 64
    waypoints: WaypointConfig = field(default_factory=WaypointConfig)  # TransFuser: 4 waypoints


class Fusion(nn.Module):
    """One stage's transformer over the pooled image and lidar tokens."""

    def __init__(self, channels: int, cfg: TransfuserConfig) -> None:
        super().__init__()
        self.image_anchors, self.lidar_anchors = cfg.image_anchors, cfg.lidar_anchors
        tokens = cfg.image_anchors[0] * cfg.image_anchors[1] + cfg.lidar_anchors[0] * cfg.lidar_anchors[1]
        self.position = nn.Parameter(torch.zeros(1, tokens, channels))
        self.velocity = nn.Linear(1, channels)
        layer = nn.TransformerEncoderLayer(channels, cfg.heads, 4 * channels, cfg.dropout, batch_first=True,
                                           norm_first=True)
        self.transformer = nn.TransformerEncoder(layer, cfg.layers, enable_nested_tensor=False)

    def forward(self, image: torch.Tensor, lidar: torch.Tensor, speed: torch.Tensor
                ) -> tuple[torch.Tensor, torch.Tensor]:
        """image (N, C, h, w), lidar (N, C, l, l), speed (N, 1) -> both maps plus the fused context."""
        a = F.adaptive_avg_pool2d(image, self.image_anchors).flatten(2)  # (N, C, Ai)
        b = F.adaptive_avg_pool2d(lidar, self.lidar_anchors).flatten(2)  # (N, C, Al)
        tokens = torch.cat([a, b], dim=2).transpose(1, 2)  # (N, Ai + Al, C)
        tokens = tokens + self.position + self.velocity(speed.float() / SPEED_SCALE)[:, None].to(tokens.dtype)
        out = self.transformer(tokens).transpose(1, 2)  # (N, C, Ai + Al)
        n = a.shape[2]
        a = out[:, :, :n].reshape(*out.shape[:2], *self.image_anchors)
        b = out[:, :, n:].reshape(*out.shape[:2], *self.lidar_anchors)
        return (image + F.interpolate(a, size=image.shape[-2:], mode="bilinear", align_corners=False),
                lidar + F.interpolate(b, size=lidar.shape[-2:], mode="bilinear", align_corners=False))


class Transfuser(Trainable):
    fields = ("image", "lidar", "speed", "route")
    inputs = ("image", "lidar", "speed", "route")  # `route`: its farthest point is the target point
    creeps = True  # its released agent's stuck detector (benchmark/evaluate/baseline_agents.py: Creep)

    def __init__(self, cfg: TransfuserConfig, sensors) -> None:
        super().__init__()
        self.cfg = cfg
        self.image = ResNet(3, cfg.widths, cfg.image_blocks)
        # Our lidar grid is 4-8x coarser than TransFuser's 256 px: a stride-2 stem keeps its detail.
        self.lidar = ResNet(2, cfg.widths, cfg.lidar_blocks, stem_stride=2)
        self.fusions = nn.ModuleList(Fusion(c, cfg) for c in cfg.widths)
        c = cfg.widths[-1]
        self.join = nn.Sequential(nn.Linear(c, 256), nn.ReLU(inplace=True), nn.Linear(256, 128), nn.ReLU(inplace=True),
                                  nn.Linear(128, cfg.gru_hidden), nn.ReLU(inplace=True))
        self.gru = nn.GRUCell(4, cfg.gru_hidden)  # input: the last waypoint and the target point
        self.delta = nn.Linear(cfg.gru_hidden, 2)

    def window(self, T: int) -> int:
        return self.cfg.waypoints.window(T)

    def act(self, image: torch.Tensor, lidar: torch.Tensor, speed: torch.Tensor, route: torch.Tensor
            ) -> dict[str, torch.Tensor]:
        """One frame per row: image (N, 3, H, W) uint8, lidar (N, 2, L, L) uint8 counts, speed (N, 1),
        route (N, P, 2) -> waypoints (N, K, 2) in the ego frame."""
        x, y = normalise(image), lidar.float().clamp(max=5) / 5  # TransFuser's 5 points per cell at most
        x, y = self.image.stem(x), self.lidar.stem(y)
        for image_stage, lidar_stage, fusion in zip(self.image.stages, self.lidar.stages, self.fusions):
            x, y = fusion(image_stage(x), lidar_stage(y), speed)
        z = self.join(x.mean(dim=(2, 3)) + y.mean(dim=(2, 3)))  # (N, H)
        target = route[:, -1].float()  # (N, 2), 20 m along the route
        point = torch.zeros_like(target)
        waypoints = []
        for _ in range(self.cfg.waypoints.count):
            z = self.gru(torch.cat([point, target], dim=1).to(z.dtype), z)
            point = point + self.delta(z).float()
            waypoints.append(point)
        return {"waypoints": torch.stack(waypoints, dim=1)}

    def forward(self, batch: dict[str, torch.Tensor]) -> dict[str, torch.Tensor]:
        """Waypoints of the acting frames of each window: (B * T, K, 2)."""
        T = self.cfg.waypoints.acting(batch)
        return self.act(*(frames_of(batch, k, T) for k in self.inputs))

    def losses(self, batch: dict[str, torch.Tensor]) -> dict[str, torch.Tensor]:
        T = self.cfg.waypoints.acting(batch)
        error = (self(batch)["waypoints"] - self.cfg.waypoints.targets(batch, T)).abs().mean()
        return {"waypoints": error, "total": error}

    def validation(self, batch: dict[str, torch.Tensor]) -> dict[str, float]:
        T = self.cfg.waypoints.acting(batch)
        return waypoint_scores(self(batch)["waypoints"], self.cfg.waypoints.targets(batch, T))
