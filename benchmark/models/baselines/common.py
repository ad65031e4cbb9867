"""Parts the baselines share: the camera + route + speed encoder (CILRS, the LBC student, the
Roach student), the privileged BEV input of the teachers (LBC, Roach), resampling between the
sensors' ego-centred grids, waypoint targets and scores, and the teacher -> student schedule."""

from __future__ import annotations

import math
from dataclasses import dataclass

import torch
import torch.nn.functional as F
from torch import nn

from benchmark.models.blocks import ResNet
from benchmark.models.encoder import SPEED_SCALE, RouteEncoder
from benchmark.models.mile import IMAGE_MEAN, IMAGE_STD, N_CLASSES
from benchmark.models.on_policy import OnPolicyConfig
from benchmark.models.baselines.targets import FRAME_SECONDS, waypoints
from benchmark.models.trainable import OFFLINE, Phase, Trainable
from benchmark.sensors.frames import grid_centres, to_pixels


def normalise(image: torch.Tensor) -> torch.Tensor:
    """uint8 (N, 3, H, W) -> ImageNet-normalised float, as MILE's encoder sees it."""
    mean = image.new_tensor(IMAGE_MEAN, dtype=torch.float32).view(1, 3, 1, 1)
    std = image.new_tensor(IMAGE_STD, dtype=torch.float32).view(1, 3, 1, 1)
    return (image.float() / 255.0 - mean) / std


def frames_of(batch: dict[str, torch.Tensor], key: str, frames: int) -> torch.Tensor:
    """The first `frames` frames of a batch field, flattened: (B, W, ...) -> (B * frames, ...)."""
    return batch[key][:, :frames].flatten(0, 1)


@dataclass(frozen=True)
class PerceptionConfig:
    widths: tuple[int, ...] = (64, 128, 256, 512)  # ResNet stage widths
    blocks: tuple[int, ...] = (3, 4, 6, 3)  # ResNet-34, as CILRS, the LBC student and Roach's IL agent
    route_channels: int = 64
    speed_channels: int = 64
    features: int = 512  # the joint feature the heads read


class CameraEncoder(nn.Module):
    """Image (ResNet, pooled), route map and speed -> a joint feature. The route map stands in for
    the published agents' high-level command: it is the navigation input MILE gets too."""

    def __init__(self, cfg: PerceptionConfig) -> None:
        super().__init__()
        self.image = ResNet(3, cfg.widths, cfg.blocks)
        self.route = RouteEncoder(cfg.route_channels)
        self.speed = nn.Sequential(nn.Linear(1, cfg.speed_channels), nn.ReLU(inplace=True),
                                   nn.Linear(cfg.speed_channels, cfg.speed_channels))
        self.fuse = nn.Sequential(nn.Linear(cfg.widths[-1] + cfg.route_channels + cfg.speed_channels, cfg.features),
                                  nn.ReLU(inplace=True))

    def forward(self, image: torch.Tensor, route_map: torch.Tensor, speed: torch.Tensor
                ) -> tuple[torch.Tensor, torch.Tensor]:
        """image (N, 3, H, W) uint8, route_map (N, R, R) uint8, speed (N, 1) m/s ->
        (joint feature (N, F), image feature alone (N, C), for heads that must not see the speed)."""
        pooled = self.image(normalise(image))[-1].mean(dim=(2, 3))  # (N, C)
        joint = torch.cat([pooled, self.route(route_map[:, None].float() / 255.0),
                           self.speed(speed.float() / SPEED_SCALE)], dim=1)
        return self.fuse(joint), pooled


class Regrid(nn.Module):
    """Resample a map on one ego-centred grid (size, resolution, behind: benchmark.sensors.frames)
    onto another, e.g. the route map or the lidar histogram onto the BEV labels' grid."""

    def __init__(self, source: tuple[int, float, float], target: tuple[int, float, float]) -> None:
        super().__init__()
        centres = grid_centres(*target)  # (S, S, 2) ego metres of the target cells
        pixels = to_pixels(centres, *source)  # (S, S, 2) (column, row) in the source
        grid = 2.0 * pixels / source[0] - 1.0  # grid_sample's [-1, 1], align_corners=False
        self.register_buffer("grid", torch.tensor(grid, dtype=torch.float32)[None], persistent=False)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """(N, C, s, s) -> (N, C, S, S), zero outside the source."""
        grid = self.grid.expand(x.shape[0], -1, -1, -1).to(x.dtype)
        return F.grid_sample(x, grid, mode="bilinear", padding_mode="zeros", align_corners=False)


