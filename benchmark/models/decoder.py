"""StyleGAN-like decoders: a learned constant (or the spatial latent) upsampled by blocks whose
instance norms take their scale and bias from the latent state (AdaIN); output heads on the
last three blocks at 1/4, 1/2 and 1 of the output size, as MILE's BEV decoder."""

from __future__ import annotations

import math
from dataclasses import dataclass

import torch
import torch.nn.functional as F
from torch import nn

from benchmark.models.blocks import AdaIN

SCALES = (4, 2, 1)  # heads at 1/4, 1/2, 1


@dataclass(frozen=True)
class DecoderConfig:
    channels: tuple[int, ...] = (512, 512, 512, 512, 256, 128)  # one block each (at least three)


class StyleBlock(nn.Module):
    def __init__(self, c_in: int, c_out: int, latent: int, upsample: bool) -> None:
        super().__init__()
        self.upsample = upsample
        self.conv1 = nn.Conv2d(c_in, c_out, 3, padding=1)
        self.norm1 = AdaIN(c_out, latent)
        self.conv2 = nn.Conv2d(c_out, c_out, 3, padding=1)
        self.norm2 = AdaIN(c_out, latent)

    def forward(self, x: torch.Tensor, w: torch.Tensor) -> torch.Tensor:
        if self.upsample:
            x = F.interpolate(x, scale_factor=2, mode="bilinear", align_corners=False)
        x = F.leaky_relu(self.norm1(self.conv1(x), w), 0.2)
        return F.leaky_relu(self.norm2(self.conv2(x), w), 0.2)


class StyleDecoder(nn.Module):
    """style (B, L) [and, for spatial latents, grid (B, C, g, g)] -> {head: [(B, k, h/f, w/f) for f in 4, 2, 1]}."""

    def __init__(self, cfg: DecoderConfig, latent: int, size: tuple[int, int], heads: dict[str, int],
                 spatial: tuple[int, int] | None = None) -> None:
        super().__init__()
        if len(cfg.channels) < 3:
            raise ValueError("the decoder needs at least three blocks, one per output scale")
        self.size = size
        n, c0 = len(cfg.channels), cfg.channels[0]
        if spatial is None:  # a learned constant, upsampled by every block
            ups = n
            start = (max(1, math.ceil(size[0] / 2**n)), max(1, math.ceil(size[1] / 2**n)))
            self.constant = nn.Parameter(torch.randn(1, c0, *start) * 0.1)
            self.project = None
        else:  # the latent grid itself, upsampled by the last blocks up to the output size
            channels, side = spatial
            ups = max(0, round(math.log2(size[0] / side)))
            self.constant = None
            self.project = nn.Conv2d(channels, c0, 1)
        self.blocks = nn.ModuleList(StyleBlock(a, b, latent, upsample=k >= n - ups)
                                    for k, (a, b) in enumerate(zip((c0,) + cfg.channels[:-1], cfg.channels)))
        self.heads = nn.ModuleDict({name: nn.ModuleList(nn.Conv2d(c, k, 1) for c in cfg.channels[-3:])
                                    for name, k in heads.items()})

    def forward(self, style: torch.Tensor, grid: torch.Tensor | None = None) -> dict[str, list[torch.Tensor]]:
        x = self.constant.expand(style.shape[0], -1, -1, -1) if self.project is None else self.project(grid)
        features = []
        for block in self.blocks:
            x = block(x, style)
            features.append(x)
        out: dict[str, list[torch.Tensor]] = {name: [] for name in self.heads}
        for k, (feature, f) in enumerate(zip(features[-3:], SCALES)):
            target = (self.size[0] // f, self.size[1] // f)
            if feature.shape[-2:] != target:
                feature = F.interpolate(feature, size=target, mode="bilinear", align_corners=False)
            for name, head in self.heads.items():
                out[name].append(head[k](feature))
        return out
