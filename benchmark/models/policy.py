"""The policy: an MLP on the latent state [h, s] to the action, squashed by tanh to [-1, 1]."""

from __future__ import annotations

import torch
from torch import nn


class Policy(nn.Module):
    """Two layers as wide as the input and one half as wide: the released sizes (paper Table 9: 5.9M)."""

    def __init__(self, latent: int, action_dim: int = 2, width: int | None = None) -> None:
        super().__init__()
        w = width or latent
        self.net = nn.Sequential(nn.Linear(latent, w), nn.ReLU(inplace=True), nn.Linear(w, w), nn.ReLU(inplace=True),
                                 nn.Linear(w, w // 2), nn.ReLU(inplace=True), nn.Linear(w // 2, action_dim), nn.Tanh())

    def forward(self, latent: torch.Tensor) -> torch.Tensor:
        return self.net(latent)
