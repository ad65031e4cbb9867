"""python -m benchmark.light_probe [--profile small] [--steps 1500]: can the camera tell a red light
from a green one, and from how far?

A policy can only learn to stop for a red light from where the image shows its colour. This
trains a small ResNet-18 (quarter width) on the profile's expert data to classify each frame
with a light's stop-line area in the strip ahead of the ego (BEV labels) as red/yellow or green,
from the camera image alone, and prints its accuracy on the held-out shards per distance to that
area, beside the share of red there (the accuracy of always answering red).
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

from benchmark.data.collect import collect  # noqa: E402
from benchmark.data.dataset import load_shard  # noqa: E402
from benchmark.models.baselines.common import normalise  # noqa: E402
from benchmark.models.blocks import ResNet  # noqa: E402
from benchmark.profiles import get_profile  # noqa: E402
from benchmark.sensors.bev import GREEN_LIGHT, RED_LIGHT, YELLOW_LIGHT  # noqa: E402
from benchmark.sensors.frames import grid_centres  # noqa: E402
from benchmark.train.loop import split_shards  # noqa: E402

STRIP = (1.0, 32.0, 2.4)  # metres ahead (from, to) and to either side: the ego's lane
BINS = ((0, 6), (6, 12), (12, 20), (20, 32))


def light_frames(root: Path, shards: list[str], bev) -> list[tuple[np.ndarray, int, float]]:
    """(image, 1 if red or yellow else 0, metres to the light's area) of every frame with exactly
    one colour of light in the strip ahead."""
    g = grid_centres(bev.size, bev.resolution, bev.behind)
    strip = (g[..., 0] > STRIP[0]) & (g[..., 0] < STRIP[1]) & (np.abs(g[..., 1]) < STRIP[2])
    ahead = g[..., 0][strip]
    out = []
    for name in shards:
        shard = load_shard(root / name, ("image", "bev"))
        for image, labels in zip(shard["image"], shard["bev"]):
            area = labels[strip]
            red, green = np.isin(area, (RED_LIGHT, YELLOW_LIGHT)), area == GREEN_LIGHT
            if red.any() != green.any():
                out.append((image, int(red.any()), float(ahead[red | green].min())))
    return out


class Probe(nn.Module):
    """Camera image -> red/yellow or green logits."""

    def __init__(self) -> None:
        super().__init__()
        self.backbone, self.head = ResNet(3, (16, 32, 64, 128)), nn.Linear(128, 2)

    def forward(self, images: list[np.ndarray]) -> torch.Tensor:
        x = normalise(torch.from_numpy(np.stack(images)).permute(0, 3, 1, 2))  # uint8 (N, H, W, 3) -> (N, 3, H, W)
        return self.head(self.backbone(x)[-1].mean((2, 3)))


def train_probe(frames: list, steps: int, seed: int) -> Probe:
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


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(prog="python -m benchmark.light_probe", description=__doc__.split("\n")[0])
    parser.add_argument("--profile", default="small")
    parser.add_argument("--steps", type=int, default=1500)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--cache", default=os.environ.get("MILE_BENCH_CACHE", ".cache"))
    args = parser.parse_args(argv)
    torch.set_num_threads(1)
    profile = get_profile(args.profile)
    root = collect(profile.data, Path(args.cache) / "data", quiet=True)
    train_shards, val_shards = split_shards(root)
    train, val = light_frames(root, train_shards, profile.sensors.bev), light_frames(root, val_shards, profile.sensors.bev)
    if not train or not val:
        print(f"error: {root} has {len(train)} training and {len(val)} held-out frames with a light ahead; "
              "the probe needs both (a larger profile's data)", file=sys.stderr)
        return 1
    red = np.mean([f[1] for f in train])
    print(f"{len(train)} training and {len(val)} held-out frames with a light ahead ({red:.2f} red or yellow)")
    probe = train_probe(train, args.steps, args.seed)
    with torch.no_grad():
        pred = np.concatenate([probe([f[0] for f in val[k:k + 64]]).argmax(1).numpy() for k in range(0, len(val), 64)])
    label, metres = np.array([f[1] for f in val]), np.array([f[2] for f in val])
    for lo, hi in BINS:
        m = (metres >= lo) & (metres < hi)
        if m.any():
            print(f"light {lo:>2}-{hi:<2} m ahead: {m.sum():4d} frames, accuracy {(pred[m] == label[m]).mean():.2f} "
                  f"(always red: {label[m].mean():.2f})")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
