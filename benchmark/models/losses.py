"""MILE's losses: action L1, top-k class-weighted cross-entropy on BEV segmentation per scale,
instance centre (MSE) and offset (L1), the balanced KL between posterior and prior, and (off the
paper, optional) the cross-entropy of lift-splat's depth head against the camera's depth and that
of a head for the ego's own light."""

from __future__ import annotations

import math
from dataclasses import dataclass

import torch
import torch.nn.functional as F

from benchmark.models.decoder import SCALES
from benchmark.models.rssm import Gaussian
from benchmark.sensors.bev import GREEN_LIGHT, RED_LIGHT, YELLOW_LIGHT
from benchmark.typed import ConfigError, late


@dataclass(frozen=True)
class LossConfig:
    """MILE's loss weights (the paper's appendix and wayveai/mile's mile/config.py)."""

    action: float = 1.0
    segmentation: float = 0.1  # per scale, times 1/f for the scale 1/f
    segmentation_top_k: float = 0.25  # fraction of hardest pixels averaged
    class_weights: tuple[float, ...] = (1.0, 1.0, 1.0, 2.0, 3.0, 1.0, 1.0, 1.0)
    centre: float = 200.0 * 0.1
    offset: float = 0.01  # 0.1 x 0.1
    kl: float = 1e-3
    kl_balancing: float = 0.75
    image: float = 0.0  # the optional image decoder's L1 reconstruction
    # Off the paper (1 = off): the action loss of the frames where the ego stands and the label
    # accelerates (leaving a stop) times this; such frames are few, and a model that copies its
    # previous action fits every other frame by staying stopped (docs/deviations.md).
    start_weight: float = late(1.0)
    start_speed: float = late(0.5)  # m/s: below it the ego counts as standing
    # Off the paper (1 = off): the action loss of the frames where the ego moves and the label
    # brakes times this; 3.9 % of small's expert frames, so an unweighted L1 fits the cruise's
    # acceleration there (docs/experiments.md, "Where the expert brakes, what MILE small's policy does").
    brake_weight: float = late(1.0)
    # Off the paper (0 = off): BEVDepth's depth supervision of lift-splat's depth head, the
    # cross-entropy of each feature pixel's depth distribution against the bin of the camera's
    # depth there (`depth_loss`), times this weight; needs the data set's depth field (data.depth).
    # On 24k frames the head stays near uniform without it (docs/experiments.md).
    depth: float = late(0.0)
    # Off the paper (0 = off): as InterFuser's traffic-light head, a linear head on the latent state
    # classifies the ego's own light (none, red or yellow, green: `light_state`, from the BEV labels),
    # its cross-entropy times this weight; the BEV's light classes are a few cells of thousands, and a
    # linear probe on MILE small's latent tells red from green at 0.70 within 6 m of the line, where
    # the camera alone tells them at 0.99 (docs/experiments.md, "The braking frames weighted 5x, seed 0").
    light: float = late(0.0)

    def __post_init__(self) -> None:
        for name in ("start_weight", "brake_weight"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ConfigError(f"model.losses.{name}: a weight of the action loss, more than 0 (1 = off), got {value}")
        for name in ("depth", "light"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0):
                raise ConfigError(f"model.losses.{name}: the {name} loss's weight, 0 (off) or more, got {value}")


def weighted_frames(acceleration, speed, start_speed: float):
    """Masks of the frames that leave a stop (standing under `start_speed`, the label accelerating)
    and of those that brake while moving (the label braking): of tensors or of arrays alike."""
    standing = speed < start_speed
    return standing & (acceleration > 0), ~standing & (acceleration < 0)


def action_loss(action: torch.Tensor, target: torch.Tensor, speed: torch.Tensor, cfg: LossConfig) -> torch.Tensor:
    """L1 per component, summed (throttle/brake and steering are two terms in the released code),
    averaged over the frames with the frames that leave a stop and those that brake weighted:
    action, target (N, 2) with the acceleration first, speed (N,) m/s."""
    l1 = (action.float() - target).abs().sum(-1)  # (N,)
    if cfg.start_weight == 1.0 and cfg.brake_weight == 1.0:
        return l1.mean()
    starts, brakes = weighted_frames(target[:, 0], speed, cfg.start_speed)
    weight = torch.where(starts, cfg.start_weight, 1.0)
    weight = torch.where(brakes, cfg.brake_weight, weight)
    return (l1 * weight).sum() / weight.sum()


NO_LIGHT, RED_AHEAD, GREEN_AHEAD = 0, 1, 2


def light_state(bev: torch.Tensor, metres: torch.Tensor) -> torch.Tensor:
    """The ego's own light from BEV labels (N, S, S): the colour of the nearest light cell of the
    strip ahead, whose cells' metres ahead `metres` (S, S) gives (infinite outside it:
    benchmark.sensors.bev.light_strip), as NO_LIGHT, RED_AHEAD (red or yellow) or GREEN_AHEAD (N,)."""
    lit = (bev == GREEN_LIGHT) | (bev == YELLOW_LIGHT) | (bev == RED_LIGHT)
    near, cell = torch.where(lit, metres, torch.inf).flatten(1).min(1)
    colour = bev.flatten(1).gather(1, cell[:, None])[:, 0]
    state = torch.where(colour == GREEN_LIGHT, GREEN_AHEAD, RED_AHEAD)
    return torch.where(torch.isfinite(near), state, NO_LIGHT)


def at_feature_stride(target: torch.Tensor, shape: tuple[int, int]) -> torch.Tensor:
    """Depth bins (N, H/8, W/8), the data's per 8 x 8 pixel block, at a depth head's (h, w): a head at
    stride 4 reads each block's bin at each of its 2 x 2 pixels."""
    factor = shape[-1] // max(target.shape[-1], 1)
    if factor > 1 and target.shape[-2] * factor == shape[-2]:
        target = target.repeat_interleave(factor, -2).repeat_interleave(factor, -1)
    return target


def depth_loss(logits: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
    """Cross-entropy of the depth head, logits (N, D, h, w), against the target bins (N, h, w)
    (`lift_splat.depth_bin`), averaged over the feature pixels. On the full distribution, before
    the splat's top-k: a target bin outside the top k has no weight after it (an infinite loss
    without a gradient), while on all D bins the loss raises it into the top k."""
    target = at_feature_stride(target, logits.shape[-2:])
    if target.shape != logits.shape[:1] + logits.shape[2:]:
        raise ValueError(f"depth targets {tuple(target.shape)} do not match the depth head's "
                         f"{tuple(logits.shape[:1] + logits.shape[2:])}: collected with another camera?")
    return F.cross_entropy(logits.float(), target)


def gaussian_kl(p: Gaussian, q: Gaussian) -> torch.Tensor:
    """KL(p || q) elementwise for diagonal Gaussians."""
    return torch.log(q.sigma / p.sigma) + (p.sigma**2 + (p.mu - q.mu) ** 2) / (2 * q.sigma**2) - 0.5


def kl_balancing(posterior: Gaussian, prior: Gaussian, alpha: float) -> torch.Tensor:
    """alpha KL(sg(post) || prior) + (1 - alpha) KL(post || sg(prior)): summed over latent dims,
    averaged over time and batch. Computed in fp32 (bf16 loses the small differences)."""
    post = Gaussian(posterior.mu.float(), posterior.sigma.float())
    pri = Gaussian(prior.mu.float(), prior.sigma.float())
    sg = lambda g: Gaussian(g.mu.detach(), g.sigma.detach())  # noqa: E731
    kl = alpha * gaussian_kl(sg(post), pri) + (1 - alpha) * gaussian_kl(post, sg(pri))  # (T, B, ...)
    return kl.flatten(2).sum(-1).mean()


def top_k_cross_entropy(logits: torch.Tensor, labels: torch.Tensor, weights: torch.Tensor, k: float) -> torch.Tensor:
    """Class-weighted cross-entropy averaged over the hardest fraction `k` of pixels."""
    ce = F.cross_entropy(logits.float(), labels, weight=weights, reduction="none").flatten(1)  # (N, P)
    n = max(1, int(k * ce.shape[1]))
    return ce.topk(n, dim=1).values.mean()


def downsample_labels(labels: torch.Tensor, f: int) -> torch.Tensor:
    """Nearest (every f-th pixel, centred) labels for the 1/f head."""
    return labels[..., f // 2::f, f // 2::f] if f > 1 else labels


def bev_losses(outputs: dict[str, list[torch.Tensor]], bev: torch.Tensor, centre: torch.Tensor, offset: torch.Tensor,
               cfg: LossConfig) -> dict[str, torch.Tensor]:
    """outputs: heads "segmentation" (N, 8, h, w), "centre" (N, 1, h, w), "offset" (N, 2, h, w) at each scale;
    labels bev (N, S, S) long, centre (N, S, S) in [0, 1], offset (N, 2, S, S) pixels."""
    weights = torch.tensor(cfg.class_weights, device=bev.device)
    seg = centre_loss = offset_loss = bev.new_zeros((), dtype=torch.float32)
    instance = (bev == 3) | (bev == 4)  # vehicle, pedestrian
    for k, f in enumerate(SCALES):
        labels = downsample_labels(bev, f)
        seg = seg + top_k_cross_entropy(outputs["segmentation"][k], labels, weights, cfg.segmentation_top_k) / f
        if f == 1:
            centre_loss = F.mse_loss(outputs["centre"][k][:, 0].float(), centre)
            mask = instance[:, None].expand_as(offset)
            diff = (outputs["offset"][k].float() - offset).abs()
            offset_loss = (diff * mask).sum() / mask.sum().clamp(min=1)
    return {"segmentation": seg, "centre": centre_loss, "offset": offset_loss}
