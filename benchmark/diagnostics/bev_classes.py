"""python -m benchmark.diagnostics.bev_classes ROOT [ROOT ...] [--view]: how much of the BEV labels each class fills, and where.

ROOT is a collected data set or a training run folder (its on-policy rounds), as for
benchmark.diagnostics.labels. Per data set and class it prints the share of all BEV pixels, the
share of frames that hold the class, its pixels in such a frame, and where its pixels lie: their
mean distance to the side of the ego's axis and the share within 2 m of it (the ego's lane). A class
a few pixels large (a light's stop-line area) gives the segmentation loss little to learn from, which
a per-class IoU of 0 (`val_bev_iou_by_class`) then shows; a light class that lies mostly beside the
ego's lane is the cross traffic's light, whose colour the camera sees only through the ego's own.
`--view` counts only the cells the data set's camera sees (`benchmark.sensors.bev.camera_view`), as a
camera-only model is trained and scored on.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from benchmark.data.dataset import ShardError, load_shard
from benchmark.diagnostics.labels import data_sets
from benchmark.sensors.bev import CLASSES, GREEN_LIGHT, RED_LIGHT, BevConfig, camera_view
from benchmark.sensors.camera import CameraConfig
from benchmark.sensors.frames import grid_centres
from benchmark.typed import build

EGO_LANE = 2.0  # m either side of the ego's axis


def class_counts(root: Path, view: bool = False) -> dict:
    """Over every shard of one data set: `pixels`, `frames` (frames holding it), `lateral` (the sum of
    its pixels' distances to the side of the ego's axis, m) and `ego_lane` (its pixels within EGO_LANE
    of it) per class; `total` frames and `green_with_red` (frames holding both light colours). The grid
    comes from the data set's config.json; `view`: only the cells its camera sees."""
    sensors = json.loads((root / "config.json").read_text())["config"]["sensors"]
    bev = build(BevConfig, sensors["bev"], "bev")
    keep = camera_view(bev, build(CameraConfig, sensors["camera"], "camera")) if view else np.ones((bev.size,) * 2, bool)
    side = np.abs(grid_centres(bev.size, bev.resolution, bev.behind)[..., 1])[keep]
    shards = json.loads((root / "manifest.json").read_text())["shards"]
    n = len(CLASSES)
    pixels, frames, lateral, ego_lane = np.zeros(n), np.zeros(n), np.zeros(n), np.zeros(n)
    total = green_with_red = 0
    for name in shards:
        labels = np.asarray(load_shard(root / name, ("bev",))["bev"])[:, keep]  # (frames, kept cells) classes
        total += len(labels)
        held = np.zeros((len(labels), n), bool)
        for c in range(n):
            hits = labels == c
            held[:, c] = hits.any(1)
            pixels[c] += hits.sum()
            lateral[c] += (hits * side).sum()
            ego_lane[c] += (hits & (side < EGO_LANE)).sum()
        green_with_red += (held[:, GREEN_LIGHT] & held[:, RED_LIGHT]).sum()
        frames += held.sum(0)
    return {"pixels": pixels, "frames": frames, "lateral": lateral, "ego_lane": ego_lane, "total": total,
            "green_with_red": green_with_red}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m benchmark.diagnostics.bev_classes", description=__doc__.splitlines()[0])
    ap.add_argument("roots", nargs="+", type=Path, help="data set or run folders")
    ap.add_argument("--view", action="store_true", help="only the cells the data set's camera sees")
    args = ap.parse_args(argv)
    try:
        rows = [(d, class_counts(d, args.view)) for root in args.roots for d in data_sets(root)]
    except (ShardError, OSError, KeyError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    for d, c in rows:
        print(f"{d}: {c['total']} frames" + (", the cells the camera sees" if args.view else ""))
        print(f"  {'class':<14} {'pixels %':>9} {'frames %':>9} {'pixels a frame':>15} {'side m':>7} {'ego lane %':>11}")
        for i, name in enumerate(CLASSES):
            share = 100 * c["pixels"][i] / c["pixels"].sum()
            held = 100 * c["frames"][i] / max(c["total"], 1)
            size = c["pixels"][i] / max(c["frames"][i], 1)
            side = c["lateral"][i] / max(c["pixels"][i], 1)
            lane = 100 * c["ego_lane"][i] / max(c["pixels"][i], 1)
            print(f"  {name:<14} {share:>9.3f} {held:>9.1f} {size:>15.1f} {side:>7.1f} {lane:>11.1f}")
        both = 100 * c["green_with_red"] / max(c["frames"][GREEN_LIGHT], 1)
        print(f"  frames with a green light that also hold a red one: {both:.1f} %")
    return 0


if __name__ == "__main__":
    sys.exit(main())
