"""python -m benchmark.diagnostics.sensitivity --checkpoint RUN [--windows N]: what a trained MILE's actions
and embedding depend on.

A world model that drives from the route map alone scores like a lane keeper, and its validation
L1 does not show it, nor one that copies its previous action (the RSSM's a_{t-1}, `executed`).
Here each input (camera image, route map, speed, previous actions) is blanked in turn on the
run's held-out windows, and the mean change of the acceleration and steering outputs is printed
beside their spread over the windows, with the change of the embedding x_t relative to its spread;
the action L1 of a policy that copies its previous executed action, beside the model's; and, for
a lifting encoder, the scale of the lifted camera features against the route channels they are
concatenated with, and the entropy of the depth distribution; and for the RSSM, how much of the
frame its stochastic state s carries: the posterior's sigma against the spread of its mean over
the frames, the KL to the prior (the nats a frame adds), and the BEV IoU decoded from the sampled
state against that from the posterior's mean. A posterior whose mean hardly moves under its own
noise passes the decoder and the policy a few nats of each frame, whatever the camera path sees.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
from pathlib import Path

os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")  # before torch starts its thread pool

import torch  # noqa: E402

from benchmark.data.collection import collect  # noqa: E402
from benchmark.data.dataset import FIELDS, SequenceDataset  # noqa: E402
from benchmark.evaluate.agents import CheckpointError, load_checkpoint  # noqa: E402
from benchmark.train.loop import collate, sequence_length, split_shards  # noqa: E402

INPUTS = ("image", "route_map", "speed", "executed")


def embedding(model, batch: dict[str, torch.Tensor]) -> torch.Tensor:
    return model.embed(batch["image"].flatten(0, 1), batch["route_map"].flatten(0, 1),
                       batch["speed"].flatten(0, 1))[0].float().flatten(1)


def sensitivity(model, batch: dict[str, torch.Tensor]) -> dict[str, dict[str, float]]:
    """{"spread": std of each action output over the frames, INPUT: mean |change| of each action
    output and of the embedding (over its per-dimension std) when INPUT is all zeros}."""
    with torch.no_grad():
        action, x = model(batch)["action"].float(), embedding(model, batch)
        scale = x.std(0).mean().clamp_min(1e-12)
        out = {"spread": {"acceleration": float(action[:, 0].std()), "steering": float(action[:, 1].std())}}
        for name in INPUTS:
            blank = {**batch, name: torch.zeros_like(batch[name])}
            change = (model(blank)["action"].float() - action).abs().mean(0)
            out[name] = {"acceleration": float(change[0]), "steering": float(change[1]),
                         "embedding": float((embedding(model, blank) - x).abs().mean() / scale)}
    return out


def copy_error(model, batch: dict[str, torch.Tensor]) -> dict[str, float]:
    """Action L1 (summed over the two components) on the frames after each window's first: of a
    policy that copies the previous executed action, and of the model."""
    with torch.no_grad():
        B, T = batch["action"].shape[:2]
        action = model(batch)["action"].float().view(B, T, 2)[:, 1:]
    label = batch["action"][:, 1:].float()
    return {"copy": float((batch["executed"][:, :-1].float() - label).abs().sum(-1).mean()),
            "model": float((action - label).abs().sum(-1).mean())}


def lift_statistics(model, batch: dict[str, torch.Tensor]) -> dict[str, float] | None:
    """Mean |lifted feature| over the BEV grid, mean |route feature|, and the depth distribution's
    mean entropy (nats; uniform is log D): None for the no-3D encoder."""
    enc = model.encoder
    if not enc.cfg.lift:
        return None
    with torch.no_grad():
        image = batch["image"].flatten(0, 1)
        features, logits = enc.image(model.normalise(image))
        depth = logits.softmax(dim=1)  # the image head gives the depth logits (the depth loss reads them)
        lifted = enc.splat(features, depth)
        route = model.route_feature(batch["route_map"].flatten(0, 1))
        entropy = -(depth.float() * depth.float().clamp_min(1e-12).log()).sum(1).mean()
    return {"lifted": float(lifted.abs().mean()), "route": float(route.abs().mean()), "depth_entropy": float(entropy),
            "uniform": math.log(depth.shape[1])}


def latent_channel(model, batch: dict[str, torch.Tensor]) -> dict[str, float] | None:
    """The posterior's mean sigma, the std of its mean over the frames (per dimension, averaged),
    the KL to the prior in nats a frame, and the BEV IoU (mean over the classes present) decoded
    from the posterior sample and from its mean, and the sample's per-class IoU at each frame of the
    window; None for a model without an RSSM."""
    from benchmark.models.losses import gaussian_kl
    from benchmark.sensors.bev import CLASSES
    from benchmark.train.loop import bev_iou, count_bev

    if getattr(model, "rssm", None) is None or "bev" not in batch:
        return None
    B, T = batch["image"].shape[:2]
    out = {}
    with torch.no_grad():
        emb, route = model.embed(batch["image"].flatten(0, 1), batch["route_map"].flatten(0, 1),
                                 batch["speed"].flatten(0, 1))
        emb_t = emb.view(B, T, *emb.shape[1:]).transpose(0, 1)  # (T, B, E)
        actions = batch["executed"].transpose(0, 1).float()  # (T, B, 2)
        for sample in (True, False):
            torch.manual_seed(0)
            rollout = model.rssm(emb_t, actions, sample=sample)
            latent = model.latent(rollout.h, rollout.s).transpose(0, 1).flatten(0, 1)  # (B*T, L)
            logits = model.heads(latent, route)["bev"]["segmentation"][-1]
            logits = logits.view(B, T, *logits.shape[1:])
            frames = [(torch.zeros(len(CLASSES)), torch.zeros(len(CLASSES))) for _ in range(T)]
            for t, (inter, union) in enumerate(frames):
                count_bev(logits[:, t], batch["bev"][:, t], inter, union)
            inter, union = sum(i for i, _ in frames), sum(u for _, u in frames)  # the whole window's
            out["iou_sample" if sample else "iou_mean"] = bev_iou(inter, union)["val_bev_iou"]
            if sample:  # by the frame's place in its window: what the state keeps once it has a past
                out["iou_by_frame"] = [bev_iou(i, u).get("val_bev_iou_by_class", {}) for i, u in frames]
        post, prior = rollout.posterior, rollout.prior  # (T, B, S...) of the mean's rollout, the loop's last
        out["sigma"] = float(post.sigma.float().mean())
        out["mu_spread"] = float(post.mu.float().flatten(0, 1).flatten(1).std(0).mean())
        out["kl"] = float(gaussian_kl(post, prior).float().flatten(2).sum(-1).mean())
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m benchmark.diagnostics.sensitivity", description=__doc__.split("\n\n")[0])
    ap.add_argument("--checkpoint", required=True, help="a run folder of benchmark.train (MILE)")
    ap.add_argument("--windows", type=int, default=128, help="held-out windows to probe")
    args = ap.parse_args(argv)
    torch.set_num_threads(2)
    try:
        model, profile, cfg = load_checkpoint(args.checkpoint)
    except CheckpointError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    if not hasattr(model, "embed"):
        print(f"error: {args.checkpoint} is a {cfg.model.name} run; the probe reads MILE's embedding", file=sys.stderr)
        return 2
    root = collect(profile.data, Path(cfg.data_root), quiet=True)
    _, val = split_shards(root)
    T = sequence_length(cfg)
    data = SequenceDataset(root, T, stride=T, fields=FIELDS, shards=val or None, view=model.view)
    step = max(1, len(data) // args.windows)
    batch = collate([data[i] for i in range(0, len(data), step)][: args.windows], torch.device("cpu"))
    result = sensitivity(model, batch)
    spread = result.pop("spread")
    print(f"{args.checkpoint}: {batch['image'].shape[0]} held-out windows of {T} frames")
    print(f"  {'input blanked':14s} {'d acceleration':>15s} {'d steering':>11s} {'d embedding':>12s}")
    for name, row in result.items():
        print(f"  {name:14s} {row['acceleration']:15.4f} {row['steering']:11.4f} {row['embedding']:12.3f}")
    print(f"  {'(spread)':14s} {spread['acceleration']:15.4f} {spread['steering']:11.4f}")
    copy = copy_error(model, batch)
    print(f"action L1 after each window's first frame: copying the previous executed action {copy['copy']:.4f}, "
          f"the model {copy['model']:.4f}")
    lift = lift_statistics(model, batch)
    if lift:
        route = f"{lift['route']:.4f}" if model.cfg.route_to_encoder else "zeroed (model.route_to_encoder=false)"
        print(f"lifted features mean |.| {lift['lifted']:.4f}, route channels {route}; depth entropy "
              f"{lift['depth_entropy']:.2f} nats (uniform {lift['uniform']:.2f})")
    latent = latent_channel(model, batch)
    if latent:
        print(f"stochastic state: posterior sigma {latent['sigma']:.3f} over a mean that spreads {latent['mu_spread']:.3f} "
              f"between frames; KL to the prior {latent['kl']:.2f} nats a frame; BEV IoU decoded from the sample "
              f"{latent['iou_sample']:.3f}, from the posterior's mean {latent['iou_mean']:.3f}")
        # "-": a class neither predicted nor labelled in that frame, whose IoU is undefined, not 0
        by_frame = ", ".join(" / ".join(f"{by[c]:.3f}" if c in by else "-" for c in ("vehicle", "red_light", "road"))
                             for by in latent["iou_by_frame"])
        print(f"BEV IoU by frame of the window (vehicle / red light / road; - where absent): {by_frame}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
