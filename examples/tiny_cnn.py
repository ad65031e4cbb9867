"""A model of your own, trained and evaluated by the runner without editing the package: a small
CNN that clones the expert's action from the camera, the route map and the speed.

Its config is examples/conf/model/tiny_cnn.yaml (`entry: examples.tiny_cnn:TinyCnn`); put that
folder on the config search path and name it like the package's models:

    MILE_BENCH_CONFIG_PATH=examples/conf python -m benchmark.train model=tiny_cnn profile=ci out=runs/tiny
    MILE_BENCH_CONFIG_PATH=examples/conf python -m benchmark.drive --agent tiny_cnn --checkpoint runs/tiny

The protocol is the baselines' (benchmark/models/baselines/cilrs.py): a subclass of `Trainable`
(benchmark/models/trainable.py: what the training loop asks, with defaults), a dataclass `Config`,
the constructor `(config, sensors)`, the shard `fields` it trains on, the `inputs` it reads when it
drives, `act(**inputs) -> {"action": (N, 2) in [-1, 1]}`, `forward(batch)` and `losses(batch)`
with a "total"."""

from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import nn

from benchmark.models.trainable import Trainable


@dataclass(frozen=True)
class TinyCnnConfig:
    width: int = 16  # channels of the first convolution, doubled twice
    route_channels: int = 16


class TinyCnn(Trainable):
    Config = TinyCnnConfig
    fields = ("image", "route_map", "speed", "action")
    inputs = ("image", "route_map", "speed")

    def __init__(self, cfg: TinyCnnConfig, sensors) -> None:
        super().__init__()
        self.cfg = cfg
        w = cfg.width

        def tower(c_in: int, widths: tuple[int, ...]) -> nn.Sequential:
            layers = []
            for c_out in widths:
                layers += [nn.Conv2d(c_in, c_out, 3, stride=2, padding=1), nn.ReLU(inplace=True)]
                c_in = c_out
            return nn.Sequential(*layers, nn.AdaptiveAvgPool2d(1), nn.Flatten())

        self.image = tower(3, (w, 2 * w, 4 * w))
        self.route = tower(1, (cfg.route_channels, cfg.route_channels))
        self.head = nn.Sequential(nn.Linear(4 * w + cfg.route_channels + 1, 64), nn.ReLU(inplace=True),
                                  nn.Linear(64, 2))

    def act(self, image: torch.Tensor, route_map: torch.Tensor, speed: torch.Tensor) -> dict[str, torch.Tensor]:
        """(N, 3, H, W) uint8, (N, R, R) uint8, (N, 1) m/s -> action (N, 2)."""
        features = torch.cat([self.image(image.float() / 255.0), self.route(route_map[:, None].float() / 255.0),
                              speed.float() / 5.0], dim=1)
        return {"action": torch.tanh(self.head(features))}

    def forward(self, batch: dict[str, torch.Tensor]) -> dict[str, torch.Tensor]:
        """Each frame of the (B, T, ...) windows on its own -> action (B * T, 2)."""
        return self.act(*(batch[k].flatten(0, 1) for k in self.inputs))

    def losses(self, batch: dict[str, torch.Tensor]) -> dict[str, torch.Tensor]:
        action = (self(batch)["action"].float() - batch["action"].flatten(0, 1).float()).abs().mean()
        return {"action": action, "total": action}
