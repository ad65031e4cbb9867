import copy

import pytest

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
])
def test_errors_name_the_key(mutate, message):
    data = copy.deepcopy(cross_town())
    mutate(data)
    with pytest.raises(TownError, match=message.replace("[", r"\[").replace("]", r"\]")):
        parse_town(data)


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
