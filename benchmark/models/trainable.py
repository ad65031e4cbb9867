"""What the training loop (benchmark/train/loop.py) asks of a model: `Trainable`, the base of every
model, its defaults those of a model that trains offline in one phase on windows of T frames of
every shard field and is scored by its actions. A model overrides what it needs:

  losses(batch)      the losses of a batch of windows, with their sum as "total" (required)
  forward(batch)     {"action": (B x frames, 2)} for the open-loop scores (required unless `validation`)
  fields             the shard fields it reads
  window(T)          frames per training item, when its targets need frames after the T it acts on
  phase_ends(steps)  where each training phase ends (a teacher, then its student; each gets its own
                     OneCycle schedule); after `steps`, one phase per on-policy round
  set_progress(p)    the share of training done, told before every step
  on_policy          DAgger rounds: the model drives, the expert labels (benchmark/models/on_policy.py)
  ppo                RL fine-tuning of a teacher in the simulator after its first phase (Roach's coach)
  validation(batch)  its own open-loop scores, where it outputs no action (LAV's waypoints)
  view               (S, S) bool, the BEV cells whose labels it learns and is scored on (the rest read
                     as background: benchmark.data.dataset.hide_unseen); None, all of them
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import Protocol

import numpy as np

import torch
from torch import nn

from benchmark.data.dataset import FIELDS
from benchmark.models.on_policy import OnPolicyConfig


class Ppo(Protocol):
    """What the loop reads of a model's PPO settings (Roach's: benchmark/models/baselines/roach.py)."""

    iterations: int


class Trainable(nn.Module, ABC):
    fields: tuple[str, ...] = FIELDS
    on_policy: OnPolicyConfig = OnPolicyConfig()
    ppo: Ppo | None = None
    view: np.ndarray | None = None

    @abstractmethod
    def losses(self, batch: dict[str, torch.Tensor]) -> dict[str, torch.Tensor]:
        """The losses of a batch of windows, their sum as "total"."""

    def window(self, T: int) -> int:
        return T

    def phase_ends(self, steps: int) -> list[int]:
        return [steps, *self.on_policy.ends(steps)]

    def set_progress(self, progress: float) -> None:
        """Nothing to switch by default."""

    def validation(self, batch: dict[str, torch.Tensor]) -> dict[str, float] | None:
        """None: the loop scores the actions of `forward(batch)`."""
        return None
