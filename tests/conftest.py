"""Small hand-made towns, so that world tests do not depend on the shipped towns' layout."""

from __future__ import annotations

import pytest

from benchmark import kernels
from benchmark.sim.road_map import build_road_map
from benchmark.sim.town import parse_town

# The ci profile's kernels, before any test's first tensor operation: the tests train and drive ci
# models in this process, and torch fixes its kernels at the first one (benchmark/kernels.py).
kernels.use("portable")


def cross_town(vehicles=(0.0, 0.0), pedestrians=(0.0, 0.0), junction: str = "signalised") -> dict:
    """A single 4-way junction J with four dead-end arms; route r0 goes W -> J -> E."""
    j = {"pos": [0, 0], "type": junction}
    if junction == "priority":
        j["major"] = ["N", "S"]
    return {
        "name": "Cross",
        "traffic": {"vehicles_per_km": list(vehicles), "pedestrians_per_km": list(pedestrians)},
        "junctions": {"J": j, "W": {"pos": [-150, 0], "type": "end"}, "E": {"pos": [150, 0], "type": "end"},
                      "N": {"pos": [0, 150], "type": "end"}, "S": {"pos": [0, -150], "type": "end"}},
        "roads": [{"start": "W", "end": "J"}, {"start": "J", "end": "E"},
                  {"start": "N", "end": "J"}, {"start": "J", "end": "S"}],
        "routes": [{"name": "r0", "path": ["W", "J", "E"], "start_s": 20, "end_s": 60},
                   {"name": "left", "path": ["W", "J", "N"], "start_s": 20, "end_s": 60}],
    }


@pytest.fixture
def cross_map():
    return build_road_map(parse_town(cross_town()))
