"""Loading a spec stays light: a fresh process that imports the schema, or loads every shipped spec,
imports no simulator, torch or pandas; and the light facts a spec is checked against (the shipped
towns' route counts) agree with the heavy modules they stand for."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from benchmark.sim.env import road_map_of
from benchmark.sim.town import available_towns, shipped_route_count

REPO = Path(__file__).resolve().parents[1]
HEAVY = ("torch", "highway_env", "pandas", "gymnasium", "omegaconf")


def imported(code: str) -> list[str]:
    """The heavy modules a fresh interpreter holds after running `code` in the repository."""
    script = f"{code}\nimport sys\nprint(' '.join(m for m in {HEAVY!r} if m in sys.modules))"
    done = subprocess.run([sys.executable, "-c", script], cwd=REPO, capture_output=True, text=True, check=True)
    return done.stdout.split()


def test_importing_the_schema_imports_no_simulator_torch_or_pandas():
    assert imported("import benchmark.specs.schema") == []


def test_loading_every_shipped_spec_imports_no_simulator_torch_or_pandas():
    assert imported("from benchmark.specs.paths import SPECS_DIR\nfrom benchmark.specs.schema import load_spec\n"
                    "for path in sorted(SPECS_DIR.glob('*.yaml')):\n    load_spec(path)") == []


def test_the_env_is_registered_when_its_id_is_read():
    assert imported("import benchmark") == []
    assert imported("import gymnasium\nfrom benchmark import ENV_ID\nassert ENV_ID in gymnasium.registry") \
        == ["gymnasium"]


@pytest.mark.parametrize("name", available_towns())
def test_a_shipped_towns_route_count_is_that_of_the_town_loaded_whole(name):
    assert shipped_route_count(name) == len(road_map_of(name).town.routes)
