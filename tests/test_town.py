import copy
import re

import pytest
import yaml

from benchmark import drive
from benchmark.sim.env import road_map_of

from benchmark.sim.road_map import build_road_map
from benchmark.sim.routes import plan_route
from benchmark.sim.town import TownError, available_towns, load_town, parse_town
from tests.conftest import cross_town


def test_parse_and_build():
    town = parse_town(cross_town())
    assert set(town.junctions) == {"J", "W", "E", "N", "S"}
    road_map = build_road_map(town)
    movements = [i for i, m in road_map.info.items() if m.kind == "movement"]
    assert len(movements) == 12  # 4 arms x (straight, left, right), no U-turns
    left = [i for i in movements if road_map.info[i].turn == "left"]
    assert all(road_map.info[i].conflicts for i in left)  # every left turn crosses a flow
    assert all(a.signal_group is not None for a in road_map.arms["J"].values())


@pytest.mark.parametrize("mutate, message", [
    (lambda d: d.update(colour="red"), "unknown key 'colour'"),
    (lambda d: d["junctions"]["J"].update(type="fourway"), "unknown junction type 'fourway'"),
    (lambda d: d["roads"][0].update(lanes=2), "roads[0]: unknown key 'lanes'"),
    (lambda d: d["roads"][0].update(start="X"), "unknown junction 'X'"),
    (lambda d: d["roads"][0].update(forward="two"), "roads[0].forward: expected an integer"),
    (lambda d: d["routes"][0].update(path=["W", "N"]), "no lanes from W to N"),
    (lambda d: d["junctions"]["W"].update(type="link"), "a link junction needs 2-2 roads"),
    (lambda d: d["junctions"]["J"].update(pos=[1]), "junctions.J.pos: expected a pair of numbers"),
    (lambda d: d.pop("routes"), "missing key 'routes'"),
    (lambda d: d["roads"][0].pop("end"), "roads[0]: missing key(s) end$"),  # only what has no default
    (lambda d: d["junctions"]["J"].pop("pos"), "junctions.J: missing key(s) pos$"),
    (lambda d: d["roads"][0].update(forward=-1), "roads[0].forward: a lane count, 0 or more, got -1"),
    (lambda d: d.update(routes=[]), "routes: a town needs at least one route"),
    (lambda d: d["roads"][1].update(backward=0, obstacles=[{"kind": "barrier", "s": 30, "side": "backward"}]),
     "roads[1].obstacles[0].side: 'backward', but road J-E has no backward lanes"),
])
def test_errors_name_the_key(mutate, message):
    data = copy.deepcopy(cross_town())
    mutate(data)
    pattern = re.escape(message.removesuffix("$")) + ("$" if message.endswith("$") else "")
    with pytest.raises(TownError, match=pattern):
        parse_town(data)


def test_geometry_a_town_file_cannot_have_is_an_error_when_it_is_loaded(tmp_path):
    """A road bent tighter than a circle through its junctions fails when the town is loaded,
    naming the road, not when a car first drives it."""
    data = copy.deepcopy(cross_town())
    data["roads"][1]["curvature"] = 0.5
    path = tmp_path / "Tight.yaml"
    path.write_text(yaml.safe_dump(data))
    with pytest.raises(TownError, match=r"Tight.yaml: roads\[1\].curvature: 0.5 1/m too tight for road J-E, 150 m between its junctions"):
        road_map_of(str(path))


def test_a_town_file_by_path_drives(tmp_path):
    path = tmp_path / "MyCross.yaml"
    path.write_text(yaml.safe_dump(cross_town()))
    assert drive.main(["--town", str(path), "--routes", "0", "--profile", "ci"]) == 0


@pytest.mark.parametrize("text, message", [
    ("name: X\njunctions: {a: [1, 2\n", "line 3, column 1: not valid YAML"),
    (b"\x89PNG\x00\xff\xfe", "not a YAML text file"),
])
def test_a_broken_town_file_is_named_with_its_line(tmp_path, capsys, text, message):
    path = tmp_path / "Broken.yaml"
    path.write_bytes(text.encode() if isinstance(text, str) else text)
    assert drive.main(["--town", str(path), "--profile", "ci"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and str(path) in err and message in err


def test_unknown_town_lists_valid_names():
    with pytest.raises(TownError, match="valid: Town01"):
        load_town("Town99")


def test_route_plan_covers_path(cross_map):
    plan = plan_route(cross_map, cross_map.town.route("left"))
    assert plan.lanes[0][0] == "W>J" and plan.lanes[-1][1] == "N<J"
    assert cross_map.info[plan.lanes[1]].turn == "left"
    assert 150 < plan.length < 300


@pytest.mark.parametrize("name", available_towns())
def test_shipped_towns_build(name):
    road_map = build_road_map(load_town(name))
    for route in road_map.town.routes:
        assert plan_route(road_map, route).length > 100
