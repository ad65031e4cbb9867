"""python -m benchmark.diagnostics.labels ROOT [ROOT ...]: what the expert's labels say where the car stands.

ROOT is a collected data set (a folder with manifest.json) or a training run folder, whose
on-policy rounds (`on-policy-1`, ...) are then read in turn. Per data set it prints the frames,
the standing ones (speed under BLOCKED_SPEED, MILE's blocked rule) and, of those, how many labels
brake (with their mean acceleration: what `model.on_policy.standstill_hold` turns into holds) and
how many go. A student that stalls where the expert would drive off shows here first.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from benchmark.data.dataset import ShardError, load_shard
from benchmark.metrics import BLOCKED_SPEED


def data_sets(root: Path) -> list[Path]:
    """The data sets under `root`: itself if it is one, else a run's on-policy rounds in order
    (each round's data set sits in a folder named by its data config's key)."""
    if (root / "manifest.json").exists():
        return [root]
    rounds = sorted(root.glob("on-policy-*"), key=lambda p: int(p.name.rsplit("-", 1)[1]))
    found = [m.parent for p in rounds for m in sorted(p.glob("*/manifest.json"))]
    if not found:
        raise ShardError(f"{root} is neither a data set (no manifest.json) nor a run with on-policy rounds")
    return found


def standing_labels(root: Path) -> dict[str, float]:
    """Counts over every shard of one data set; `brake_mean` is nan where no standing label brakes."""
    shards = json.loads((root / "manifest.json").read_text())["shards"]
    speed, accel = [], []
    for name in shards:
        arrays = load_shard(root / name, ("speed", "action"))
        speed.append(np.asarray(arrays["speed"])[:, 0])
        accel.append(np.asarray(arrays["action"])[:, 0])
    v, a = np.concatenate(speed), np.concatenate(accel)
    standing = v < BLOCKED_SPEED
    brake, go = standing & (a < 0), standing & (a > 0)
    return {"frames": len(v), "standing": int(standing.sum()), "brake": int(brake.sum()),
            "brake_mean": float(a[brake].mean()) if brake.any() else float("nan"), "go": int(go.sum())}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m benchmark.diagnostics.labels", description=__doc__.splitlines()[0])
    ap.add_argument("roots", nargs="+", type=Path, help="data set or run folders")
    args = ap.parse_args(argv)
    try:
        sets = [d for root in args.roots for d in data_sets(root)]
        rows = [(d, standing_labels(d)) for d in sets]
    except ShardError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    width = max(len(str(d)) for d in sets)
    print(f"{'data set':<{width}} {'frames':>8} {'standing':>9} {'braking':>8} {'mean':>7} {'going':>6}")
    for d, s in rows:
        print(f"{str(d):<{width}} {s['frames']:>8} {s['standing']:>9} {s['brake']:>8} {s['brake_mean']:>7.2f} {s['go']:>6}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
