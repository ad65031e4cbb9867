"""LBC, Learning by Cheating (Chen et al., 2019): a privileged teacher sees the ground-truth BEV
(with the route drawn in) and the speed and predicts the ego's future waypoints as heatmaps on
the map, read out by a spatial soft-argmax; a camera student is then trained on the teacher's
outputs, not on the recorded trajectory. PID controllers follow the waypoints
(benchmark/evaluate/pid.py). Both stages run in one model and one training loop: the teacher for
the first `teacher_share` of the steps, then the student with the teacher frozen, offline on the
expert's frames and then on-policy (`on_policy` rounds: the student drives, the teacher labels).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import torch
import torch.nn.functional as F
from torch import nn

from benchmark.models.baselines.common import (CameraEncoder, PerceptionConfig, PrivilegedInput,
                                               TeacherStudent, WaypointConfig, frames_of, geometry, pixels_to_ego,
                                               spatial_softargmax, waypoint_scores)
from benchmark.models.blocks import ResNet
from benchmark.models.encoder import SPEED_SCALE
from benchmark.models.on_policy import OnPolicyConfig
from benchmark.typed import late


@dataclass(frozen=True)
class LbcConfig:
    teacher_widths: tuple[int, ...] = (64, 128, 256, 512)  # the teacher's ResNet-18 on the map
    speed_channels: int = 64  # the teacher's speed, broadcast onto its deepest features
    student: PerceptionConfig = field(default_factory=PerceptionConfig)  # ResNet-34 on the camera
    hidden: int = 256  # the student's waypoint head
    waypoints: WaypointConfig = field(default_factory=lambda: WaypointConfig(count=5))  # LBC: 5 waypoints
    teacher_share: float = 0.5  # of the training steps, before the student takes over
    on_policy: OnPolicyConfig = late(factory=OnPolicyConfig)  # rounds after the offline student


def upsample_block(c_in: int, c_out: int) -> nn.Sequential:
    return nn.Sequential(nn.Conv2d(c_in, c_out, 3, padding=1, bias=False), nn.BatchNorm2d(c_out), nn.ReLU(inplace=True))


class MapTeacher(nn.Module):
    """ResNet on the privileged map, the speed broadcast onto its deepest features, upsampling with
    skips back to half the map's resolution, one heatmap per waypoint."""

    def __init__(self, cfg: LbcConfig, sensors) -> None:
        super().__init__()
        self.input = PrivilegedInput(sensors)
        w = cfg.teacher_widths
        self.backbone = ResNet(PrivilegedInput.channels, w, stem_stride=2, strides=(1, 2, 2, 2))  # strides 2 .. 16
        self.speed = nn.Linear(1, cfg.speed_channels)
        self.up = nn.ModuleList([upsample_block(w[3] + cfg.speed_channels + w[2], w[2]),
                                 upsample_block(w[2] + w[1], w[1]), upsample_block(w[1] + w[0], w[0])])
        self.heatmaps = nn.Conv2d(w[0], cfg.waypoints.count, 1)
        self.grid = geometry(sensors.bev)

    def forward(self, bev: torch.Tensor, route_map: torch.Tensor, speed: torch.Tensor) -> torch.Tensor:
        """-> waypoints (N, K, 2), ego metres."""
        s2, s4, s8, s16 = self.backbone(self.input(bev, route_map))
        m = torch.relu(self.speed(speed.float() / SPEED_SCALE))[:, :, None, None].expand(-1, -1, *s16.shape[-2:])
        x = torch.cat([s16, m.to(s16.dtype)], dim=1)
        for block, skip in zip(self.up, (s8, s4, s2)):
            x = block(torch.cat([F.interpolate(x, size=skip.shape[-2:], mode="bilinear", align_corners=False), skip], 1))
        pixels = spatial_softargmax(self.heatmaps(x)) * (self.grid[0] / x.shape[-1])  # (N, K, 2) map pixels
        return pixels_to_ego(pixels, *self.grid)


class CameraStudent(nn.Module):
    """The camera, route map and speed -> waypoints regressed in the ego frame."""

    def __init__(self, cfg: LbcConfig) -> None:
        super().__init__()
        self.encoder = CameraEncoder(cfg.student)
        self.count = cfg.waypoints.count
        self.head = nn.Sequential(nn.Linear(cfg.student.features, cfg.hidden), nn.ReLU(inplace=True),
                                  nn.Linear(cfg.hidden, 2 * self.count))

    def forward(self, image: torch.Tensor, route_map: torch.Tensor, speed: torch.Tensor) -> torch.Tensor:
        joint, _ = self.encoder(image, route_map, speed)
        return self.head(joint).view(-1, self.count, 2)


PRIVILEGED = ("bev", "route_map", "speed")  # what the teacher reads


class Lbc(TeacherStudent):
    fields = ("image", "route_map", "speed", "bev", "route")
    inputs = ("image", "route_map", "speed")
    # Its released agent's desired speed is the mean spacing of all the waypoints, not of the first
    # ones: from a standstill the first intervals are short even when the plan is to leave.
    speed_intervals = None

    def __init__(self, cfg: LbcConfig, sensors) -> None:
        super().__init__()
        self.cfg, self.teacher_share, self.on_policy = cfg, cfg.teacher_share, cfg.on_policy
        self.teacher = MapTeacher(cfg, sensors)
        self.student = CameraStudent(cfg)

    def window(self, T: int) -> int:
        return self.cfg.waypoints.window(T)

    def act(self, image: torch.Tensor, route_map: torch.Tensor, speed: torch.Tensor) -> dict[str, torch.Tensor]:
        return {"waypoints": self.student(image, route_map, speed)}

    def forward(self, batch: dict[str, torch.Tensor]) -> dict[str, torch.Tensor]:
        """Teacher and student waypoints of the acting frames: (B * T, K, 2) each."""
        T = self.cfg.waypoints.acting(batch)
        return {"teacher": self.teacher(*(frames_of(batch, k, T) for k in PRIVILEGED)),
                "student": self.student(*(frames_of(batch, k, T) for k in self.inputs))}

    def losses(self, batch: dict[str, torch.Tensor]) -> dict[str, torch.Tensor]:
        T = self.cfg.waypoints.acting(batch)
        privileged = [frames_of(batch, k, T) for k in PRIVILEGED]
        if self.teaching:  # stage 1: the teacher learns the recorded trajectory
            error = (self.teacher(*privileged).float() - self.cfg.waypoints.targets(batch, T)).abs().mean()
            return {"teacher": error, "total": error}
        self.teacher.eval()  # stage 2: the student learns the frozen teacher's waypoints
        with torch.no_grad():
            target = self.teacher(*privileged).float()
        error = (self.student(*(frames_of(batch, k, T) for k in self.inputs)).float() - target).abs().mean()
        return {"student": error, "total": error}

    def validation(self, batch: dict[str, torch.Tensor]) -> dict[str, float]:
        """Both stages' waypoint errors against the recorded trajectory."""
        out = self(batch)
        truth = self.cfg.waypoints.targets(batch, self.cfg.waypoints.acting(batch))
        scores = waypoint_scores(out["student"], truth)
        scores.update({f"teacher_{k}": v for k, v in waypoint_scores(out["teacher"], truth).items()})
        return scores
