"""CILRS (Codevilla et al., 2019): conditional imitation from a single frame. A ResNet encodes
the image, the measured speed is embedded beside it, and an MLP regresses the action directly;
a second head predicts the speed from the image features alone, which keeps the network from
leaning on the speed input (the paper's answer to the inertia problem). The route map replaces
the high-level command that selects CILRS's output branch.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import torch
from torch import nn

from benchmark.models.baselines.common import CameraEncoder, PerceptionConfig, frames_of
from benchmark.models.encoder import SPEED_SCALE
from benchmark.models.trainable import Trainable


@dataclass(frozen=True)
class CilrsConfig:
    perception: PerceptionConfig = field(default_factory=PerceptionConfig)
    hidden: int = 256  # width of the action and speed heads
    dropout: float = 0.5  # in the heads, as CILRS
    speed_loss: float = 0.05  # weight of the speed prediction's L1 (CILRS: 0.05)


def head(c_in: int, hidden: int, c_out: int, dropout: float) -> nn.Sequential:
    return nn.Sequential(nn.Linear(c_in, hidden), nn.ReLU(inplace=True), nn.Dropout(dropout),
                         nn.Linear(hidden, hidden), nn.ReLU(inplace=True), nn.Linear(hidden, c_out))


class Cilrs(Trainable):
    fields = ("image", "route_map", "speed", "action")
    inputs = ("image", "route_map", "speed")  # what it reads when it drives

    def __init__(self, cfg: CilrsConfig, sensors) -> None:
        super().__init__()
        self.cfg = cfg
        self.encoder = CameraEncoder(cfg.perception)
        self.action_head = head(cfg.perception.features, cfg.hidden, 2, cfg.dropout)
        self.speed_head = head(cfg.perception.widths[-1], cfg.hidden, 1, cfg.dropout)

    def act(self, image: torch.Tensor, route_map: torch.Tensor, speed: torch.Tensor) -> dict[str, torch.Tensor]:
        """One frame per row -> action (N, 2) in [-1, 1] and the predicted speed (N, 1) / SPEED_SCALE."""
        joint, pooled = self.encoder(image, route_map, speed)
        return {"action": torch.tanh(self.action_head(joint)), "speed": self.speed_head(pooled)}

    def forward(self, batch: dict[str, torch.Tensor]) -> dict[str, torch.Tensor]:
        """Every frame of the windows on its own: (B, T, ...) -> action (B * T, 2)."""
        T = batch["speed"].shape[1]
        return self.act(*(frames_of(batch, k, T) for k in self.inputs))

    def losses(self, batch: dict[str, torch.Tensor]) -> dict[str, torch.Tensor]:
        out = self(batch)
        action = batch["action"].flatten(0, 1).float()
        speed = batch["speed"].flatten(0, 1).float() / SPEED_SCALE
        losses = {"action": (out["action"].float() - action).abs().mean(),
                  "speed": (out["speed"].float() - speed).abs().mean()}
        losses["total"] = losses["action"] + self.cfg.speed_loss * losses["speed"]
        return losses
