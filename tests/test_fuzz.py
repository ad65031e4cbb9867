"""Fuzzing the two formats a user writes, towns and specs, from the files that ship.

Each mutant is a shipped file with keys dropped, duplicated (in the YAML text too), renamed or
retyped, values out of range, negative, zero, huge or NaN, names duplicated or left dangling,
positions moved. A town mutant is either rejected with one line naming its file and a key, or it
loads and its expert drives the first 20 s of its first route at the ci profile without an
exception, with nothing of the file silently changed; a spec mutant is rejected the same way by
the runner (exit 2) or planned by its --dry-run. The suite runs a few examples from a fixed seed;
`nox -s fuzz` runs 10,000 town and 2,000 spec mutants (MILE_BENCH_FUZZ_TOWNS, MILE_BENCH_FUZZ_SPECS).
"""

from __future__ import annotations

import contextlib
import copy
import io
import itertools
import math
import os
import re
from pathlib import Path

import numpy as np
import pytest
import yaml
from hypothesis import HealthCheck, event, given, settings, strategies as st

from benchmark import run
from benchmark.evaluate.agents import Privileged
from benchmark.profiles import get_profile
from benchmark.sim.env import UrbanDrivingEnv, road_map_of
from benchmark.sim.town import TOWN_DIR, TownError

ROOT = Path(__file__).parent.parent
# The files as they are when the tests start: Hypothesis replays a mutant from its draws alone.
TOWN_FILES = [*sorted(TOWN_DIR.glob("*.yaml")), *sorted((ROOT / "examples" / "towns").glob("*.yaml"))]
TOWNS = {p: p.read_text() for p in TOWN_FILES}
SPECS = {p: p.read_text() for p in sorted((ROOT / "ablations").glob("*.yaml"))}
DRIVE_SECONDS = 20.0
SPECIAL = [0, -1, 1, 0.5, -1e6, 1e9, 1e308, 10**400, math.nan, math.inf, -math.inf, "", "x", "Nowhere", None,
           True, False, [], {}, [0], [1, 2, 3], {"a": 1}]
# A message's head after the file: a key path (`roads[3].obstacles[0].s`, `routes[2].path[1] (name)`)
# or a top-level word about keys.
TOWN_KEY = re.compile(r"(name|description|lane_width|sidewalk_width|speed_limit|traffic|junctions|roads|routes)"
                      r"((\.[A-Za-z0-9_]+)|(\[\d+\]))*( \([^)]*\))?: |unknown key |missing key |expected a mapping ")
SPEC_KEY = re.compile(r"(spec|version|reproduces|variants|render|description|seeds|eval|skills)"
                      r"((\.[A-Za-z0-9_]+)|(\[\d+\]))*( \([^)]*\))?: |unknown key|missing key|expected a mapping ")
YAML_ERROR = re.compile(r" line \d+, column \d+: not valid YAML| not a YAML text file")


def examples(variable: str, default: int) -> settings:
    """A fixed seed and example count: the suite's few, or nox -s fuzz's many."""
    return settings(max_examples=int(os.environ.get(variable, default)), derandomize=True, database=None,
                    deadline=None, suppress_health_check=list(HealthCheck))


class Twice(list):
    """A mapping (as a list of pairs) whose YAML text gives one key twice, which PyYAML's dumper
    cannot write and its loader silently merges."""


class Dumper(yaml.SafeDumper):
    pass


Dumper.add_representer(Twice, lambda d, pairs: d.represent_mapping("tag:yaml.org,2002:map", list(pairs)))


def locations(data, where=()) -> list[tuple]:
    """Every key or item path below the root of a YAML document."""
    found = []
    items = data.items() if isinstance(data, dict) else enumerate(data) if isinstance(data, list) else ()
    for k, v in items:
        found.append((*where, k))
        found += locations(v, (*where, k))
    return found


def strings(data) -> list[str]:
    """Every text value and key of a document: the pool of names a mutant may reuse."""
    if isinstance(data, dict):
        return [str(k) for k in data] + [s for v in data.values() for s in strings(v)]
    if isinstance(data, list):
        return [s for v in data for s in strings(v)]
    return [data] if isinstance(data, str) else []


@st.composite
def mutants(draw, files: dict[Path, str]) -> tuple[Path, str, bool]:
    """(base file, mutated YAML text, whether the text repeats a key and so must be rejected)."""
    base = draw(st.sampled_from(sorted(files)))
    data = yaml.safe_load(files[base])
    names = sorted(set(strings(data))) + ["Nowhere"]
    twice = False
    for _ in range(draw(st.integers(1, 3))):
        spots = locations(data)
        if not spots:
            break
        where = draw(st.sampled_from(spots))
        parent = data
        for k in where[:-1]:
            parent = parent[k]
        key, old = where[-1], parent[where[-1]]
        op = draw(st.sampled_from(["drop", "duplicate", "rename", "retype", "value", "name", "move", "move", "scale"]))
        if op == "drop":
            del parent[key]
        elif op == "duplicate" and isinstance(parent, list):
            parent.insert(key, copy.deepcopy(old))
        elif op == "duplicate" and parent is not data:
            pairs = Twice(parent.items())
            pairs.insert(draw(st.integers(0, len(pairs))), (key, copy.deepcopy(draw(st.sampled_from([old, *SPECIAL])))))
            _replace(data, where[:-1], pairs)
            twice = True
            break  # the document now holds a list of pairs where the mapping was
        elif op == "rename" and isinstance(parent, dict):
            new = draw(st.sampled_from([key[:-1] or "_", key + "s", key.upper(), *names[:50]]) if isinstance(key, str)
                       else st.sampled_from(names))
            parent[new] = parent.pop(key)
        elif op == "retype":
            parent[key] = draw(st.sampled_from([str(old), [copy.deepcopy(old)], {"value": copy.deepcopy(old)}, None]))
        elif op == "name":
            parent[key] = draw(st.sampled_from(names))
        elif op == "move" and plain_number(old):
            parent[key] = old + draw(st.floats(-400, 400, allow_nan=False))
        elif op == "scale" and plain_number(old):
            parent[key] = type(old)(old * draw(st.sampled_from([0, -1, 0.5, 2, 3])))
        else:
            parent[key] = copy.deepcopy(draw(st.sampled_from(SPECIAL) | st.integers(-2, 8) | st.floats()
                                             | st.integers(-10**6, 10**6) | st.text(max_size=4)))  # SPECIAL unchanged
    return base, yaml.dump(data, Dumper=Dumper, sort_keys=False, allow_unicode=True), twice


