"""LAV, Learning from All Vehicles (Chen & Krähenbühl, 2022): perception lifts the camera to the
BEV and fuses it with the lidar BEV, supervised by BEV segmentation and object-centre heatmaps;
a motion planner reads the BEV features around each vehicle and predicts its future trajectory
under several modes (LAV: one per high-level command), trained on the futures of every vehicle
in the scene, not only the ego's, so each frame gives up to nine trajectories of supervision.
For the ego a route-conditioned selector picks the mode (the command's role). The controller
follows the ego's plan with PID and brakes when another detected agent's predicted path comes
within reach of it (LAV's collision check).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import torch
import torch.nn.functional as F
from torch import nn

from benchmark.models.baselines.common import Regrid, WaypointConfig, frames_of, geometry, normalise, waypoint_scores
from benchmark.models.baselines.targets import vehicle_futures
from benchmark.models.blocks import ResNet
from benchmark.models.encoder import SPEED_SCALE, EncoderConfig, ImageEncoder, RouteEncoder
from benchmark.models.lift_splat import LiftConfig, LiftSplat
from benchmark.models.losses import LossConfig
from benchmark.models.mile import N_CLASSES
from benchmark.models.trainable import Trainable
from benchmark.sensors.camera import extrinsics, intrinsics


@dataclass(frozen=True)
class LavConfig:
    widths: tuple[int, ...] = (64, 128, 256, 512)  # camera ResNet-18 (LAV: ResNet-18 with PointPainting)
    feature_channels: int = 64  # lifted camera features
    lift: LiftConfig = field(default_factory=LiftConfig)
    bev_widths: tuple[int, ...] = (64, 128, 256, 256)  # the fused BEV backbone
    roi_cells: int = 4  # samples per side of each agent's feature crop
    roi_metres: float = 12.8  # side of the crop
    modes: int = 3  # trajectories per agent (LAV: one per command)
    hidden: int = 256
    route_channels: int = 64
    waypoints: WaypointConfig = field(default_factory=WaypointConfig)
    segmentation: float = 1.0  # loss weights
    centre: float = 20.0
    mode_loss: float = 0.1
    collision_radius: float = 2.5  # m: another agent's predicted path this close to the plan brakes
    detection_threshold: float = 0.5  # centre heatmap peak that counts as an agent


def ego_pixels(points: torch.Tensor, grid: tuple[int, float, float]) -> torch.Tensor:
    """(..., 2) ego metres -> grid_sample's normalised (x = column, y = row) coordinates of a grid."""
    size, resolution, behind = grid
    col = size / 2 - points[..., 1] / resolution
    row = size - (points[..., 0] + behind) / resolution
    return torch.stack([2 * col / size - 1, 2 * row / size - 1], dim=-1)


