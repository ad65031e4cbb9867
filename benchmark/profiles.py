"""The three scales, one code path: `ci` (minutes on 2 cores), `small` (the default, a laptop
CPU), `paper` (the paper's sizes). Each stage reads its part of a profile."""

from __future__ import annotations

from dataclasses import dataclass, field

from benchmark.sim.town import TownError, unknown
from benchmark.sim.world import WorldConfig


@dataclass(frozen=True)
class Profile:
    name: str
    world: WorldConfig = field(default_factory=WorldConfig)
    max_route_length: float | None = None  # evaluation routes are cut to this length (m)


PROFILES = {
    "ci": Profile("ci", WorldConfig(radius=50.0, traffic_scale=0.6), max_route_length=250.0),
    "small": Profile("small", WorldConfig(radius=60.0), max_route_length=600.0),
    "paper": Profile("paper", WorldConfig(radius=80.0), max_route_length=None),
}


def get_profile(name: str) -> Profile:
    if name not in PROFILES:
        raise TownError(unknown("profile", name, list(PROFILES)))
    return PROFILES[name]
