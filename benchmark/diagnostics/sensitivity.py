"""python -m benchmark.diagnostics.sensitivity --checkpoint RUN [--windows N]: what a trained MILE's actions
and embedding depend on.

A world model that drives from the route map alone scores like a lane keeper, and its validation
L1 does not show it, nor one that copies its previous action (the RSSM's a_{t-1}, `executed`).
Here each input (camera image, route map, speed, previous actions) is blanked in turn on the
run's held-out windows, and the mean change of the acceleration and steering outputs is printed
beside their spread over the windows, with the change of the embedding x_t relative to its spread;
the action L1 of a policy that copies its previous executed action, beside the model's; and, for
a lifting encoder, the scale of the lifted camera features against the route channels they are
concatenated with, and the entropy of the depth distribution.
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
        features, depth = enc.image(model.normalise(image))
        lifted = enc.lift_norm(enc.splat(features, depth))
        route = model.route_feature(batch["route_map"].flatten(0, 1))
        entropy = -(depth.float() * depth.float().clamp_min(1e-12).log()).sum(1).mean()
    return {"lifted": float(lifted.abs().mean()), "route": float(route.abs().mean()), "depth_entropy": float(entropy),
            "uniform": math.log(depth.shape[1])}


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
    data = SequenceDataset(root, T, stride=T, fields=FIELDS, shards=val or None)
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
        print(f"lifted features mean |.| {lift['lifted']:.4f}, route channels {lift['route']:.4f}; depth entropy "
              f"{lift['depth_entropy']:.2f} nats (uniform {lift['uniform']:.2f})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
