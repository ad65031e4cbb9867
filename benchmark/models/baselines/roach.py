"""Roach (Zhang et al., 2021): an imitation agent supervised by a privileged coach. The coach sees
the BEV (with the route), the speed and the previous action (Roach's measurement vector: the
last control and the velocity) and outputs a Beta distribution per action and a value;
the camera agent (CILRS-like, ResNet-34) learns from the coach's action distribution (KL), its
latent features (feature matching) and its value, beside CILRS's speed prediction.

Roach's coach is trained with PPO in CARLA; ours is first trained from the same expert data: the
policy by the Beta likelihood of the expert's actions, the value by n-step temporal differences of
Roach's reward (derived from the shards, `targets.roach_reward`), the expert being the behaviour
policy; then, where the profile sets `ppo.iterations`, by PPO in the simulator (roach_ppo.py), a
phase of its own between the coach's and the agent's. The coach trains for the first
`teacher_share` of the steps, then the agent learns from the frozen coach, in one model and one
training loop, and then in Roach's DAgger rounds (`on_policy`) on episodes the agent itself
drove, the coach labelling its frames.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import torch
import torch.nn.functional as F
from torch import nn
from torch.distributions import Beta, kl_divergence

from benchmark.data.dataset import PREVIOUS_ACTION
from benchmark.models.baselines.common import (CameraEncoder, PerceptionConfig, PrivilegedInput,
                                               TeacherStudent, frames_of)
from benchmark.models.baselines.targets import roach_reward
from benchmark.models.encoder import SPEED_SCALE
from benchmark.models.on_policy import OnPolicyConfig
from benchmark.models.trainable import REINFORCEMENT, Phase, Reinforced
from benchmark.typed import late

if TYPE_CHECKING:
    from benchmark.data.collection import DataConfig

EPS = 1e-3  # actions are mapped into (EPS, 1 - EPS) for the Beta likelihood


@dataclass(frozen=True)
class PpoConfig:
    """PPO fine-tuning of the coach in the simulator (roach_ppo.py), after its offline
    phase: Roach's settings (its config/agent/ppo/training/ppo.yaml), `iterations` rollouts of
    `rollout_steps` transitions each (0: none). The settings but `iterations` are keyed only where
    they leave Roach's (`late`): units keyed before they were configurable keep their keys."""

    iterations: int = 0
    rollout_steps: int = late(12288)
    batch_size: int = late(256)
    epochs: int = late(20)
    lr: float = late(1e-5)
    gae_lambda: float = late(0.9)
    clip: float = late(0.2)
    entropy: float = late(0.01)
    value_coef: float = late(0.5)
    max_grad_norm: float = late(0.5)
    target_kl: float = late(0.01)  # an iteration's epochs stop once the approximate KL passes 1.5 x this


@dataclass(frozen=True)
class RoachConfig:
    coach_channels: tuple[int, ...] = (8, 16, 32, 64, 128, 256)  # Roach's six stride-2 convolutions on the BEV
    features: int = 256  # the latent j that the agent's features are matched to
    student: PerceptionConfig = field(default_factory=PerceptionConfig)  # the IL agent's ResNet-34
    gamma: float = 0.99  # Roach's discount
    value_steps: int = 8  # n of the coach's n-step value targets: frames after the acting ones
    max_concentration: float = 50.0  # of the Beta heads (Heads)
    teacher_share: float = 0.5  # of the training steps, for the coach
    on_policy: OnPolicyConfig = late(factory=OnPolicyConfig)  # rounds after the offline student
    ppo: PpoConfig = late(factory=PpoConfig)  # the coach's RL fine-tuning, before its student
    feature_loss: float = 0.05
    value_loss: float = 0.001
    speed_loss: float = 0.05


