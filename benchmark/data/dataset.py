"""Windows of T consecutive frames (5 Hz) from collected shards, for training.

Shards are folders of .npy arrays; they are memory-mapped, so a window costs a few slices of
uint8 arrays and loading is never the training bottleneck. A corrupt or truncated shard is
named in the error, not silently skipped.
"""

from __future__ import annotations

import json
from collections.abc import Collection
from pathlib import Path

import numpy as np
import torch
from torch.utils.data import Dataset

from benchmark.metrics import BLOCKED_SPEED
from benchmark.sensors.bev import BACKGROUND

# "action" is the expert's label, "executed" what the car was commanded: they differ where the
# collection perturbed the command, or a learned agent drove (on-policy rounds).
FIELDS = ("image", "route_map", "speed", "action", "executed", "bev", "centre", "offset", "lidar")
PREVIOUS_ACTION = "previous_action"  # derived: the action executed at the frame before (zeros at an episode's start)
# Collected only where the data config asks: the camera's depth per feature pixel, float16 (T, H/8, W/8)
# (data.depth, benchmark.sensors.suite.block_depth), loaded by the models and probes that list it.
DEPTH = "depth"


class ShardError(RuntimeError):
    """A shard that cannot be read as collected."""


def load_shard(path: Path, fields: tuple[str, ...]) -> dict[str, np.ndarray]:
    """Memory-map a shard's arrays; all must have the episode's frame count."""
    missing = [f for f in fields if not (path / f"{f}.npy").exists()]
    if missing == [DEPTH]:
        raise ShardError(f"shard {path} lacks depth: its data set was collected without data.depth=true "
                         "(+data.depth=true collects one with it)")
    if missing:
        raise ShardError(f"shard {path} lacks {', '.join(missing)}; delete it and rerun the collection")
    try:
        entry = json.loads((path / "episode.json").read_text())
        arrays = {f: np.load(path / f"{f}.npy", mmap_mode="r") for f in fields}
    except (OSError, ValueError, EOFError) as err:  # EOFError: an empty array file
        raise ShardError(f"shard {path} is corrupt or truncated: {err}") from err
    for name, a in arrays.items():
        if len(a) != entry["frames"]:
            raise ShardError(f"shard {path}: {name}.npy has {len(a)} frames, episode.json says {entry['frames']}")
    return arrays


class SequenceDataset(Dataset):
    """Item i: a dict of tensors (T, ...) for one window; images as uint8 (T, 3, H, W)."""

    def __init__(self, root: str | Path, sequence_length: int, stride: int | None = None,
                 fields: tuple[str, ...] = FIELDS, shards: list[str] | None = None,
                 held: Collection[str] = (), view: np.ndarray | None = None) -> None:
        """`held`: the shards (of `shards`) whose braking labels at standstill become holds
        (`hold_at_standstill`); `view`: (S, S) bool, the BEV cells whose labels are kept, the rest
        set to background (`hide_unseen`); None keeps them all."""
        root = Path(root)
        manifest = json.loads((root / "manifest.json").read_text())
        self.previous = PREVIOUS_ACTION in fields
        stored = tuple(dict.fromkeys(f for f in (*fields, "executed") if f != PREVIOUS_ACTION)) if self.previous else fields
        names, held = shards or manifest["shards"], set(held)
        self.held = {k for k, name in enumerate(names) if name in held}
        if self.held and not {"action", "speed"} <= set(stored):
            raise ValueError("holding labels at standstill needs the fields action and speed")
        self.shards = [load_shard(root / name, stored) for name in names]
        self.T = sequence_length
        self.hidden = None if view is None else torch.from_numpy(~np.asarray(view, bool))
        stride = stride or sequence_length
        self.index = [(k, start) for k, shard in enumerate(self.shards)
                      for start in range(0, len(next(iter(shard.values()))) - sequence_length + 1, stride)]
        if not self.index:
            raise ShardError(f"{root}: no episode has {sequence_length} frames")

    def __len__(self) -> int:
        return len(self.index)

    def __getitem__(self, i: int) -> dict[str, torch.Tensor]:
        k, start = self.index[i]
        out = {}
        for name, array in self.shards[k].items():
            window = torch.from_numpy(np.array(array[start:start + self.T]))  # a copy: memmaps are read-only
            if name == "image":
                window = window.permute(0, 3, 1, 2)  # (T, H, W, 3) -> (T, 3, H, W)
            out[name] = window
        if self.hidden is not None:
            hide_unseen(out, self.hidden)
        if k in self.held:
            out["action"] = hold_at_standstill(out["action"], out["speed"])
        if self.previous:
            executed = self.shards[k]["executed"]
            before = np.array(executed[max(start - 1, 0):start + self.T - 1])
            if start == 0:
                before = np.concatenate([np.zeros_like(executed[:1]), before])
            out[PREVIOUS_ACTION] = torch.from_numpy(before)
        return out


