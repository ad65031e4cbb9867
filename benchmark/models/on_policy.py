"""On-policy rounds (DAgger): after the offline phases the model itself drives, the expert labels
what it sees, and the model trains on the expert data plus every round's so far. LBC's on-policy
stage and Roach's rounds; for MILE four rounds on the small profile only (the paper trains it offline).
The training loop runs the rounds (benchmark/train/loop.py); a model declares them here, and
`Trainable.on_policy_phases` makes them phases of its training."""

from __future__ import annotations

from dataclasses import dataclass

from benchmark.typed import ConfigError, late


@dataclass(frozen=True)
class OnPolicyConfig:
    """`rounds` rounds, each collecting `episodes` train-town episodes with the model at the wheel,
    then training `steps` more. `standstill_hold`: the rounds' labels that brake where the student
    stands become 0 (benchmark.data.dataset.hold_at_standstill); the expert's own data keeps its.
    `batch`: episodes the student drives at once in each collecting worker, one forward pass per
    tick for all (its floats depend on it, as an evaluation's on eval.batch)."""

    rounds: int = 0
    episodes: int = 16
    steps: int = 1000
    standstill_hold: bool = late(False)
    batch: int = 1

    def __post_init__(self) -> None:
        for name in ("rounds", "episodes", "steps", "batch"):
            least = 0 if name == "rounds" else 1
            if getattr(self, name) < least:
                raise ConfigError(f"model.on_policy.{name} must be at least {least}, got {getattr(self, name)}")