def geometry(sensor) -> tuple[int, float, float]:
    """(size, resolution, behind) of a grid sensor's config (BEV, route map, lidar)."""
    return sensor.size, sensor.resolution, sensor.behind


class PrivilegedInput(nn.Module):
    """The teachers' input: the ground-truth BEV labels one-hot (8 channels) and the route drawn
    on the same grid (Roach's and LBC's privileged maps both carry the route)."""

    channels = N_CLASSES + 1

    def __init__(self, sensors) -> None:
        super().__init__()
        self.route = Regrid(geometry(sensors.route), geometry(sensors.bev))

    def forward(self, bev: torch.Tensor, route_map: torch.Tensor) -> torch.Tensor:
        """bev (N, S, S) uint8 classes, route_map (N, R, R) uint8 -> (N, 9, S, S)."""
        onehot = F.one_hot(bev.long(), N_CLASSES).permute(0, 3, 1, 2).float()
        return torch.cat([onehot, self.route(route_map[:, None].float() / 255.0)], dim=1)


@dataclass(frozen=True)
class WaypointConfig:
    count: int = 4  # waypoints predicted
    stride: int = 2  # frames between waypoints (0.4 s at 5 Hz: TransFuser's 0.5 s on our rate)

    @property
    def interval(self) -> float:
        return self.stride * FRAME_SECONDS

    @property
    def horizon(self) -> int:
        return self.count * self.stride

    def window(self, T: int) -> int:
        """Frames per training item: T frames to act on and the future frames of the last one."""
        return T + self.horizon

    def acting(self, batch: dict[str, torch.Tensor]) -> int:
        """How many frames of the batch's windows are acted on: the rest are their future."""
        return batch["speed"].shape[1] - self.horizon

    def targets(self, batch: dict[str, torch.Tensor], T: int) -> torch.Tensor:
        """(B * T, count, 2) future ego positions of the first T frames of each window."""
        return waypoints(batch, T, self.count, self.stride)


def waypoint_scores(predicted: torch.Tensor, target: torch.Tensor) -> dict[str, float]:
    """Average and final displacement errors (m) of waypoints (N, K, 2)."""
    error = (predicted.float() - target).norm(dim=-1)  # (N, K)
    return {"waypoint_ade": float(error.mean()), "waypoint_fde": float(error[:, -1].mean())}


class TeacherStudent(Trainable):
    """A privileged teacher trained first, then frozen while its student learns from its outputs
    (LBC's two stages, Roach's coach and IL agent), inside one model and one training loop: the
    loop reports the share of training done (`set_progress`), the model switches at
    `teacher_share`. On-policy rounds (`on_policy`) follow as further student phases, each after
    its data is collected (benchmark/train/loop.py)."""

    teacher_share: float
    on_policy: OnPolicyConfig
    progress: float = 0.0

    def set_progress(self, progress: float) -> None:
        self.progress = progress

    @property
    def teaching(self) -> bool:
        """True while the teacher learns, False once the student does. The idle network gets no
        gradient, so AdamW leaves its weights as they are."""
        return self.progress < self.teacher_share

    def phases(self, steps: int) -> list[Phase]:
        """The teacher's, the student's and each on-policy round's phases (`teaching` is
        step / steps < teacher_share, so the teacher has the first ceil(share x steps); the rounds
        come after `steps`)."""
        switch = math.ceil(self.teacher_share * steps)
        return [Phase("teacher", OFFLINE, 0, switch), Phase("student", OFFLINE, switch, steps),
                *self.on_policy_phases(steps)]


def spatial_softargmax(heatmaps: torch.Tensor) -> torch.Tensor:
    """(N, K, H, W) logits -> (N, K, 2) expected (column, row) pixel coordinates (LBC's heads)."""
    N, K, H, W = heatmaps.shape
    p = heatmaps.float().flatten(2).softmax(-1).view(N, K, H, W)
    cols = torch.arange(W, device=p.device, dtype=p.dtype) + 0.5
    rows = torch.arange(H, device=p.device, dtype=p.dtype) + 0.5
    return torch.stack([(p.sum(2) * cols).sum(-1), (p.sum(3) * rows).sum(-1)], dim=-1)


def pixels_to_ego(pixels: torch.Tensor, size: int, resolution: float, behind: float) -> torch.Tensor:
    """(..., 2) continuous (column, row) of a grid -> ego (x forward, y left), inverse of `to_pixels`."""
    x = (size - pixels[..., 1]) * resolution - behind
    y = (size / 2 - pixels[..., 0]) * resolution
    return torch.stack([x, y], dim=-1)