def hide_unseen(window: dict[str, torch.Tensor], hidden: torch.Tensor) -> None:
    """In place: the BEV labels of the `hidden` (S, S) cells set to background, their instance
    centre and offsets to 0, so that a camera-only model is neither asked nor scored to draw
    what its camera cannot see (MILE's label preprocessing: benchmark.sensors.bev.camera_view)."""
    if "bev" in window:
        window["bev"][:, hidden] = BACKGROUND  # (T, S, S)
    if "centre" in window:
        window["centre"][:, hidden] = 0  # (T, S, S)
    if "offset" in window:
        window["offset"][:, :, hidden] = 0  # (T, 2, S, S)


def hold_at_standstill(action: torch.Tensor, speed: torch.Tensor) -> torch.Tensor:
    """Labels (T, 2) whose acceleration brakes where the ego stands (speed (T, 1) m/s under
    BLOCKED_SPEED, MILE's blocked rule) get 0 there: with no reverse gear both hold the car, but a
    student standing closer to a car than the expert does gets IDM's hard brake below its jam
    distance as the label, and learns to press it where it should only wait (docs/deviations.md)."""
    standing = speed[:, 0] < BLOCKED_SPEED
    out = action.clone()
    out[standing, 0] = out[standing, 0].clamp(min=0.0)
    return out


def synthetic_batch(sensors, batch: int, sequence_length: int, seed: int = 0,
                    fields: tuple[str, ...] = FIELDS) -> dict[str, torch.Tensor]:
    """Random tensors of a training batch's shapes and dtypes for these sensors (benchmarks, tests);
    with the depth field where `fields` (a model's) lists it."""
    from benchmark.sensors.suite import DEPTH_STRIDE  # here: the sensor suite imports the whole world

    g = torch.Generator().manual_seed(seed)
    B, T = batch, sequence_length
    h, w = sensors.camera.shape
    r, s = sensors.route.size, sensors.bev.size
    out = {"image": torch.randint(0, 255, (B, T, 3, h, w), generator=g, dtype=torch.uint8),
            "route_map": torch.randint(0, 255, (B, T, r, r), generator=g, dtype=torch.uint8),
            "speed": torch.rand(B, T, 1, generator=g) * 6, "action": torch.rand(B, T, 2, generator=g) * 2 - 1,
            "executed": torch.rand(B, T, 2, generator=g) * 2 - 1,
            "bev": torch.randint(0, 8, (B, T, s, s), generator=g, dtype=torch.uint8),
            "centre": torch.randint(0, 255, (B, T, s, s), generator=g, dtype=torch.uint8),
            "offset": torch.randint(-4, 4, (B, T, 2, s, s), generator=g, dtype=torch.int8)}
    if DEPTH in fields:
        out[DEPTH] = (torch.rand(B, T, h // DEPTH_STRIDE, w // DEPTH_STRIDE, generator=g) * 60).half()
    return out
