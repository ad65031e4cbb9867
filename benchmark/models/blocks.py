"""Small building blocks: ResNet basic blocks (torchvision is not usable beside our torch build),
and the adaptive instance norm of the StyleGAN-like decoder."""

from __future__ import annotations

import torch
from torch import nn


class BasicBlock(nn.Module):
    """ResNet-18's block: two 3x3 convolutions with a residual connection."""

    def __init__(self, c_in: int, c_out: int, stride: int = 1) -> None:
        super().__init__()
        self.conv1 = nn.Conv2d(c_in, c_out, 3, stride, 1, bias=False)
        self.bn1 = nn.BatchNorm2d(c_out)
        self.conv2 = nn.Conv2d(c_out, c_out, 3, 1, 1, bias=False)
        self.bn2 = nn.BatchNorm2d(c_out)
        self.down = None
        if stride != 1 or c_in != c_out:
            self.down = nn.Sequential(nn.Conv2d(c_in, c_out, 1, stride, bias=False), nn.BatchNorm2d(c_out))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        y = torch.relu(self.bn1(self.conv1(x)))
        y = self.bn2(self.conv2(y))
        return torch.relu(y + (x if self.down is None else self.down(x)))


def stage(c_in: int, c_out: int, blocks: int, stride: int) -> nn.Sequential:
    return nn.Sequential(BasicBlock(c_in, c_out, stride), *[BasicBlock(c_out, c_out) for _ in range(blocks - 1)])


class ResNet(nn.Module):
    """ResNet-18 layout (stem, four stages of two blocks); returns the features of every stage."""

    def __init__(self, c_in: int, widths: tuple[int, ...], blocks: tuple[int, ...] = (2, 2, 2, 2),
                 stem_stride: int = 4, strides: tuple[int, ...] = (1, 2, 2, 2)) -> None:
        super().__init__()
        layers = [nn.Conv2d(c_in, widths[0], 7, 2, 3, bias=False), nn.BatchNorm2d(widths[0]), nn.ReLU(inplace=True)]
        if stem_stride == 4:
            layers.append(nn.MaxPool2d(3, 2, 1))
        self.stem = nn.Sequential(*layers)
        self.stages = nn.ModuleList()
        c = widths[0]
        for w, n, st in zip(widths, blocks, strides):
            self.stages.append(stage(c, w, n, st))
            c = w

    def forward(self, x: torch.Tensor) -> list[torch.Tensor]:
        x = self.stem(x)
        features = []
        for s in self.stages:
            x = s(x)
            features.append(x)
        return features


class AdaIN(nn.Module):
    """Instance norm whose scale and bias come from the latent state (StyleGAN's style input)."""

    def __init__(self, channels: int, latent: int) -> None:
        super().__init__()
        self.norm = nn.InstanceNorm2d(channels)
        self.style = nn.Linear(latent, 2 * channels)

    def forward(self, x: torch.Tensor, w: torch.Tensor) -> torch.Tensor:
        scale, bias = self.style(w)[:, :, None, None].chunk(2, dim=1)  # (B, C, 1, 1) each
        return self.norm(x) * (1 + scale) + bias
