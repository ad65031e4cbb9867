"""python -m benchmark.diagnostics.light_probe [--profile small] [--steps 1500] [--checkpoint RUN]: can the camera
tell a red light from a green one, and from how far; and does a trained MILE's latent state?

A policy can only learn to stop for a red light from where the image shows its colour. This
trains a small ResNet-18 (quarter width) on the profile's expert data to classify each frame
with a light's stop-line area in the strip ahead of the ego (BEV labels) as red/yellow or green,
from the camera image alone, and prints its accuracy on the held-out shards per distance to that
area, beside the share of red there (the accuracy of always answering red).

With `--checkpoint`, the same frames are read by the run's MILE instead (each at the end of a
window of its T frames): a logistic regression on its latent state [h, s] is fitted to the
training frames and scored on the held-out ones, and the policy's mean acceleration at red and at
green, standing and moving, is printed beside the expert's label; a run with a light head
(`model.losses.light`) has that head's accuracy on the same frames printed too. A model that stands at a green
light either lost the colour on the way to [h, s] (low accuracy) or does not act on it.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")  # before torch starts its thread pool

import numpy as np  # noqa: E402
import torch  # noqa: E402
from torch import nn  # noqa: E402

from benchmark.data.collection import collect  # noqa: E402
from benchmark.data.dataset import load_shard  # noqa: E402
from benchmark.evaluate.agents import CheckpointError, load_checkpoint  # noqa: E402
from benchmark.models.baselines.common import normalise  # noqa: E402
from benchmark.models.blocks import ResNet  # noqa: E402
from benchmark.models.losses import GREEN_AHEAD, RED_AHEAD  # noqa: E402
from benchmark.profiles import get_profile  # noqa: E402
from benchmark.sensors.bev import GREEN_LIGHT, RED_LIGHT, YELLOW_LIGHT, light_strip  # noqa: E402
from benchmark.train.loop import sequence_length, split_shards  # noqa: E402
from benchmark.cli import add_profile  # noqa: E402

BINS = ((0, 6), (6, 12), (12, 20), (20, 32))


def light_frames(root: Path, shards: list[str], bev) -> list[tuple[str, int, int, float]]:
    """(shard, frame, 1 if red or yellow else 0, metres to the light's area) of every frame with
    exactly one colour of light in the strip ahead (benchmark.sensors.bev.LIGHT_STRIP)."""
    metres = light_strip(bev)
    strip = np.isfinite(metres)
    ahead = metres[strip]
    out = []
    for name in shards:
        for i, labels in enumerate(load_shard(root / name, ("bev",))["bev"]):
            area = labels[strip]
            red, green = np.isin(area, (RED_LIGHT, YELLOW_LIGHT)), area == GREEN_LIGHT
            if red.any() != green.any():
                out.append((name, i, int(red.any()), float(ahead[red | green].min())))
    return out


def images(root: Path, frames: list) -> list[np.ndarray]:
    shards = {name: load_shard(root / name, ("image",))["image"] for name in dict.fromkeys(f[0] for f in frames)}
    return [np.array(shards[name][i]) for name, i, *_ in frames]


class Probe(nn.Module):
    """Camera image -> red/yellow or green logits."""

    def __init__(self) -> None:
        super().__init__()
        self.backbone, self.head = ResNet(3, (16, 32, 64, 128)), nn.Linear(128, 2)

    def forward(self, images: list[np.ndarray]) -> torch.Tensor:
        x = normalise(torch.from_numpy(np.stack(images)).permute(0, 3, 1, 2))  # uint8 (N, H, W, 3) -> (N, 3, H, W)
        return self.head(self.backbone(x)[-1].mean((2, 3)))


def train_probe(frames: list, steps: int, seed: int) -> Probe:
    """frames: (image, red) pairs."""
    torch.manual_seed(seed)
    probe = Probe()
    optimizer = torch.optim.AdamW(probe.parameters(), 1e-3)
    rng = np.random.default_rng(seed)
    for _ in range(steps):
        batch = [frames[i] for i in rng.choice(len(frames), 32)]
        loss = nn.functional.cross_entropy(probe([b[0] for b in batch]), torch.tensor([b[1] for b in batch]))
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()
    return probe.eval()


def camera_predictions(root: Path, train: list, val: list, steps: int, seed: int) -> np.ndarray:
    probe = train_probe(list(zip(images(root, train), (f[2] for f in train))), steps, seed)
    val_images = images(root, val)
    with torch.no_grad():
        return np.concatenate([probe(val_images[k:k + 64]).argmax(1).numpy() for k in range(0, len(val), 64)])


def load_mile_run(checkpoint: str):
    """(model, profile, train config, data root) of a run folder of a MILE with a latent state; a
    CheckpointError that says why not."""
    model, profile, cfg = load_checkpoint(checkpoint)
    if getattr(model, "rssm", None) is None:
        raise CheckpointError(f"{checkpoint} is a {cfg.model.name} run without MILE's latent state")
    return model, profile, cfg, collect(profile.data, Path(cfg.data_root), quiet=True)


def mile_readout(model, root: Path, frames: list, T: int) -> dict[str, np.ndarray]:
    """MILE over the window of T frames that ends at each frame: its latent [h, s] (N, L), its
    policy's input there (N, P: [h, s] or its squeeze, and the route feature where the policy
    reads it) and acceleration output, with the expert's label (N, 2) and the speed. Frames with
    fewer than T before them in their episode are dropped (key "kept": their indices in `frames`)."""
    fields = ("image", "route_map", "speed", "executed", "action")
    shards = {name: load_shard(root / name, fields) for name in dict.fromkeys(f[0] for f in frames)}
    kept = [k for k, (_, i, *_) in enumerate(frames) if i >= T - 1]
    out: dict[str, list] = {"latent": [], "policy_in": [], "acceleration": [], "label": [], "speed": []}
    seen: list[torch.Tensor] = []
    hook = model.policy.register_forward_pre_hook(lambda _, args: seen.append(args[0]))
    try:
        for start in range(0, len(kept), 64):
            windows = [shards[frames[k][0]] for k in kept[start:start + 64]]
            ends = [frames[k][1] + 1 for k in kept[start:start + 64]]
            batch = {f: torch.from_numpy(np.stack([w[f][e - T:e] for w, e in zip(windows, ends)])) for f in fields}
            batch["image"] = batch["image"].permute(0, 1, 4, 2, 3)  # (B, T, H, W, 3) -> (B, T, 3, H, W)
            with torch.no_grad():
                result = model(batch, decode=False)
            B = len(ends)
            out["latent"].append(result["latent"].float().view(B, T, -1)[:, -1])
            out["policy_in"].append(seen.pop().float().view(B, T, -1)[:, -1])
            out["acceleration"].append(result["action"].float().view(B, T, 2)[:, -1, 0])
            out["label"].append(batch["action"][:, -1].float())
            out["speed"].append(batch["speed"][:, -1, 0].float())
            if "light" in result:
                out.setdefault("light", []).append(result["light"].float().view(B, T, 3)[:, -1])
    finally:
        hook.remove()
    return {"kept": np.array(kept), **{k: torch.cat(v).numpy() for k, v in out.items()}}


def linear_probe(x: np.ndarray, y: np.ndarray, x_test: np.ndarray, steps: int = 500) -> np.ndarray:
    """Logistic regression (L2 1e-3, standardised inputs) fitted on (x, y): labels of x_test."""
    mean, std = x.mean(0), x.std(0) + 1e-6
    xs, xt = torch.from_numpy((x - mean) / std).float(), torch.from_numpy((x_test - mean) / std).float()
    head = nn.Linear(x.shape[1], 2)
    optimizer = torch.optim.LBFGS(head.parameters(), max_iter=steps, line_search_fn="strong_wolfe")
    target = torch.from_numpy(y).long()

    def closure() -> torch.Tensor:
        optimizer.zero_grad()
        loss = nn.functional.cross_entropy(head(xs), target) + 1e-3 * head.weight.square().sum()
        loss.backward()
        return loss

    optimizer.step(closure)
    with torch.no_grad():
        return head(xt).argmax(1).numpy()


def print_accuracy(pred: np.ndarray, label: np.ndarray, metres: np.ndarray) -> None:
    for lo, hi in BINS:
        m = (metres >= lo) & (metres < hi)
        if m.any():
            print(f"light {lo:>2}-{hi:<2} m ahead: {m.sum():4d} frames, accuracy {(pred[m] == label[m]).mean():.2f} "
                  f"(always red: {label[m].mean():.2f})")


def print_policy(readout: dict[str, np.ndarray], red: np.ndarray, metres: np.ndarray, standing_below: float) -> None:
    """The policy's and the expert's mean acceleration within 12 m of a light, by colour and by
    motion (standing: under `standing_below` m/s, the start weight's threshold)."""
    print("within 12 m of the light: policy acceleration / expert label (frames)")
    for colour, is_red in (("red/yellow", 1), ("green", 0)):
        for motion, standing in (("standing", True), ("moving", False)):
            m = (red == is_red) & (metres < 12) & ((readout["speed"] < standing_below) == standing)
            if m.any():
                print(f"  {colour:10s} {motion:8s} {readout['acceleration'][m].mean():+.3f} / "
                      f"{readout['label'][m, 0].mean():+.3f} ({m.sum()})")


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(prog="python -m benchmark.diagnostics.light_probe", description=__doc__.split("\n")[0])
    add_profile(parser)
    parser.add_argument("--steps", type=int, default=1500, help="the camera probe's training steps")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--checkpoint", help="a MILE run folder of benchmark.train: probe its latent state instead")
    parser.add_argument("--cache", default=os.environ.get("MILE_BENCH_CACHE", ".cache"))
    args = parser.parse_args(argv)
    torch.set_num_threads(1)
    model = None
    if args.checkpoint:
        try:
            model, profile, cfg, root = load_mile_run(args.checkpoint)
        except CheckpointError as err:
            print(f"error: {err}", file=sys.stderr)
            return 2
    else:
        profile = get_profile(args.profile)
        root = collect(profile.data, Path(args.cache) / "data", quiet=True)
    train_shards, val_shards = split_shards(root)
    bev = profile.sensors.bev
    train, val = light_frames(root, train_shards, bev), light_frames(root, val_shards, bev)
    if not train or not val:
        print(f"error: {root} has {len(train)} training and {len(val)} held-out frames with a light ahead; "
              "the probe needs both (a larger profile's data)", file=sys.stderr)
        return 1
    red = np.mean([f[2] for f in train])
    print(f"{len(train)} training and {len(val)} held-out frames with a light ahead ({red:.2f} red or yellow)")
    if model is None:
        pred = camera_predictions(root, train, val, args.steps, args.seed)
    else:
        T = sequence_length(cfg)
        fit, test = mile_readout(model, root, train, T), mile_readout(model, root, val, T)
        pred = linear_probe(fit["latent"], np.array([train[k][2] for k in fit["kept"]]), test["latent"])
        val = [val[k] for k in test["kept"]]
        print(f"MILE's latent state [h, s] at the end of windows of {T} frames, a linear probe:")
    label, metres = np.array([f[2] for f in val]), np.array([f[3] for f in val])
    print_accuracy(pred, label, metres)
    if model is not None and "light" in test:
        print("MILE's own light head, red or yellow against green:")
        print_accuracy((test["light"][:, RED_AHEAD] > test["light"][:, GREEN_AHEAD]).astype(int), label, metres)
    if model is not None:
        print_policy(test, label, metres, model.cfg.losses.start_speed)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
