"""The town contract (benchmark/sim/town_contract.py): a case for each rule between keys that the
loader checks, each a one-line error naming the file and the key, and docs/towns.md as its list."""

from __future__ import annotations

import copy
import re
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from benchmark import drive
from benchmark.sim import town_contract
from benchmark.sim.env import road_map_of
from benchmark.sim.town import TownError, parse_town
from tests.conftest import cross_town

ROOT = Path(__file__).parent.parent
LEVELS = {"": town_contract.TOP, "traffic.": town_contract.TRAFFIC, "junctions.<name>.": town_contract.JUNCTION,
          "roads[i].": town_contract.ROAD, "roads[i].obstacles[k].": town_contract.OBSTACLE,
          "routes[i].": town_contract.ROUTE}


def test_docs_list_every_key_with_what_is_allowed():
    rows = {}
    for line in (ROOT / "docs" / "towns.md").read_text().splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) == 4 and cells[0].startswith("`"):
            for key in re.findall(r"`([^`]+)`", cells[0]):
                rows[key] = cells[1]
    for prefix, keys in LEVELS.items():
        for key, spec in keys.items():
            name = f"{prefix}{key}"
            # `roads[i].start`, `end` shares one row
            allowed = rows.get(name, rows.get(key) if prefix == "roads[i]." else None)
            assert allowed == spec.allowed(), f"docs/towns.md: {name} says {allowed!r}, the contract {spec.allowed()!r}"


def write(tmp_path: Path, data: dict | str, name: str = "Mine.yaml") -> Path:
    path = tmp_path / name
    path.write_text(data if isinstance(data, str) else yaml.safe_dump(data))
    return path


def two_way(data: dict) -> dict:
    """The cross town with a second route that starts on the road W-J and ends on it."""
    data["routes"].append({"name": "short", "path": ["W", "J"], "start_s": 20, "end_s": 60})
    return data


@pytest.mark.parametrize("mutate, message", [
    (lambda d: d["routes"].append(dict(d["routes"][0])), r"routes\[2\].name: a second route named 'r0'"),
    (lambda d: d["roads"].append({"start": "J", "end": "W"}),
     r"roads\[4\]: a second road between J and W \(roads\[0\]\)"),
    (lambda d: d["roads"][0].update(end="W"), r"roads\[0\]: starts and ends at W"),
    (lambda d: d["junctions"]["J"].update(radius=20), r"junctions.J.radius: a signalised junction has no use for it"),
    (lambda d: d["junctions"]["W"].update(crosswalks=False), r"junctions.W.crosswalks: an end junction has no use"),
    (lambda d: d["junctions"]["J"].update(green=0), r"junctions.J.green: a green phase, 1 s or more, got 0"),
    (lambda d: d["junctions"]["J"].update(major=["N", "N"]), r"junctions.J.major: 'N' is listed twice"),
    (lambda d: d["junctions"]["J"].update(pos=[0, float("nan")]),
     r"junctions.J.pos: expected a finite number, got nan"),
    (lambda d: d["roads"][0].update(forward=10**400),
     r"roads\[0\].forward: a lane count, at most 6, got 1000... \(401 digits\)"),
    (lambda d: d["roads"][0].update(speed_limit=-3), r"roads\[0\].speed_limit: a speed limit, more than 0 m/s, got -3"),
    (lambda d: d.update(speed_limit=1e9), r"speed_limit: a speed limit, at most 30 m/s, got 1e\+09"),
    (lambda d: d["traffic"].update(vehicles_per_km=[20, 10]), r"traffic.vehicles_per_km: low 20 above high 10"),
    (lambda d: d["traffic"].update(pedestrians_per_km=[0, 5000]),
     r"traffic.pedestrians_per_km: a density range, at most 200"),
    (lambda d: d["junctions"].update({"N-1": d["junctions"].pop("N")}),
     r"junctions: expected a name of letters, digits and _, got 'N-1'"),
    (lambda d: d["junctions"].update({1: {"pos": [5, 5], "type": "end"}, "1": {"pos": [9, 9], "type": "end"}}),
     r"junctions.1 \(lines \d+ and \d+\): given twice"),  # YAML's keys 1 and '1': one name
    (lambda d: d["roads"][1].update(obstacles=[{"kind": "parked_car", "s": 10, "lane": 1}]),
     r"roads\[1\].obstacles\[0\].lane: 1, but road J-E has 1 forward lane\(s\); allowed: -1 \(the kerb strip\) to 0"),
    (lambda d: d["junctions"]["W"].update(pos=[-20, 0]),
     r"roads\[0\]: road W-J is 20 m long and its junctions take 0 \+ 11 m of it, leaving 9 m of lane"),
    (lambda d: d["junctions"]["W"].update(pos=[-0.5, 0]), r"roads\[0\]: junctions W and J are 0.5 m apart"),
    (lambda d: d["junctions"]["N"].update(pos=[-150, 20]),
     r"junctions.J: its roads to N and W leave it 8 degrees apart; allowed: 30 or more"),
    (lambda d: d["routes"][0].update(path=["W", "J", "W"]), r"routes\[0\].path\[2\] \(r0\): turns back to W at J"),
])
def test_each_rule_between_keys_is_one_line_naming_the_key(tmp_path, mutate, message):
    data = copy.deepcopy(cross_town())
    mutate(data)
    path = write(tmp_path, data)
    with pytest.raises(TownError) as err:
        road_map_of(str(path))
    text = str(err.value)
    assert "\n" not in text and text.startswith(f"{path}: ")
    assert re.search(message, text), text