def plain_number(value) -> bool:
    """A number a mutant can move or scale (an earlier mutation may have made it NaN or huge)."""
    return isinstance(value, (int, float)) and not isinstance(value, bool) and abs(value) < 1e12


def _replace(data, where: tuple, new) -> None:
    parent = data
    for k in where[:-1]:
        parent = parent[k]
    parent[where[-1]] = new


def one_line(message: str, path: Path, key: re.Pattern) -> None:
    """An error as the contract promises: one line, the file first, then a key (or the YAML's line)."""
    assert "\n" not in message and "Traceback" not in message, message
    head = next((h for h in (f"{path}: ", f"town file {path}:") if message.startswith(h)), None)
    assert head is not None, f"does not start with the file {path}: {message}"
    rest = message[len(head):]
    assert key.match(rest) or YAML_ERROR.match(f" {rest}" if not rest.startswith(" ") else rest), \
        f"names no key: {message}"


@pytest.fixture(scope="module")
def folder(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("mutants")


COUNTER = itertools.count()
CI = get_profile("ci")


def drive_first_route(path: Path) -> None:
    """The expert on route 0 for DRIVE_SECONDS at the ci profile, and the town as the file says."""
    env = UrbanDrivingEnv(town=str(path), weather="ClearNoon", route=0, seed=0, world=CI.world,
                          max_route_length=CI.max_route_length)
    obs, _ = env.reset(seed=0)
    expert = Privileged("expert")
    for _ in range(int(DRIVE_SECONDS * CI.world.policy_hz)):
        obs, _, terminated, truncated, _ = env.step(expert(obs, env))
        if terminated or truncated:
            break
    rm, data = env.road_map, yaml.safe_load(path.read_text())
    route = rm.town.routes[0]
    assert env.plan.start_s == route.start_s, "the route's start was moved to fit its lane"
    assert np.isfinite(env.plan.reference.points).all() and env.plan.length >= 10.0
    lanes = sum(r.get("forward", 1) + r.get("backward", 1) for r in data["roads"])
    assert sum(rm.info[i].kind == "road" for i in rm.lanes) == lanes, "a road of the file was merged or lost"
    assert len(rm.town.junctions) == len(data["junctions"])
    for road in rm.town.roads:
        for o in road.obstacles:
            a, b = (road.start, road.end) if o.side == "forward" else (road.end, road.start)
            assert 0 <= o.s <= rm.lanes[(f"{a}>{b}", f"{b}<{a}", max(o.lane, 0))].length, "an obstacle was moved"


@given(mutant=mutants(TOWNS))
@examples("MILE_BENCH_FUZZ_TOWNS", 40)
def test_a_mutated_town_is_rejected_on_one_line_or_drives(mutant, folder):
    base, text, twice = mutant
    path = folder / f"{base.stem}_{next(COUNTER)}.yaml"
    path.write_text(text)
    try:
        road_map_of(str(path))
    except TownError as err:
        one_line(str(err), path, TOWN_KEY)
        event("town: rejected")
        return
    assert not twice, "a key given twice in the file was accepted"
    drive_first_route(path)
    event("town: driven")


@given(mutant=mutants(SPECS))
@examples("MILE_BENCH_FUZZ_SPECS", 16)
def test_a_mutated_spec_is_rejected_with_exit_2_or_plans(mutant, folder):
    base, text, twice = mutant
    path = folder / f"{base.stem}_{next(COUNTER)}.yaml"
    path.write_text(text)
    err, out = io.StringIO(), io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(out):
        code = run.main([str(path), "--profile", "ci", "--dry-run", "--results", str(folder / "results"),
                         "--cache", str(folder / "cache")])
    if code == 2:
        message = err.getvalue().strip()
        assert message.startswith("error: "), message
        one_line(message.removeprefix("error: "), path, SPEC_KEY)
        event("spec: rejected")
        return
    assert code == 0 and not twice, (code, err.getvalue())
    assert "estimated:" in out.getvalue()
    event("spec: planned")


@pytest.mark.parametrize("mutate, message", [
    (lambda d: d.pop("spec"), "missing key 'spec'"),
    (lambda d: d["variants"].insert(2, None), "variants[2]: expected a mapping of name, label,"),
    (lambda d: d["render"].append(None), "render[1]: expected a mapping of kind, name,"),
    (lambda d: d.update(eval=None), "eval: expected a mapping of settings,"),
])
def test_the_spec_mistakes_the_fuzzing_found_exit_2_on_one_line(tmp_path, capsys, mutate, message):
    """Each of these once ended in a TypeError or AttributeError traceback."""
    data = yaml.safe_load(SPECS[ROOT / "ablations" / "baselines.yaml"])
    mutate(data)
    path = tmp_path / "spec.yaml"
    path.write_text(yaml.safe_dump(data))
    assert run.main([str(path), "--profile", "ci", "--dry-run", "--results", str(tmp_path / "results")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith(f"error: {path}: {message}") and "\n" not in err, err
