"""Traffic lights: fixed-time phases per signalised junction, one phase per group of arms.

Each group is green, then yellow, then all-red clearance while the next group runs, as CARLA's
traffic-light groups cycle. Offsets are per junction (town file) plus an episode shift, so the
same seed gives the same lights.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

GREEN, YELLOW, RED = "green", "yellow", "red"
WALK_SECONDS = 6.0


@dataclass(frozen=True)
class SignalPlan:
    green: float
    yellow: float
    all_red: float
    groups: int
    offset: float

    @property
    def cycle(self) -> float:
        return self.groups * (self.green + self.yellow + self.all_red)

    def red_elapsed(self, group: int, time: float) -> float | None:
        """Seconds since `group` turned red, None while it is green or yellow."""
        if self.state(group, time) != RED:
            return None
        t = (time + self.offset) % self.cycle - group * (self.green + self.yellow + self.all_red)
        return (t - self.green - self.yellow) % self.cycle

    def state(self, group: int, time: float) -> str:
        t = (time + self.offset) % self.cycle - group * (self.green + self.yellow + self.all_red)
        if 0 <= t < self.green:
            return GREEN
        if self.green <= t < self.green + self.yellow:
            return YELLOW
        return RED


class Signals:
    """Light state of every signalised arm at the world's time."""

    def __init__(self, road_map, rng: np.random.Generator) -> None:
        self.plans: dict[str, SignalPlan] = {}
        for name, j in road_map.town.junctions.items():
            if j.type != "signalised":
                continue
            groups = 1 + max(a.signal_group for a in road_map.arms[name].values() if a.signal_group is not None)
            cycle = groups * (j.green + j.yellow + j.all_red)
            self.plans[name] = SignalPlan(j.green, j.yellow, j.all_red, groups,
                                          j.offset + float(rng.uniform(0, cycle)))
        self.arms = road_map.arms
        self.time = 0.0

    def state(self, junction: str, arm: str) -> str | None:
        """The light facing traffic that enters `junction` from `arm`; None where there is none."""
        plan = self.plans.get(junction)
        if plan is None:
            return None
        group = self.arms[junction][arm].signal_group
        return None if group is None else plan.state(group, self.time)

    def walk(self, junction: str, arm: str, crossing: float) -> bool:
        """Pedestrians may start across `arm`: its traffic turned red less than WALK_SECONDS ago
        (the walk signal; then "don't walk") and stays red for the whole `crossing` time."""
        plan = self.plans[junction]
        group = self.arms[junction][arm].signal_group
        elapsed = plan.red_elapsed(group, self.time)
        return elapsed is not None and elapsed < WALK_SECONDS and plan.state(group, self.time + crossing) == RED
