"""MILE: the observation encoder (with 3D lifting), the RSSM world model, the policy and the
BEV decoder, assembled; and its training losses. Each part lives in its own module.

Ablation switches are config fields: `encoder.lift` (no 3D), `recurrent` (single frame, no
RSSM, T = 1), `losses.kl` = 0 (no prior/posterior matching), `losses.segmentation` = 0 (no
segmentation), `rssm.spatial` (C x H x W latent states with a convolutional GRU).
`on_policy` adds DAgger rounds after the offline training, and `speed_input` = False zeroes the
speed m_t (a probe of inertia: a car that reads its own speed learns that standing still goes on),
`route_to_encoder` = False keeps the route out of the latent (the policy reads r_t), so that
the BEV decoder can only draw the scene from the camera, `losses.start_weight` weights the
action loss of the frames that leave a stop (`losses.brake_weight` those that brake while moving),
`losses.depth` supervises lift-splat's depth head with the camera's depth (it reads the data
set's depth field, `+data.depth=true`), and `losses.light` adds a head for the ego's own light
on the latent state; the paper has none of these. The small profile
trains with four on-policy rounds (their braking labels at standstill held: `on_policy.standstill_hold`),
`start_weight` 5 and `brake_weight` 5 (benchmark/conf/sizes/small/mile.yaml):
without them MILE small runs red lights and into braking cars.

`route_to_policy` (our default, docs/deviations.md): the policy reads the route feature r_t beside
[h, s], and the route encoder learns from the action loss alone (the BEV and the posterior see
sg(r_t)). With the released wiring (False) and our 300x smaller data set, the route never reaches
the latent state and the car does not steer.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import torch
from torch import nn

from benchmark.data.dataset import DEPTH, FIELDS
from benchmark.models.decoder import DecoderConfig, StyleDecoder
from benchmark.models.encoder import EncoderConfig, ObservationEncoder
from benchmark.models.lift_splat import LiftConfig, depth_bin
from benchmark.models.losses import LossConfig, action_loss, bev_losses, depth_loss, kl_balancing, light_state
from benchmark.models.on_policy import OnPolicyConfig
from benchmark.models.policy import Policy
from benchmark.models.rssm import Rssm, RssmConfig
from benchmark.models.trainable import Trainable
from benchmark.typed import ConfigError, late

IMAGE_MEAN = (0.485, 0.456, 0.406)
IMAGE_STD = (0.229, 0.224, 0.225)
N_CLASSES = 8


@dataclass(frozen=True)
class MileConfig:
    encoder: EncoderConfig = field(default_factory=EncoderConfig)
    lift: LiftConfig = field(default_factory=LiftConfig)
    rssm: RssmConfig = field(default_factory=RssmConfig)
    decoder: DecoderConfig = field(default_factory=DecoderConfig)
    losses: LossConfig = field(default_factory=LossConfig)
    policy_width: int | None = None  # default: the latent size
    recurrent: bool = True  # False: the single-frame ablation
    squeeze: int = 1024  # spatial latents: width of the pooled vector the policy and styles see
    route_to_policy: bool = True  # policy on [h, s, r_t]; False: on [h, s] (the released code)
    speed_input: bool = late(True)  # False: the speed m_t is zeroed (a probe of inertia, not in the paper)
    route_to_encoder: bool = late(True)  # False: the encoder's route channels zeroed (the policy still reads r_t)
    on_policy: OnPolicyConfig = late(factory=OnPolicyConfig)  # none in the paper: it learns offline
    # The released code's: BEV labels the camera cannot see (outside the image's columns, behind it)
    # read as background in the losses and metrics (benchmark.sensors.bev.camera_view). On at small
    # and paper; off at ci, whose records predate it (docs/deviations.md).
    mask_view: bool = late(False)
    # The share of the offline steps that come first on single frames, as many a step as a step's windows
    # hold (its compute unchanged), before the windows: a window's frames, 0.2 s apart, are nearly one
    # scene, and the BEV learns from the scenes a step sees (docs/experiments.md, "Single frames first").
    # The single-frame model (recurrent=false) trains on single frames throughout and ignores it.
    single_frames: float = late(0.0)

    def __post_init__(self) -> None:
        if not 0 <= self.single_frames < 1:
            raise ConfigError(f"model.single_frames: the share of the offline steps on single frames, at least 0 and "
                              f"below 1, got {self.single_frames}")
        if not (self.route_to_encoder or self.route_to_policy):
            raise ConfigError("model.route_to_encoder=false needs model.route_to_policy=true: the route must reach the policy")
        if self.encoder.feature_stride not in (4, 8):
            raise ConfigError(f"model.encoder.feature_stride: 8 (the paper's) or 4, got {self.encoder.feature_stride}")
        if self.losses.depth > 0 and not self.encoder.lift:
            raise ConfigError("model.losses.depth needs model.encoder.lift=true: the no-3D encoder has no depth head")


class Mile(Trainable):
    def __init__(self, cfg: MileConfig, K: np.ndarray, M: np.ndarray, image_shape: tuple[int, int],
                 bev_size: int, route_size: int, view: np.ndarray | None = None,
                 light_strip: np.ndarray | None = None) -> None:
        """`view`: the (bev_size, bev_size) cells the camera sees, whose labels it learns where
        `cfg.mask_view` (benchmark.sensors.bev.camera_view); `light_strip`: the metres ahead of the
        cells where a light is the ego's own, read where `cfg.losses.light` (benchmark.sensors.bev.light_strip)."""
        super().__init__()
        self.cfg, self.on_policy = cfg, cfg.on_policy
        if cfg.mask_view:
            if view is None:
                raise ValueError("model.mask_view needs the camera's view of the BEV grid")
            self.view = view
        if cfg.losses.depth > 0:
            self.fields = (*FIELDS, DEPTH)
        spatial = cfg.rssm.spatial
        enc_cfg = EncoderConfig(**{**cfg.encoder.__dict__, "spatial": spatial})
        self.encoder = ObservationEncoder(enc_cfg, cfg.lift, K, M, image_shape)
        self.route_size = route_size
        if cfg.recurrent:
            embedding = spatial[0] if spatial else cfg.encoder.embedding
            self.rssm = Rssm(cfg.rssm, embedding)
            latent = 2 * spatial[0] if spatial else cfg.rssm.hidden + cfg.rssm.state
        else:
            self.rssm = None
            latent = spatial[0] if spatial else cfg.encoder.embedding
        if spatial:
            self.squeeze = nn.Sequential(nn.Conv2d(latent, 64, 3, 2, 1), nn.ReLU(inplace=True),
                                         nn.AdaptiveAvgPool2d(4), nn.Flatten(), nn.Linear(64 * 16, cfg.squeeze))
            style = cfg.squeeze
        else:
            self.squeeze = None
            style = latent
        self.policy = Policy(style + (cfg.encoder.route_channels if cfg.route_to_policy else 0),
                             width=cfg.policy_width)
        heads = {"segmentation": N_CLASSES, "centre": 1, "offset": 2}
        self.bev_decoder = StyleDecoder(cfg.decoder, style, (bev_size, bev_size), heads,
                                        spatial=(latent, spatial[1]) if spatial else None)
        self.image_decoder = StyleDecoder(cfg.decoder, style, image_shape, {"image": 3}) if cfg.losses.image > 0 else None
        self.light_head = None
        if cfg.losses.light > 0:
            if light_strip is None:
                raise ValueError("model.losses.light needs the BEV grid's strip ahead of the ego")
            self.light_head = nn.Linear(style, 3)
            self.register_buffer("light_strip", torch.from_numpy(light_strip), persistent=False)
        self.register_buffer("mean", torch.tensor(IMAGE_MEAN).view(1, 3, 1, 1), persistent=False)
        self.register_buffer("std", torch.tensor(IMAGE_STD).view(1, 3, 1, 1), persistent=False)

    # ---------------------------------------------------------------- parts
    def normalise(self, image: torch.Tensor) -> torch.Tensor:
        """uint8 image -> the ImageNet-normalised float input of the image encoder."""
        return (image.float() / 255.0 - self.mean) / self.std

    def route_feature(self, route: torch.Tensor) -> torch.Tensor:
        """route map (N, R, R) uint8 -> r_t (N, Cr)."""
        return self.encoder.route(route[:, None].float() / 255.0)

    def embed(self, image: torch.Tensor, route: torch.Tensor, speed: torch.Tensor,
              with_depth: bool = False) -> tuple[torch.Tensor, ...]:
        """image (N, 3, H, W) uint8, route (N, R, R) uint8, speed (N, 1) -> the embedding x_t (N, E)
        or (N, C, h, w), and the route feature r_t (N, Cr) that the policy reads; `with_depth`:
        and the depth head's logits (N, D, H/8, W/8)."""
        x = self.normalise(image)
        r = self.route_feature(route)
        speed = speed.float() if self.cfg.speed_input else torch.zeros_like(speed, dtype=torch.float32)
        seen = r.detach() if self.cfg.route_to_policy else r  # what the encoder's route channels get
        if not self.cfg.route_to_encoder:
            seen = torch.zeros_like(r)
        if with_depth:
            emb, logits = self.encoder(x, seen, speed, with_depth=True)
            return emb, r, logits
        return self.encoder(x, seen, speed), r

    def heads(self, latent: torch.Tensor, route: torch.Tensor, decode: bool = True) -> dict:
        """latent (N, L) or (N, 2C, h, w), route feature (N, Cr) -> action (N, 2) and, if
        `decode`, BEV outputs; with the light head, its logits (N, 3)."""
        style = latent if self.squeeze is None else self.squeeze(latent)
        policy_in = torch.cat([style, route.to(style.dtype)], dim=-1) if self.cfg.route_to_policy else style
        out = {"action": self.policy(policy_in)}
        if self.light_head is not None:
            out["light"] = self.light_head(style)
        if decode:
            out["bev"] = self.bev_decoder(style, None if self.squeeze is None else latent)
            if self.image_decoder is not None:
                out["image"] = self.image_decoder(style)["image"][-1]
        return out

    @staticmethod
    def latent(h: torch.Tensor, s: torch.Tensor) -> torch.Tensor:
        return torch.cat([h, s], dim=-3 if h.dim() >= 4 else -1)

    # ---------------------------------------------------------------- training
    def forward(self, batch: dict[str, torch.Tensor], decode: bool = True) -> dict:
        """batch: image (B, T, 3, H, W), route_map (B, T, R, R), speed (B, T, 1), executed (B, T, 2)
        -> action (B*T, 2), latent (B*T, L), the prior and posterior, (if `decode` and a loss
        needs them) the BEV outputs, and with the depth loss the depth logits (B*T, D, h, w).

        The world model transitions with the action the car executed (the dynamics it observed),
        the policy learns the expert's label: the two differ where the collection perturbed the
        command or the model drove, and a label fed back as the previous action would let the
        policy copy it (its own action is what it gets in closed loop)."""
        B, T = batch["image"].shape[:2]
        emb, route, *depth = self.embed(batch["image"].flatten(0, 1), batch["route_map"].flatten(0, 1),
                                        batch["speed"].flatten(0, 1), with_depth=self.cfg.losses.depth > 0)
        out = {"depth": depth[0]} if depth else {}  # emb (B*T, E), route (B*T, Cr)
        if self.rssm is None:
            latent = emb
        else:
            emb_t = emb.view(B, T, *emb.shape[1:]).transpose(0, 1)  # (T, B, E)
            actions = batch["executed"].transpose(0, 1).float()  # (T, B, 2)
            rollout = self.rssm(emb_t, actions, dropout=self.training)
            out["prior"], out["posterior"] = rollout.prior, rollout.posterior
            latent = self.latent(rollout.h, rollout.s).transpose(0, 1).flatten(0, 1)  # (B*T, L)
        out["latent"] = latent
        decode = decode and (self.cfg.losses.segmentation > 0 or self.cfg.losses.centre > 0)
        out.update(self.heads(latent, route, decode=decode))
        return out

    def single_frame_steps(self, steps: int) -> int:
        """0 for the single-frame model, which trains on single frames throughout."""
        return round(self.cfg.single_frames * steps) if self.cfg.recurrent else 0

    def losses(self, batch: dict[str, torch.Tensor]) -> dict[str, torch.Tensor]:
        cfg = self.cfg.losses
        out = self(batch)
        target = batch["action"].flatten(0, 1).float()
        losses = {"action": action_loss(out["action"], target, batch["speed"].flatten(0, 1)[:, 0].float(), cfg)}
        if "bev" in out:
            bev = bev_losses(out["bev"], batch["bev"].flatten(0, 1).long(), batch["centre"].flatten(0, 1).float() / 255.0,
                             batch["offset"].flatten(0, 1).float(), cfg)
            losses.update(bev)
        if "prior" in out:
            losses["kl"] = kl_balancing(out["posterior"], out["prior"], cfg.kl_balancing)
        if "image" in out:
            image = batch["image"].flatten(0, 1).float() / 255.0
            losses["image"] = (out["image"].float() - image).abs().mean()
        if "depth" in out:
            losses["depth"] = depth_loss(out["depth"], depth_bin(self.cfg.lift, batch[DEPTH].flatten(0, 1)))
        if "light" in out:
            state = light_state(batch["bev"].flatten(0, 1).long(), self.light_strip)
            losses["light"] = torch.nn.functional.cross_entropy(out["light"].float(), state)
        weights = {"action": cfg.action, "segmentation": cfg.segmentation, "centre": cfg.centre,
                   "offset": cfg.offset, "kl": cfg.kl, "image": cfg.image, "depth": cfg.depth, "light": cfg.light}
        losses["total"] = sum(weights[k] * v for k, v in losses.items())
        return losses