class Perception(nn.Module):
    """Camera lifted to the BEV (MILE's lift-splat) + the lidar histogram on the same grid -> BEV
    features at half the grid's resolution, with segmentation and centre heads."""

    def __init__(self, cfg: LavConfig, sensors) -> None:
        super().__init__()
        camera = sensors.camera
        h, w = camera.shape
        self.image = ImageEncoder(EncoderConfig(widths=cfg.widths, feature_channels=cfg.feature_channels),
                                  cfg.lift.depth_bins)
        self.splat = LiftSplat(cfg.lift, intrinsics(camera), extrinsics(camera), (h // 8, w // 8))
        self.grid = (cfg.lift.grid, cfg.lift.resolution, cfg.lift.behind)
        self.lidar = Regrid(geometry(sensors.lidar), self.grid)
        b = cfg.bev_widths
        self.backbone = ResNet(cfg.feature_channels + 2, b, stem_stride=2, strides=(1, 2, 2, 1))
        self.lateral = nn.ModuleList(nn.Conv2d(c, b[0], 1) for c in b)
        self.segmentation = nn.Conv2d(b[0], N_CLASSES, 1)
        self.centre = nn.Conv2d(b[0], 1, 1)
        self.labels_grid = geometry(sensors.bev)
        self.labels = Regrid(self.grid, self.labels_grid)  # head outputs onto the labels' grid

    def forward(self, image: torch.Tensor, lidar: torch.Tensor) -> dict[str, torch.Tensor]:
        """image (N, 3, H, W) uint8, lidar (N, 2, L, L) counts -> features (N, C, G/2, G/2) and
        segmentation logits (N, 8, S, S), centre heatmap (N, 1, S, S) on the labels' grid."""
        features, depth = self.image(normalise(image))
        bev = self.splat(features, depth.softmax(dim=1))  # (N, Cf, G, G); the encoder gives logits
        points = self.lidar(lidar.float().clamp(max=5) / 5)  # (N, 2, G, G)
        stages = self.backbone(torch.cat([bev, points.to(bev.dtype)], dim=1))
        size = stages[0].shape[-2:]
        x = sum(F.interpolate(lat(s), size=size, mode="bilinear", align_corners=False)
                for lat, s in zip(self.lateral, stages))
        return {"features": x, "segmentation": self.labels(self.segmentation(x)),
                "centre": self.labels(self.centre(x).sigmoid())}


class Planner(nn.Module):
    """Shared by every agent: its BEV feature crop (and the speed, known for the ego only) ->
    `modes` trajectories of K waypoints in the ego frame, relative to the agent, and mode logits."""

    def __init__(self, cfg: LavConfig, channels: int, grid: tuple[int, float, float]) -> None:
        super().__init__()
        self.cfg, self.grid = cfg, grid
        r = cfg.roi_cells
        offsets = (torch.arange(r) + 0.5) / r * cfg.roi_metres - cfg.roi_metres / 2
        self.register_buffer("offsets", torch.stack(torch.meshgrid(offsets.flip(0), offsets.flip(0), indexing="ij"),
                                                    dim=-1), persistent=False)  # (r, r, 2): x, y of the crop
        K, M = cfg.waypoints.count, cfg.modes
        self.net = nn.Sequential(nn.Linear(channels * r * r + 2, cfg.hidden), nn.ReLU(inplace=True),
                                 nn.Linear(cfg.hidden, cfg.hidden), nn.ReLU(inplace=True),
                                 nn.Linear(cfg.hidden, M * K * 2 + M))

    def crops(self, features: torch.Tensor, positions: torch.Tensor) -> torch.Tensor:
        """features (N, C, g, g), positions (N, A, 2) ego metres -> (N, A, C * r * r)."""
        N, A = positions.shape[:2]
        r = self.cfg.roi_cells
        points = positions[:, :, None, None] + self.offsets  # (N, A, r, r, 2)
        grid = ego_pixels(points, self.grid).view(N, A * r, r, 2).to(features.dtype)
        crop = F.grid_sample(features, grid, mode="bilinear", padding_mode="zeros", align_corners=False)
        return crop.view(N, -1, A, r, r).permute(0, 2, 1, 3, 4).flatten(2)  # (N, A, C r r)

    def forward(self, features: torch.Tensor, positions: torch.Tensor, speed: torch.Tensor
                ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """positions (N, A, 2) with the ego first, speed (N, 1) ->
        (trajectories (N, A, M, K, 2) in the ego frame, mode logits (N, A, M), crops (N, A, D))."""
        N, A = positions.shape[:2]
        crops = self.crops(features, positions)
        known = torch.zeros(N, A, 2, device=crops.device, dtype=crops.dtype)
        known[:, 0, 0] = (speed[:, 0] / SPEED_SCALE).to(crops.dtype)
        known[:, 0, 1] = 1.0
        out = self.net(torch.cat([crops, known], dim=-1)).float()
        M, K = self.cfg.modes, self.cfg.waypoints.count
        paths = out[..., : M * K * 2].view(N, A, M, K, 2).cumsum(dim=3) + positions[:, :, None, None]
        return paths, out[..., M * K * 2:], crops


class Lav(Trainable):
    acts_in_batches = False  # act() reads one frame: each has its own number of detected agents
    fields = ("image", "lidar", "speed", "route_map", "route", "vehicles", "bev", "centre")
    inputs = ("image", "lidar", "speed", "route_map")

    def __init__(self, cfg: LavConfig, sensors) -> None:
        super().__init__()
        self.cfg = cfg
        self.perception = Perception(cfg, sensors)
        grid = self.perception.grid
        self.planner = Planner(cfg, cfg.bev_widths[0], grid)
        self.route = RouteEncoder(cfg.route_channels)
        r = cfg.roi_cells
        self.selector = nn.Sequential(nn.Linear(cfg.bev_widths[0] * r * r + cfg.route_channels, cfg.hidden),
                                      nn.ReLU(inplace=True), nn.Linear(cfg.hidden, cfg.modes))
        self.register_buffer("class_weights", torch.tensor(LossConfig().class_weights), persistent=False)  # MILE's

    def window(self, T: int) -> int:
        return self.cfg.waypoints.window(T)

    def plan(self, perceived: dict, positions: torch.Tensor, speed: torch.Tensor, route_map: torch.Tensor) -> dict:
        """Every agent's mode trajectories and the ego's mode choice from its route."""
        paths, logits, crops = self.planner(perceived["features"], positions, speed)
        route = self.route(route_map[:, None].float() / 255.0)
        choice = self.selector(torch.cat([crops[:, 0], route.to(crops.dtype)], dim=-1)).float()  # (N, M)
        return {"paths": paths, "logits": logits, "choice": choice}

    def detect(self, centre: torch.Tensor) -> torch.Tensor:
        """Peaks of one frame's centre heatmap (1, 1, S, S) -> agent positions (A, 2) in ego metres.
        The ego is no label, so every peak is another agent."""
        peaks = (centre == F.max_pool2d(centre, 3, 1, 1)) & (centre > self.cfg.detection_threshold)
        rows, cols = peaks[0, 0].nonzero(as_tuple=True)
        size, resolution, behind = self.perception.labels_grid
        return torch.stack([(size - rows.float() - 0.5) * resolution - behind,
                            (size / 2 - cols.float() - 0.5) * resolution], dim=-1)

    def act(self, image: torch.Tensor, lidar: torch.Tensor, speed: torch.Tensor, route_map: torch.Tensor) -> dict:
        """One frame: the ego's chosen plan (1, K, 2) and whether a detected agent's predicted path
        crosses it (1,)."""
        perceived = self.perception(image, lidar)
        others = self.detect(perceived["centre"])
        positions = torch.cat([torch.zeros(1, 2), others])[None]  # (1, 1 + A, 2)
        out = self.plan(perceived, positions, speed, route_map)
        ego = out["paths"][0, 0, out["choice"][0].argmax()]  # (K, 2)
        likely = out["paths"][0, 1:][torch.arange(len(others)), out["logits"][0, 1:].argmax(-1)]  # (A, K, 2)
        brake = ((likely - ego).norm(dim=-1) < self.cfg.collision_radius).any()  # at the same future time
        return {"waypoints": ego[None], "brake": brake[None]}

    def forward(self, batch: dict[str, torch.Tensor]) -> dict[str, torch.Tensor]:
        """The acting frames with the recorded agents: perception, and every agent's plans."""
        cfg = self.cfg
        T = cfg.waypoints.acting(batch)
        perceived = self.perception(frames_of(batch, "image", T), frames_of(batch, "lidar", T))
        now, futures, valid = vehicle_futures(batch, T, cfg.waypoints.count, cfg.waypoints.stride)
        ego = cfg.waypoints.targets(batch, T)  # (N, K, 2)
        N, K = ego.shape[:2]
        positions = torch.cat([torch.zeros_like(now[:, :1, :2]), now[..., :2]], dim=1)  # (N, 1 + 8, 2), ego first
        size, resolution, behind = self.perception.grid
        x, y = positions.unbind(-1)
        seen = (x > -behind) & (x < size * resolution - behind) & (y.abs() < size * resolution / 2)
        mask = torch.cat([torch.ones_like(valid[:, :1]), valid], dim=1) & seen[..., None]  # (N, A, K)
        out = self.plan(perceived, positions, frames_of(batch, "speed", T), frames_of(batch, "route_map", T))
        return {**perceived, **out, "targets": torch.cat([ego[:, None], futures], dim=1), "mask": mask.float()}

    def losses(self, batch: dict[str, torch.Tensor]) -> dict[str, torch.Tensor]:
        cfg = self.cfg
        out = self(batch)
        T = cfg.waypoints.acting(batch)
        mask = out["mask"]  # (N, A, K)
        error = (out["paths"] - out["targets"][:, :, None]).abs().mean(-1)  # (N, A, M, K)
        per_mode = (error * mask[:, :, None]).sum(-1) / mask.sum(-1).clamp(min=1)[:, :, None]  # (N, A, M)
        best = per_mode.argmin(-1)  # (N, A): winner takes all
        used = mask.sum(-1) > 0
        losses = {
            "plan": per_mode.gather(-1, best[..., None])[..., 0][used].mean(),
            "modes": F.cross_entropy(out["logits"][used], best[used]),
            "choice": F.cross_entropy(out["choice"], best[:, 0]),  # the route picks the ego's mode
            "segmentation": F.cross_entropy(out["segmentation"].float(), frames_of(batch, "bev", T).long(),
                                            weight=self.class_weights),
            "centre": F.mse_loss(out["centre"][:, 0].float(), frames_of(batch, "centre", T).float() / 255.0),
        }
        losses["total"] = (losses["plan"] + cfg.mode_loss * (losses["modes"] + losses["choice"])
                           + cfg.segmentation * losses["segmentation"] + cfg.centre * losses["centre"])
        return losses

    def validation(self, batch: dict[str, torch.Tensor]) -> dict[str, float]:
        """The ego's chosen plan against its recorded future, and the other agents' best mode."""
        out = self(batch)
        ego = out["paths"][torch.arange(len(out["choice"])), 0, out["choice"].argmax(-1)]  # (N, K, 2)
        scores = waypoint_scores(ego, out["targets"][:, 0])
        others = out["mask"][:, 1:]  # (N, 8, K)
        seen = others.sum(-1) > 0
        if seen.any():  # min over modes of each seen car's average displacement
            error = ((out["paths"][:, 1:] - out["targets"][:, 1:, None]).norm(dim=-1) * others[:, :, None]).sum(-1)
            scores["others_min_ade"] = float((error.min(-1).values / others.sum(-1).clamp(min=1))[seen].mean())
        return scores
