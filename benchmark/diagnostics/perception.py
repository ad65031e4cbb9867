"""python -m benchmark.diagnostics.perception [--profile small] [--steps N] [--threads 1] [--seed 0] [--data DIR]
[--json F] [OVERRIDE ...]: how much of the BEV labels MILE's camera path can learn on its own.

MILE small decodes a BEV whose vehicles and lights hardly match the labels, and its depth head
stays near uniform. This trains the camera-to-BEV path alone, with no RSSM, no policy, no route
and no speed: the image encoder, lift-splat, the BEV ResNet and the BEV decoder exactly as `Mile`
builds them at the profile (the single-frame model, `recurrent=false`, with the route and speed
channels of the BEV ResNet's input zeroed), on MILE's top-k class-weighted segmentation loss, with
the training loop's optimiser, schedule, batch (batch_size x sequence_length frames), precision
and kernels, on the profile's expert data (its labels out of the camera's view read as background
where the profile's MILE has `mask_view`). It prints the held-out BEV IoU per class (the training
log's `val_bev_iou_by_class`) and the depth head's mean entropy as a fraction of log D. IoUs near
MILE's own say that the camera path, not the world model or the policy, loses the scene. Hydra
overrides screen a candidate the same way (`model.losses.depth=1.0`); one that changes the
data set collects it anew under --data. With `+data.depth=true` the data set holds the camera's
depth per feature pixel, and the probe also scores the depth head on it (held-out cross-entropy,
and the share of in-range feature pixels whose most likely bin is within one bin of the true one);
`+model.losses.depth=W` adds the depth loss times W to the training loss (it needs the field).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
from dataclasses import replace
from pathlib import Path

os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")  # before torch starts its thread pool

import torch  # noqa: E402

from benchmark import kernels  # noqa: E402
from benchmark.cli import add_profile  # noqa: E402
from benchmark.config import ConfigError, compose  # noqa: E402
from benchmark.data.collection import collect  # noqa: E402
from benchmark.data.dataset import DEPTH, SequenceDataset, ShardError  # noqa: E402
from benchmark.models.lift_splat import depth_bin  # noqa: E402
from benchmark.models.losses import at_feature_stride, bev_losses, depth_loss  # noqa: E402
from benchmark.models.registry import build_model  # noqa: E402
from benchmark.models.trainable import OFFLINE, Phase  # noqa: E402
from benchmark.profiles import profile_from  # noqa: E402
from benchmark.progress import progress  # noqa: E402
from benchmark.sensors.bev import CLASSES  # noqa: E402
from benchmark.settings import TrainConfig  # noqa: E402
from benchmark.train.loop import (autocast, batch_indices, bev_iou, check_depth_data,  # noqa: E402
                                  check_phases, collate, count_bev, one_cycle, optimizer_for, resolve_precision,
                                  seed_everything, split_shards)
from benchmark.typed import PROFILE_NAMES, build  # noqa: E402

FIELDS = ("image", "bev", "centre", "offset")  # and DEPTH where the data set holds it
# The single-frame MILE with the camera as its only input: the BEV ResNet still has its route and
# speed channels, fed zeros (route_to_encoder=false, speed_input=false).
CAMERA_ONLY = ("model=mile", "model.recurrent=false", "++model.route_to_encoder=false", "++model.speed_input=false")


def bev_logits(model, image: torch.Tensor) -> dict:
    """image (N, 3, H, W) uint8 -> the BEV decoder's outputs, through MILE's own `embed` and
    `heads` with a blank route map and zero speed, and the depth head's logits ("depth")."""
    n, r = image.shape[0], model.route_size
    latent, route, depth = model.embed(image, image.new_zeros(n, r, r), torch.zeros(n, 1, device=image.device),
                                       with_depth=True)
    return {**model.heads(latent, route)["bev"], "depth": depth}


def segmentation_loss(model, outputs: dict, items: dict[str, torch.Tensor]) -> torch.Tensor:
    """MILE's BEV segmentation term (benchmark.models.losses.bev_losses) times its weight, plus
    the depth loss times its weight where `model.losses.depth` is on."""
    cfg = model.cfg.losses
    seg = bev_losses(outputs, items["bev"].flatten(0, 1).long(), items["centre"].flatten(0, 1).float() / 255.0,
                     items["offset"].flatten(0, 1).float(), cfg)["segmentation"]
    loss = cfg.segmentation * seg
    if cfg.depth > 0:
        loss = loss + cfg.depth * depth_loss(outputs["depth"], depth_bin(model.cfg.lift, items[DEPTH].flatten(0, 1)))
    return loss


