"""What the training loop (benchmark/train/loop.py) asks of a model: `Trainable`, the base of every
model, its defaults those of a model that trains offline in one phase on windows of T frames of
every shard field and is scored by its actions, and `Phase`, one phase of its training. A model
overrides what it needs:

  losses(batch)      the losses of a batch of windows, with their sum as "total" (required)
  forward(batch)     {"action": (B x frames, 2)} for the open-loop scores (required unless `validation`)
  fields             the shard fields it reads
  window(T)          frames per training item, when its targets need frames after the T it acts on
  phases(steps)      its training's phases in order: the offline ones over `steps` (a teacher's, then
                     its student's), each with its own OneCycle schedule; a reinforcement phase
                     between them (Roach's coach's PPO); after `steps`, one per on-policy round
  set_progress(p)    the share of training done, told before every step
  on_policy          DAgger rounds: the model drives, the expert labels (benchmark/models/on_policy.py)
  reinforce(phase, data, out, quiet), reinforcement_summary(phase, out)
                     a reinforcement phase's training in the simulator, and what it reports (a
                     `Reinforced` model: one that declares such a phase)
  validation(batch)  its own open-loop scores, where it outputs no action (LAV's waypoints)
  view               (S, S) bool, the BEV cells whose labels it learns and is scored on (the rest read
                     as background: benchmark.data.dataset.hide_unseen); None, all of them
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Literal

import numpy as np

import torch
from torch import nn

from benchmark.data.dataset import FIELDS
from benchmark.models.on_policy import OnPolicyConfig

if TYPE_CHECKING:
    from benchmark.data.collection import DataConfig

OFFLINE, ON_POLICY, REINFORCEMENT = "offline", "on_policy", "reinforcement"


@dataclass(frozen=True)
class Phase:
    """One phase of a training: the loop's steps `begin` to `end` (the run's step counts), what
    the loop does in them by `kind`:

      offline        steps on the expert data
      on_policy      on-policy round `round` (1, 2, ...): its episodes collected at its start with
                     the model at the wheel, then steps on the expert data and every round's so far
      reinforcement  no steps of the loop (begin = end): the model trains itself in the simulator
                     (`Trainable.reinforce`) and reports under `name` in the run's result

    `name` says which it is ("teacher", "coach_ppo", "on_policy_2")."""

    name: str
    kind: Literal["offline", "on_policy", "reinforcement"]
    begin: int
    end: int
    round: int = 0

    @property
    def steps(self) -> int:
        return self.end - self.begin


class Trainable(nn.Module, ABC):
    fields: tuple[str, ...] = FIELDS
    on_policy: OnPolicyConfig = OnPolicyConfig()
    view: np.ndarray | None = None

    @abstractmethod
    def losses(self, batch: dict[str, torch.Tensor]) -> dict[str, torch.Tensor]:
        """The losses of a batch of windows, their sum as "total"."""

    def window(self, T: int) -> int:
        return T

    def phases(self, steps: int) -> list[Phase]:
        """One offline phase, then each on-policy round's."""
        return [Phase("offline", OFFLINE, 0, steps), *self.on_policy_phases(steps)]

    def on_policy_phases(self, steps: int) -> list[Phase]:
        """A phase of `on_policy.steps` per round, after the offline `steps`."""
        n = self.on_policy.steps
        return [Phase(f"on_policy_{r}", ON_POLICY, steps + (r - 1) * n, steps + r * n, round=r)
                for r in range(1, self.on_policy.rounds + 1)]

    def single_frame_steps(self, steps: int) -> int:
        """How many of the offline phase's `steps` come first on single frames (the loop draws
        batch_size x sequence_length of them a step, in place of batch_size windows); none by default."""
        return 0

    def set_progress(self, progress: float) -> None:
        """Nothing to switch by default."""

    def validation(self, batch: dict[str, torch.Tensor]) -> dict[str, float] | None:
        """None: the loop scores the actions of `forward(batch)`."""
        return None


class Reinforced(Trainable):
    """A model whose phases include a reinforcement phase: it trains itself in the simulator there."""

    @abstractmethod
    def reinforce(self, phase: Phase, data: DataConfig, out: Path, quiet: bool) -> None:
        """A reinforcement phase: train in the simulator, on episodes of `data`'s settings, going on
        from what an earlier process of the run left in `out`."""

    @abstractmethod
    def reinforcement_summary(self, phase: Phase, out: Path) -> dict:
        """What a reinforcement phase reports in the run's result, from what it left in `out`."""