@pytest.mark.parametrize("route, message", [
    ({"start_s": 500}, r"routes\[2\].start_s: 500 m, past the end of its first road's lane; allowed: 0 to 1\d\d m"),
    ({"end_s": 900}, r"routes\[2\].end_s: 900 m, past the end of its last road's lane; allowed: up to 1\d\d m"),
    ({"start_s": 60, "end_s": 20}, r"routes\[2\]: route short covers 0 m \(from start_s 60 to end_s 20\)"),
])
def test_route_ends_lie_on_their_roads(tmp_path, route, message):
    data = two_way(copy.deepcopy(cross_town()))
    data["routes"][2].update(route)
    with pytest.raises(TownError, match=message):
        road_map_of(str(write(tmp_path, data)))


def test_an_obstacle_past_its_lane_end_is_an_error_not_moved(tmp_path):
    data = copy.deepcopy(cross_town())
    data["roads"][1]["obstacles"] = [{"kind": "barrier", "s": 1000.0}]
    message = r"roads\[1\].obstacles\[0\].s: 1000 m, past the end of its lane; allowed: 0 to"
    with pytest.raises(TownError, match=message):
        road_map_of(str(write(tmp_path, data)))


def test_two_junctions_of_one_name_are_an_error():
    data = copy.deepcopy(cross_town())
    data["junctions"].update({1: {"pos": [5, 5], "type": "end"}, "1": {"pos": [9, 9], "type": "end"}})
    with pytest.raises(TownError, match=r"^Cross: junctions.1: a second junction named '1'$"):
        parse_town(data, "Cross")


def test_a_key_given_twice_in_the_file_is_an_error(tmp_path):
    text = yaml.safe_dump(cross_town()).replace("  J:\n", "  J:\n    type: priority\n", 1)
    with pytest.raises(TownError, match=r"junctions.J.type \(lines \d+ and \d+\): given twice; each key once"):
        road_map_of(str(write(tmp_path, text)))


def test_a_town_that_keeps_the_contract_loads(tmp_path):
    data = two_way(copy.deepcopy(cross_town()))
    assert [r.name for r in road_map_of(str(write(tmp_path, data))).town.routes] == ["r0", "left", "short"]


def test_the_cli_exits_2_with_one_line_and_no_traceback(tmp_path):
    data = copy.deepcopy(cross_town())
    data["routes"][1]["end_s"] = float("inf")
    path = write(tmp_path, data)
    done = subprocess.run([sys.executable, "-m", "benchmark.drive", "--town", str(path), "--profile", "ci"],
                          capture_output=True, text=True, cwd=ROOT)
    assert done.returncode == 2
    assert done.stderr.strip() == f"error: {path}: routes[1].end_s: expected a finite number, got inf"


def test_the_drive_prints_a_line_per_finished_route(capsys):
    """Not a terminal: each finished route is a line of its own, no carriage returns."""
    town = ROOT / "examples" / "towns" / "TwoJunctions.yaml"
    assert drive.main(["--town", str(town), "--routes", "0,2", "--profile", "ci"]) == 0
    err = capsys.readouterr().err
    assert "\r" not in err
    lines = [line for line in err.splitlines() if line.startswith("drive: ")]
    assert [line.split(",")[0] for line in lines] == ["drive: 1/2 routes", "drive: 2/2 routes"]
    assert all("DS " in line for line in lines)