def frames(root: Path, shards: list[str], fields: tuple[str, ...], view=None) -> SequenceDataset:
    """Every frame of `shards`, one item each (windows of one frame); `view`: the model's (`Trainable.view`)."""
    return SequenceDataset(root, 1, fields=fields, shards=shards, view=view)


def train_probe(model, tcfg: TrainConfig, data: SequenceDataset, steps: int, seed: int, precision: str,
                device: torch.device, quiet: bool = False) -> list[float]:
    """`steps` steps of batch_size x sequence_length frames; returns the loss of each step."""
    optimizer = optimizer_for(model, tcfg)
    scheduler = one_cycle(optimizer, tcfg, steps)
    pool, batch = list(range(len(data))), tcfg.batch_size * tcfg.sequence_length
    losses = []
    model.train()
    bar = progress(steps, "perception", "it", disable=quiet, every=30.0)
    for step in range(steps):
        items = collate([data[i] for i in batch_indices(pool, batch, step, seed)], device)
        with autocast(device, precision):
            loss = segmentation_loss(model, bev_logits(model, items["image"].flatten(0, 1)), items)
        optimizer.zero_grad(set_to_none=True)
        loss.backward()
        torch.nn.utils.clip_grad_norm_(model.parameters(), tcfg.grad_clip)
        optimizer.step()
        scheduler.step()
        losses.append(float(loss.detach()))
        bar.update(1)
    bar.close()
    return losses


@torch.no_grad()
def held_out(model, data: SequenceDataset, precision: str, device: torch.device) -> dict:
    """BEV IoU per class over every held-out frame (as the training log's), the depth
    distribution's mean entropy over its maximum, log D, and where the data holds the depth
    field, the depth loss and the share of the feature pixels whose true bin lies in range (not
    the far bin) that the most likely bin places within one bin of it."""
    model.eval()
    inter, union = torch.zeros(len(CLASSES)), torch.zeros(len(CLASSES))
    entropy, pixels, ce, near, in_range = 0.0, 0, 0.0, 0, 0
    has_depth = DEPTH in data[0]
    for start in range(0, len(data), 32):
        items = collate([data[i] for i in range(start, min(start + 32, len(data)))], device)
        with autocast(device, precision):
            outputs = bev_logits(model, items["image"].flatten(0, 1))
            p = outputs["depth"].softmax(dim=1).float()  # (N, D, h, w)
        count_bev(outputs["segmentation"][-1].float(), items["bev"].flatten(0, 1), inter, union)
        entropy += float(-(p * p.clamp_min(1e-12).log()).sum(1).sum())
        pixels += p.shape[0] * p.shape[2] * p.shape[3]
        bins = p.shape[1]
        if has_depth:
            target = at_feature_stride(depth_bin(model.cfg.lift, items[DEPTH].flatten(0, 1)), p.shape[-2:])
            ce += float(depth_loss(outputs["depth"], target)) * target.numel()
            inside = target < bins - 1
            near += int(((p.argmax(1) - target).abs() <= 1)[inside].sum())
            in_range += int(inside.sum())
    iou = bev_iou(inter, union)
    depth = {"depth_loss": ce / pixels, "depth_within_1_bin": near / max(in_range, 1)} if has_depth else {}
    return {"iou": iou.get("val_bev_iou_by_class", {}), "mean_iou": iou.get("val_bev_iou", math.nan),
            "depth_entropy_fraction": entropy / pixels / math.log(bins), **depth}


