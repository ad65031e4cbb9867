"""Checkpoints written whole or not at all, and the error that stops a training run: shared by
the training loop (benchmark/train) and a model that trains itself in the simulator (Roach's
coach, benchmark/models/baselines/roach_ppo.py), which must not import the loop."""

from __future__ import annotations

import os
from pathlib import Path

import torch


class TrainingError(RuntimeError):
    """Training cannot go on (a non-finite loss, a checkpoint that cannot be written); the last
    good checkpoint is kept."""


def save_atomic(state: dict, path: Path) -> None:
    """Write to a temporary file, then rename: a kill or a full disk mid-write leaves the previous
    checkpoint whole."""
    tmp = path.with_name(path.name + ".tmp")
    try:
        with open(tmp, "wb") as f:  # through a Python file, a failed write is an OSError with its errno
            torch.save(state, f)
        os.replace(tmp, path)
    except OSError as err:
        tmp.unlink(missing_ok=True)  # a partial file would hold the space a retry needs
        raise TrainingError(f"cannot write checkpoint {path}: {err.strerror or err}; "
                            "the previous checkpoint, if any, is kept whole") from err
