"""python -m benchmark.diagnostics.bev_classes ROOT [ROOT ...]: how much of the BEV labels each class fills.

ROOT is a collected data set or a training run folder (its on-policy rounds), as for
benchmark.diagnostics.labels. Per data set and class it prints the share of all BEV pixels, the
share of frames that hold the class, and its pixels in such a frame: a class a few pixels large
(a light's stop-line area) gives the segmentation loss little to learn from, which a per-class
IoU of 0 (`val_bev_iou_by_class`) then shows.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from benchmark.data.dataset import ShardError, load_shard
from benchmark.diagnostics.labels import data_sets
from benchmark.sensors.bev import CLASSES


def class_counts(root: Path) -> dict:
    """Over every shard of one data set: `pixels` and `frames` (frames holding it) per class, and `total` frames."""
    shards = json.loads((root / "manifest.json").read_text())["shards"]
    pixels, frames, total = np.zeros(len(CLASSES)), np.zeros(len(CLASSES)), 0
    for name in shards:
        bev = np.asarray(load_shard(root / name, ("bev",))["bev"])  # (frames, size, size) class indices
        flat = bev.reshape(len(bev), -1)
        total += len(bev)
        for c in range(len(CLASSES)):
            hits = flat == c
            pixels[c] += hits.sum()
            frames[c] += hits.any(1).sum()
    return {"pixels": pixels, "frames": frames, "total": total}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m benchmark.diagnostics.bev_classes", description=__doc__.splitlines()[0])
    ap.add_argument("roots", nargs="+", type=Path, help="data set or run folders")
    args = ap.parse_args(argv)
    try:
        rows = [(d, class_counts(d)) for root in args.roots for d in data_sets(root)]
    except ShardError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    for d, c in rows:
        print(f"{d}: {c['total']} frames")
        print(f"  {'class':<14} {'pixels %':>9} {'frames %':>9} {'pixels a frame':>15}")
        for i, name in enumerate(CLASSES):
            share = 100 * c["pixels"][i] / c["pixels"].sum()
            held = 100 * c["frames"][i] / max(c["total"], 1)
            size = c["pixels"][i] / max(c["frames"][i], 1)
            print(f"  {name:<14} {share:>9.3f} {held:>9.1f} {size:>15.1f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