def probe(profile: str, steps: int, seed: int, data_root: Path, threads: int = 1,
          overrides: tuple[str, ...] = (), quiet: bool = False) -> dict:
    """Collect (where missing) the profile's expert data under `data_root`, train the camera path
    on its training shards and score it on the held-out ones (benchmark.train's split);
    `overrides`: more hydra overrides (a smaller data set in tests)."""
    cfg = compose([f"profile={profile}", *CAMERA_ONLY, *overrides])
    check_depth_data(cfg)
    prof, tcfg = profile_from(cfg), replace(build(TrainConfig, cfg.train, "train"), steps=steps)
    check_phases([Phase("offline", OFFLINE, 0, steps)], tcfg)  # a warm-up of exactly one step cannot be scheduled
    kernels.use(prof.kernels)  # before the first tensor operation
    torch.set_num_threads(threads)
    device = torch.device("cpu")
    seed_everything(seed)
    model = kernels.training_layout(prof.kernels, build_model(cfg.model, prof.sensors).to(device))
    root = collect(prof.data, data_root, quiet=True)
    train_shards, val_shards = split_shards(root)
    if not val_shards:
        raise ShardError(f"{root} has one shard: nothing to hold out")
    fields = (*FIELDS, DEPTH) if prof.data.depth else FIELDS
    train, val = frames(root, train_shards, fields, model.view), frames(root, val_shards, fields, model.view)
    precision = resolve_precision(tcfg.precision, device)
    start = time.perf_counter()
    losses = train_probe(model, tcfg, train, steps, seed, precision, device, quiet)
    seconds = time.perf_counter() - start
    tail = max(1, min(50, steps // 5))  # the loss averaged over the first and the last steps
    weight = model.cfg.losses.depth  # the losses' sum holds the depth term where it is on
    return {"profile": profile, "overrides": list(overrides), "steps": steps, "seed": seed, "threads": torch.get_num_threads(),
            "precision": precision, "cpu": kernels.cpu_name(), "train_frames": len(train), "held_out_frames": len(val),
            "frames_per_step": tcfg.batch_size * tcfg.sequence_length, "train_seconds": round(seconds, 1),
            "loss_first": sum(losses[:tail]) / tail, "loss_last": sum(losses[-tail:]) / tail,
            **({"depth_weight": weight} if weight > 0 else {}),
            **held_out(model, val, precision, device)}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m benchmark.diagnostics.perception", description=__doc__.split("\n\n")[0])
    add_profile(ap)
    ap.add_argument("--steps", type=int, default=None, help="training steps (default: the profile's train.steps)")
    ap.add_argument("--threads", type=int, default=1, help="torch intra-op threads (default 1)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--data", type=Path, default=Path(os.environ.get("MILE_BENCH_CACHE", ".cache")) / "data",
                    help="data folder, as benchmark.collect's --out (default $MILE_BENCH_CACHE/data, else .cache/data)")
    ap.add_argument("--json", type=Path, help="also write the result to this file")
    ap.add_argument("overrides", nargs="*", help="hydra overrides of the model or data, e.g. model.losses.depth=1.0")
    args = ap.parse_args(argv)
    problem = (f"--profile {args.profile}: one of {', '.join(PROFILE_NAMES)}" if args.profile not in PROFILE_NAMES else
               f"--steps {args.steps}: at least 2" if args.steps is not None and args.steps < 2 else
               f"--threads {args.threads}: at least 1" if args.threads < 1 else
               f"--data {args.data}: a file, not a folder" if args.data.exists() and not args.data.is_dir() else None)
    if problem:
        print(f"error: {problem}", file=sys.stderr)
        return 2
    try:
        cfg = compose([f"profile={args.profile}", *args.overrides])
    except ConfigError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    if profile_from(cfg).kernels == "portable" and args.threads != 1:
        print(f"error: --threads {args.threads}: the {args.profile} profile's portable kernels compute on one thread",
              file=sys.stderr)
        return 2
    steps = args.steps or int(cfg.train.steps)
    try:
        result = probe(args.profile, steps, args.seed, args.data, args.threads, tuple(args.overrides))
    except (ConfigError, ShardError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    print(f"{result['profile']}: {result['steps']} steps of {result['frames_per_step']} frames on "
          f"{result['train_frames']} training frames, {result['threads']} thread(s), {result['precision']}, "
          f"{result['train_seconds']:.0f} s ({result['cpu']})")
    loss = "segmentation + depth loss" if "depth_weight" in result else "segmentation loss"
    print(f"{loss} {result['loss_first']:.4f} (first steps) -> {result['loss_last']:.4f} (last steps)")
    print(f"held-out BEV IoU on {result['held_out_frames']} frames (mean {result['mean_iou']:.3f}):")
    for name, value in result["iou"].items():
        print(f"  {name:<14} {value:.3f}")
    print(f"depth entropy {result['depth_entropy_fraction']:.1%} of the maximum (log D)")
    if "depth_loss" in result:
        print(f"depth loss {result['depth_loss']:.3f}; most likely bin within 1 bin of the true one on "
              f"{result['depth_within_1_bin']:.1%} of the in-range feature pixels")
    if args.json:
        args.json.write_text(json.dumps(result, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