class Heads(nn.Module):
    """Latent j -> Beta concentrations (N, 2, 2) of [acceleration, steering] and the value (N,).

    alpha, beta lie in (1, max_concentration): unimodal, and bounded. Roach's PPO keeps them low
    with its entropy bonus; fitted to a deterministic expert's likelihood they grow without bound
    (to ~2,000), and the coach's steering stays constant (docs/deviations.md)."""

    def __init__(self, features: int, max_concentration: float) -> None:
        super().__init__()
        self.max_concentration = max_concentration
        self.policy = nn.Sequential(nn.Linear(features, features), nn.ReLU(inplace=True), nn.Linear(features, 4))
        self.value = nn.Sequential(nn.Linear(features, features), nn.ReLU(inplace=True), nn.Linear(features, 1))

    def forward(self, j: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        raw = self.policy(j).float().view(-1, 2, 2)
        concentration = 1.0 + (self.max_concentration - 1.0) * torch.sigmoid(raw)
        return concentration, self.value(j).float()[:, 0]


class Coach(nn.Module):
    def __init__(self, cfg: RoachConfig, sensors) -> None:
        super().__init__()
        self.input = PrivilegedInput(sensors)
        layers, c = [], PrivilegedInput.channels
        for width in cfg.coach_channels:
            layers += [nn.Conv2d(c, width, 3, 2, 1), nn.ReLU(inplace=True)]
            c = width
        self.conv = nn.Sequential(*layers, nn.AdaptiveAvgPool2d(1), nn.Flatten())
        self.measurements = nn.Sequential(nn.Linear(3, 64), nn.ReLU(inplace=True))
        self.latent = nn.Sequential(nn.Linear(c + 64, cfg.features), nn.ReLU(inplace=True))
        self.heads = Heads(cfg.features, cfg.max_concentration)

    def forward(self, bev: torch.Tensor, route_map: torch.Tensor, speed: torch.Tensor, previous_action: torch.Tensor
                ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """speed (N, 1), previous_action (N, 2) -> (latent j (N, F), Beta concentrations (N, 2, 2),
        value (N,) in reward units)."""
        m = self.measurements(torch.cat([speed.float() / SPEED_SCALE, previous_action.float()], 1))
        j = self.latent(torch.cat([self.conv(self.input(bev, route_map)), m], 1))
        return (j, *self.heads(j))


class Student(nn.Module):
    def __init__(self, cfg: RoachConfig) -> None:
        super().__init__()
        self.encoder = CameraEncoder(cfg.student)
        self.latent = nn.Sequential(nn.Linear(cfg.student.features, cfg.features), nn.ReLU(inplace=True))
        self.heads = Heads(cfg.features, cfg.max_concentration)
        self.speed = nn.Sequential(nn.Linear(cfg.student.widths[-1], 256), nn.ReLU(inplace=True), nn.Linear(256, 1))

    def forward(self, image: torch.Tensor, route_map: torch.Tensor, speed: torch.Tensor) -> dict[str, torch.Tensor]:
        joint, pooled = self.encoder(image, route_map, speed)
        j = self.latent(joint)
        concentration, value = self.heads(j)
        return {"latent": j, "concentration": concentration, "value": value, "speed": self.speed(pooled).float()}


def mean_action(concentration: torch.Tensor) -> torch.Tensor:
    """The Beta means mapped to the env's [-1, 1] actions: (N, 2, 2) -> (N, 2)."""
    alpha, beta = concentration.unbind(-1)
    return 2 * alpha / (alpha + beta) - 1


PRIVILEGED = ("bev", "route_map", "speed", PREVIOUS_ACTION)  # what the coach reads


class Roach(TeacherStudent, Reinforced):
    fields = ("image", "route_map", "speed", "action", "bev", "route", "vehicles", "light", PREVIOUS_ACTION)
    inputs = ("image", "route_map", "speed")

    def __init__(self, cfg: RoachConfig, sensors) -> None:
        super().__init__()
        self.cfg, self.teacher_share, self.on_policy, self.ppo = cfg, cfg.teacher_share, cfg.on_policy, cfg.ppo
        self.coach = Coach(cfg, sensors)
        self.student = Student(cfg)

    def window(self, T: int) -> int:
        return T + self.cfg.value_steps

    def phases(self, steps: int) -> list[Phase]:
        """The coach's phase, its PPO where `ppo.iterations` asks for it (in the simulator: none
        of the loop's steps), the agent's, and the on-policy rounds."""
        coach, *rest = super().phases(steps)
        ppo = [Phase("coach_ppo", REINFORCEMENT, coach.end, coach.end)] if self.ppo.iterations > 0 else []
        return [coach, *ppo, *rest]

    def reinforce(self, phase: Phase, data: DataConfig, out: Path, quiet: bool) -> None:
        """The coach's PPO iterations not done yet (roach_ppo.py: imported here, as it imports this module)."""
        from benchmark.models.baselines import roach_ppo

        roach_ppo.fine_tune(self, data, out, quiet=quiet)

    def reinforcement_summary(self, phase: Phase, out: Path) -> dict:
        """The coach's mean return and infractions per PPO iteration."""
        from benchmark.models.baselines import roach_ppo

        return roach_ppo.coach_summary(out)

    def act(self, image: torch.Tensor, route_map: torch.Tensor, speed: torch.Tensor) -> dict[str, torch.Tensor]:
        return {"action": mean_action(self.student(image, route_map, speed)["concentration"])}

    def forward(self, batch: dict[str, torch.Tensor]) -> dict[str, torch.Tensor]:
        """The agent's actions on the acting frames of each window: (B * T, 2)."""
        T = batch["speed"].shape[1] - self.cfg.value_steps
        return self.act(*(frames_of(batch, k, T) for k in self.inputs))

    def coach_losses(self, batch: dict[str, torch.Tensor], T: int) -> dict[str, torch.Tensor]:
        """The expert's likelihood under the coach's Beta, and n-step TD for its value."""
        cfg = self.cfg
        B, W = batch["speed"].shape[:2]
        _, concentration, value = self.coach(*(batch[k].flatten(0, 1) for k in PRIVILEGED))
        concentration, value = concentration.view(B, W, 2, 2), value.view(B, W)
        x = ((batch["action"][:, :T].float() + 1) / 2).clamp(EPS, 1 - EPS)  # (B, T, 2)
        policy = -Beta(concentration[:, :T, :, 0], concentration[:, :T, :, 1]).log_prob(x).sum(-1).mean()
        reward = roach_reward(batch)  # (B, W - 1)
        n = cfg.value_steps
        discount = cfg.gamma ** torch.arange(n, device=reward.device, dtype=reward.dtype)
        returns = torch.stack([(reward[:, t:t + n] * discount).sum(1) for t in range(T)], dim=1)  # (B, T)
        # Values are kept in per-tick reward units, x (1 - gamma), so they stay of order 1.
        target = (1 - cfg.gamma) * returns + cfg.gamma ** n * value[:, n:n + T].detach()
        td = F.mse_loss(value[:, :T], target)
        return {"coach_policy": policy, "coach_value": td, "total": policy + td}

    def student_losses(self, batch: dict[str, torch.Tensor], T: int) -> dict[str, torch.Tensor]:
        """Roach's IL losses against the frozen coach: action distribution, features, value, and speed."""
        cfg = self.cfg
        self.coach.eval()
        with torch.no_grad():
            j, concentration, value = self.coach(*(frames_of(batch, k, T) for k in PRIVILEGED))
        out = self.student(*(frames_of(batch, k, T) for k in self.inputs))
        coach = Beta(concentration[..., 0], concentration[..., 1])
        student = Beta(out["concentration"][..., 0], out["concentration"][..., 1])
        losses = {"action_kl": kl_divergence(coach, student).sum(-1).mean(),
                  "features": F.mse_loss(out["latent"].float(), j.float()),
                  "value": F.mse_loss(out["value"], value),
                  "speed": (out["speed"] - frames_of(batch, "speed", T).float() / SPEED_SCALE).abs().mean()}
        losses["total"] = (losses["action_kl"] + cfg.feature_loss * losses["features"]
                           + cfg.value_loss * losses["value"] + cfg.speed_loss * losses["speed"])
        return losses

    def losses(self, batch: dict[str, torch.Tensor]) -> dict[str, torch.Tensor]:
        T = batch["speed"].shape[1] - self.cfg.value_steps
        return self.coach_losses(batch, T) if self.teaching else self.student_losses(batch, T)
