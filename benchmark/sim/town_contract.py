"""The town format as a contract: every key with its type, unit and range, and the rules between keys.

A town is checked in two steps when it is loaded, before anything is simulated: `parse` checks the
file's data (types, ranges, names, references, the junctions' arms, the roads' lengths, which need
only the junctions' positions) and returns the Town; `road_map` builds its lanes and checks what
only they tell (obstacles and route ends within their lanes, every route planned along lanes in
its direction). Each error is one line, `<file>: <key>: <value and what is allowed>`, and
docs/towns.md lists the contract key by key (tests/test_town_contract.py holds them to each other).
"""

from __future__ import annotations

import math
import re
from dataclasses import MISSING, dataclass, fields, replace
from pathlib import Path
from typing import Any

import numpy as np

from benchmark.sim.town import (JUNCTION_TYPES, OBSTACLE_KINDS, Junction, Obstacle, Road, Route, Town, TownError,
                                Traffic, unknown)

NAME = re.compile(r"[A-Za-z0-9_]+")  # junction and route names: they make lane and road names ("A>B", "A-B")
MIN_LANE = 10.0  # m of lane a road keeps between its junctions (two car lengths)
MIN_ARM_ANGLE = 30.0  # degrees between two roads leaving one junction: closer, their lanes overlap
MIN_ROUTE = 10.0  # m a route covers at least
SIDES = ("forward", "backward")


@dataclass(frozen=True)
class Key:
    """One key of the format: its kind, the range of its values (None: unbounded; `above`: more
    than `low`, not equal) and unit; how a message calls it."""

    kind: str  # number, integer, bool, text, name, names, pair, range, choice, mapping, list
    low: float | None = None
    high: float | None = None
    above: bool = False
    unit: str = ""
    choices: tuple[str, ...] = ()
    what: str = "a value"
    nullable: bool = False  # null allowed (a road's speed limit: the town's)

    def allowed(self) -> str:
        """The allowed values, in words (messages and docs/towns.md)."""
        if self.kind in WORDS:
            return WORDS[self.kind]
        if self.kind == "choice":
            return "one of " + ", ".join(self.choices)
        kind = {"integer": "an integer", "pair": "an [x, y] pair", "range": "a [low, high] pair"}.get(
            self.kind, "a number")
        unit = f" {self.unit}" if self.unit else ""
        if self.low is None and self.high is None:
            text = f"{kind} in{unit}"
        elif self.high is None:
            text = f"{kind}, {'more than' if self.above else 'at least'} {self.low:g}{unit}"
        elif self.above:
            text = f"{kind}, more than {self.low:g} and at most {self.high:g}{unit}"
        else:
            text = f"{kind} from {self.low:g} to {self.high:g}{unit}"
        return text + (", low <= high" if self.kind == "range" else "") + (", or null" if self.nullable else "")


WORDS = {"bool": "true or false", "text": "text", "name": "a name (letters, digits, _)",
         "names": "a list of names", "mapping": "a mapping", "list": "a list"}


def _number(what: str, low: float | None, high: float | None, unit: str, above: bool = False) -> Key:
    return Key("number", low, high, above, unit, what=what)


TOP = {
    "name": Key("text", what="the town's name"),
    "description": Key("text", what="a description"),
    "lane_width": _number("a lane width", 2.5, 5.0, "m"),
    "sidewalk_width": _number("a sidewalk width", 0.0, 10.0, "m"),
    "speed_limit": _number("a speed limit", 0.0, 30.0, "m/s", above=True),
    "traffic": Key("mapping"),
    "junctions": Key("mapping"),
    "roads": Key("list"),
    "routes": Key("list"),
}
TRAFFIC = {
    "vehicles_per_km": Key("range", 0.0, 100.0, unit="vehicles per km of lane", what="a density range"),
    "pedestrians_per_km": Key("range", 0.0, 200.0, unit="pedestrians per km of sidewalk", what="a density range"),
}
JUNCTION = {
    "pos": Key("pair", -10000.0, 10000.0, unit="m", what="a position"),
    "type": Key("choice", choices=JUNCTION_TYPES, what="junction type"),
    "major": Key("names", what="a list of neighbours"),
    "radius": _number("a ring radius", 5.0, 50.0, "m"),
    "offset": _number("a signal offset", -3600.0, 3600.0, "s"),
    "green": _number("a green phase", 1.0, 300.0, "s"),
    "yellow": _number("a yellow phase", 0.0, 30.0, "s"),
    "all_red": _number("an all-red phase", 0.0, 30.0, "s"),
    "crosswalks": Key("bool"),
}
# The junction types that read a key: set on another type it would be ignored, so it is an error.
USED_BY = {"major": ("priority", "signalised"), "radius": ("roundabout",), "offset": ("signalised",),
           "green": ("signalised",), "yellow": ("signalised",), "all_red": ("signalised",),
           "crosswalks": ("signalised", "priority", "roundabout")}
ROAD = {
    "start": Key("name", what="a junction"),
    "end": Key("name", what="a junction"),
    "forward": Key("integer", 0, 6, what="a lane count"),
    "backward": Key("integer", 0, 6, what="a lane count"),
    "speed_limit": Key("number", 0.0, 30.0, True, "m/s", what="a speed limit", nullable=True),
    "curvature": _number("a curvature", None, None, "1/m"),  # within 2 / the distance between its junctions
    "sidewalks": Key("bool"),
    "obstacles": Key("list"),
}
OBSTACLE = {
    "kind": Key("choice", choices=OBSTACLE_KINDS, what="obstacle kind"),
    "s": _number("a distance along the lane", 0.0, None, "m"),
    "side": Key("choice", choices=SIDES, what="side"),
    "lane": Key("integer", -1, 5, what="a lane index"),
}
ROUTE = {
    "name": Key("name", what="a route name"),
    "path": Key("names", what="a junction path"),
    "start_s": _number("a distance along the first road", 0.0, None, "m"),
    "end_s": _number("a distance along the last road", 0.0, None, "m", above=True),
}
# Arm counts each junction type can be built with.
ARMS = {"link": (2, 2), "end": (1, 1), "signalised": (3, 4), "priority": (3, 4), "roundabout": (3, 6)}


def value(key: Key, v: Any, where: str) -> Any:
    """`v` checked against `key`: the Python value, or a TownError naming `where`."""
    if v is None and key.nullable:
        return None
    kind = key.kind
    if kind == "bool":
        if not isinstance(v, bool):
            raise TownError(f"{where}: expected true or false, got {_show(v)}")
        return v
    if kind == "text":
        if not isinstance(v, str):
            raise TownError(f"{where}: expected text, got {_show(v)} (quote it)")
        return v
    if kind == "name":
        return _name(v, where)
    if kind == "names":
        if not isinstance(v, list):
            raise TownError(f"{where}: expected a list of names, got {_show(v)}")
        return tuple(_name(x, f"{where}[{i}]") for i, x in enumerate(v))
    if kind == "choice":
        if not isinstance(v, str):
            raise TownError(f"{where}: expected {key.allowed()}, got {_show(v)}")
        if v not in key.choices:
            raise TownError(f"{where}: {unknown(key.what, v, list(key.choices))}")
        return v
    if kind in ("pair", "range"):
        if not (isinstance(v, list) and len(v) == 2):
            raise TownError(f"{where}: expected a pair of numbers, got {_show(v)}; allowed: {key.allowed()}")
        pair = tuple(_in_range(key, _finite(x, where), where) for x in v)
        if kind == "range" and pair[0] > pair[1]:
            raise TownError(f"{where}: low {pair[0]:g} above high {pair[1]:g}; allowed: {key.allowed()}")
        return pair
    if kind == "integer":
        if not isinstance(v, int) or isinstance(v, bool):
            raise TownError(f"{where}: expected an integer, got {_show(v)}; allowed: {key.allowed()}")
        return int(_in_range(key, v, where))
    return _in_range(key, _finite(v, where), where)


def _name(v: Any, where: str) -> str:
    if isinstance(v, bool) or not isinstance(v, (str, int)) or not NAME.fullmatch(str(v)):
        raise TownError(f"{where}: expected a name of letters, digits and _, got {_show(v)}")
    return str(v)


def _finite(v: Any, where: str) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise TownError(f"{where}: expected a number, got {_show(v)}")
    if isinstance(v, int) and abs(v) > 1e300 or not math.isfinite(v):
        raise TownError(f"{where}: expected a finite number, got {_show(v)}")
    return float(v)


def _in_range(key: Key, v: float, where: str) -> float:
    """`v` unless it is outside the key's range; the message states the bound it broke."""
    unit = f" {key.unit}" if key.unit else ""
    if key.low is not None and (v <= key.low if key.above else v < key.low):
        bound = f"more than {key.low:g}{unit}" if key.above else f"{key.low:g}{unit} or more"
    elif key.high is not None and v > key.high:
        bound = f"at most {key.high:g}{unit}"
    else:
        return v
    raise TownError(f"{where}: {key.what}, {bound}, got {_show(v)}; allowed: {key.allowed()}")


def _show(v: Any) -> str:
    """A value for a message, short: a huge integer by its first digits, a long list by its start."""
    if isinstance(v, float):
        return f"{v:g}"
    if isinstance(v, int) and not isinstance(v, bool) and abs(v) >= 10**15:
        return f"{str(v)[:4]}... ({len(str(abs(v)))} digits)"
    text = repr(v)
    return text if len(text) <= 60 else text[:56] + " ..."


def _mapping(data: Any, keys: dict[str, Key], where: str, required: tuple[str, ...] = ()) -> dict[str, Any]:
    """The checked values of a mapping's keys: no unknown key, every required one there."""
    if not isinstance(data, dict):
        raise TownError(f"{where}: expected a mapping of {', '.join(keys)}, got {_show(data)}")
    for k in data:
        if k not in keys:
            raise TownError(f"{where}: unknown key {_show(k)}; allowed: {', '.join(keys)}")
    missing = [k for k in required if k not in data]
    if missing:
        raise TownError(f"{where}: missing key(s) {', '.join(missing)}")
    return {k: value(keys[k], v, f"{where}.{k}") for k, v in data.items() if keys[k].kind not in ("mapping", "list")}


def _required(cls: type, given: tuple[str, ...] = ()) -> tuple[str, ...]:
    """The keys of `cls` with no default (docs/towns.md: "required"), less those `given` otherwise."""
    return tuple(f.name for f in fields(cls) if f.default is MISSING and f.default_factory is MISSING
                 and f.name not in given)


def _list(data: Any, where: str) -> list:
    if not isinstance(data, list):
        raise TownError(f"{where}: expected a list, got {_show(data)}")
    return data


def parse(data: Any, source: str) -> Town:
    """A town file's data checked against the contract; errors name `source` and the key."""
    if not isinstance(data, dict):
        raise TownError(f"{source}: expected a mapping at the top level, got {type(data).__name__}")
    for key in data:
        if key not in TOP:
            raise TownError(f"{source}: unknown key {_show(key)}; allowed: {', '.join(sorted(TOP))}")
    for key in ("name", "junctions", "roads", "routes"):
        if key not in data:
            raise TownError(f"{source}: missing key {key!r}")
    top = {k: value(TOP[k], data[k], f"{source}: {k}") for k in data if TOP[k].kind not in ("mapping", "list")}
    if not top["name"].strip():
        raise TownError(f"{source}: name: the town's name is empty")
    traffic = Traffic(**_mapping(data.get("traffic", {}), TRAFFIC, f"{source}: traffic"))
    junctions = _junctions(data["junctions"], source)
    roads = _roads(data["roads"], junctions, source)
    town = Town(source=source, junctions=junctions, roads=roads, routes=(), traffic=traffic, **top)
    _check_arms(town)
    _check_lengths(town)
    return replace(town, routes=_routes(data["routes"], town))


def _a(word: str) -> str:
    return f"{'an' if word[0] in 'aeiou' else 'a'} {word}"


def _junctions(data: Any, source: str) -> dict[str, Junction]:
    if not isinstance(data, dict) or len(data) < 2:
        raise TownError(f"{source}: junctions: expected a mapping of 2 or more junctions by name, got {_show(data)}")
    junctions: dict[str, Junction] = {}
    for raw, spec in data.items():
        name = _name(raw, f"{source}: junctions")
        where = f"{source}: junctions.{name}"
        if name in junctions:
            raise TownError(f"{where}: a second junction named {name!r}")
        values = _mapping(spec, JUNCTION, where, _required(Junction, ("name",)))
        j = Junction(name=name, **values)
        for key in values:
            if key in USED_BY and j.type not in USED_BY[key]:
                raise TownError(f"{where}.{key}: {_a(j.type)} junction has no use for it; it applies to "
                                f"{', '.join(USED_BY[key])} junctions")
        junctions[name] = j
    return junctions


def _roads(data: Any, junctions: dict[str, Junction], source: str) -> tuple[Road, ...]:
    roads: list[Road] = []
    joined: dict[frozenset, int] = {}
    for i, spec in enumerate(_list(data, f"{source}: roads")):
        where = f"{source}: roads[{i}]"
        values = _mapping(spec, ROAD, where, _required(Road))
        obstacles = tuple(Obstacle(**_mapping(o, OBSTACLE, f"{where}.obstacles[{k}]", _required(Obstacle)))
                          for k, o in enumerate(_list(spec.get("obstacles") or [], f"{where}.obstacles")))
        road = Road(**values, obstacles=obstacles)
        for key in ("start", "end"):
            if getattr(road, key) not in junctions:
                raise TownError(f"{where}.{key}: {unknown('junction', getattr(road, key), list(junctions))}")
        if road.start == road.end:
            raise TownError(f"{where}: starts and ends at {road.start}; a road joins two junctions")
        pair = frozenset((road.start, road.end))
        if pair in joined:
            raise TownError(f"{where}: a second road between {road.start} and {road.end} (roads[{joined[pair]}]); "
                            f"two junctions are joined by one road, with lanes each way")
        joined[pair] = i
        if road.forward + road.backward == 0:
            raise TownError(f"{where}: forward and backward are both 0; a road needs lanes one way at least")
        for k, o in enumerate(road.obstacles):
            lanes = getattr(road, o.side)
            if lanes == 0:
                raise TownError(f"{where}.obstacles[{k}].side: {o.side!r}, but road {road.name} has no {o.side} "
                                f"lanes (forward {road.forward}, backward {road.backward})")
            if o.lane >= lanes:
                raise TownError(f"{where}.obstacles[{k}].lane: {o.lane}, but road {road.name} has {lanes} {o.side} "
                                f"lane(s); allowed: -1 (the kerb strip) to {lanes - 1}")
        roads.append(road)
    return _at_least_one(roads, source, "roads", "road")


def _at_least_one(items: list, source: str, key: str, what: str) -> tuple:
    """`items` as a tuple; a town with none of them is refused, naming the key."""
    if not items:
        raise TownError(f"{source}: {key}: a town needs at least one {what}, got none")
    return tuple(items)


def _arms(town: Town) -> dict[str, list[str]]:
    arms: dict[str, list[str]] = {name: [] for name in town.junctions}
    for road in town.roads:
        arms[road.start].append(road.end)
        arms[road.end].append(road.start)
    return arms


def _check_arms(town: Town) -> None:
    """Each junction type has an arm count it can be built with; `major` must name neighbours."""
    for name, neighbours in _arms(town).items():
        j, n = town.junctions[name], len(neighbours)
        low, high = ARMS[j.type]
        if not low <= n <= high:
            raise TownError(f"{town.source}: junctions.{name}: {_a(j.type)} junction needs {low}-{high} roads, has {n}")
        for k, m in enumerate(j.major):
            if m in j.major[:k]:
                raise TownError(f"{town.source}: junctions.{name}.major: {m!r} is listed twice")
            if m not in neighbours:
                raise TownError(f"{town.source}: junctions.{name}.major: {unknown('neighbour', m, neighbours)}")


def _check_lengths(town: Town) -> None:
    """Roads whose centreline can be drawn, leaving lane between their junctions; arms apart."""
    from benchmark.sim.lanes import PolylineLane
    from benchmark.sim.road_map import junction_radii, road_arms

    index = {road.name: i for i, road in enumerate(town.roads)}
    for road in town.roads:
        where = f"{town.source}: roads[{index[road.name]}]"
        chord = math.dist(town.junctions[road.start].pos, town.junctions[road.end].pos)
        if chord < MIN_LANE:
            raise TownError(f"{where}: junctions {road.start} and {road.end} are {chord:.3g} m apart; a road needs "
                            f"more than {MIN_LANE:g} m of lane between them")
        if abs(road.curvature) * chord > 2:
            raise TownError(f"{where}.curvature: {road.curvature:g} 1/m too tight for road {road.name}, {chord:.0f} m "
                            f"between its junctions; allowed: at most {2 / chord:.4g} 1/m (a circle through both ends)")
    centres, arms = road_arms(town)
    for name, by_neighbour in arms.items():
        angles = sorted((a.angle, nb) for nb, a in by_neighbour.items())
        for (a0, n0), (a1, n1) in zip(angles, angles[1:] + [(angles[0][0] + 2 * np.pi, angles[0][1])]):
            if n0 != n1 and math.degrees(a1 - a0) < MIN_ARM_ANGLE:
                raise TownError(f"{town.source}: junctions.{name}: its roads to {n0} and {n1} leave it "
                                f"{math.degrees(a1 - a0):.0f} degrees apart; allowed: {MIN_ARM_ANGLE:g} or more "
                                f"(move a junction or change a curvature)")
    radius = junction_radii(town, arms)
    for road in town.roads:
        length = PolylineLane(centres[road.name], 1.0, 1.0).length
        lane = length - radius[road.start] - radius[road.end]
        if lane < MIN_LANE:
            raise TownError(f"{town.source}: roads[{index[road.name]}]: road {road.name} is {length:.0f} m long and "
                            f"its junctions take {radius[road.start]:.0f} + {radius[road.end]:.0f} m of it, leaving "
                            f"{lane:.0f} m of lane; it needs at least {MIN_LANE:g} m (move its junctions apart)")


def _routes(data: Any, town: Town) -> tuple[Route, ...]:
    source = town.source
    routes: list[Route] = []
    edges = {(r.start, r.end) for r in town.roads if r.forward} | {(r.end, r.start) for r in town.roads if r.backward}
    for i, spec in enumerate(_list(data, f"{source}: routes")):
        where = f"{source}: routes[{i}]"
        route = Route(**_mapping(spec, ROUTE, where, _required(Route)))
        if route.name in [r.name for r in routes]:
            raise TownError(f"{where}.name: a second route named {route.name!r}; route names are unique")
        if len(route.path) < 2:
            raise TownError(f"{where}.path: needs at least 2 junctions, got {list(route.path)}")
        for k, j in enumerate(route.path):
            if j not in town.junctions:
                raise TownError(f"{where}.path[{k}]: {unknown('junction', j, list(town.junctions))}")
        for k, (a, b) in enumerate(zip(route.path, route.path[1:])):
            if (a, b) not in edges:
                raise TownError(f"{where}.path[{k + 1}] ({route.name}): no lanes from {a} to {b}")
        for k, (a, b, c) in enumerate(zip(route.path, route.path[1:], route.path[2:])):
            if a == c:
                raise TownError(f"{where}.path[{k + 2}] ({route.name}): turns back to {a} at {b}; a route cannot "
                                f"make a U-turn")
        routes.append(route)
    return _at_least_one(routes, source, "routes", "route (a list of junction paths)")


def road_map(town: Town):
    """The town's road map, checked where only its lanes tell: obstacles and route ends within their
    lanes, each route planned along lanes in its direction and at least MIN_ROUTE long."""
    from benchmark.sim.road_map import build_road_map
    from benchmark.sim.routes import plan_route

    rm = build_road_map(town)
    for i, road in enumerate(town.roads):
        for k, o in enumerate(road.obstacles):
            a, b = (road.start, road.end) if o.side == "forward" else (road.end, road.start)
            length = rm.lanes[(f"{a}>{b}", f"{b}<{a}", max(o.lane, 0))].length
            if o.s > length:
                raise TownError(f"{town.source}: roads[{i}].obstacles[{k}].s: {o.s:g} m, past the end of its lane; "
                                f"allowed: 0 to {length:.0f} m")
    for i, route in enumerate(town.routes):
        where = f"{town.source}: routes[{i}]"
        for k, (a, b, c) in enumerate(zip(route.path, route.path[1:], route.path[2:])):
            if town.junctions[b].type != "roundabout" and f"{b}>{c}" not in rm.network.graph.get(f"{b}<{a}", {}):
                raise TownError(f"{where}.path[{k + 2}] ({route.name}): no way through {b} from {a} to {c} "
                                f"(the turn is too sharp: a U-turn)")
        first, last = _shortest_lane(rm, *route.path[:2]), _shortest_lane(rm, *route.path[-2:])
        if route.start_s > first - 1.0:
            raise TownError(f"{where}.start_s: {route.start_s:g} m, past the end of its first road's lane; "
                            f"allowed: 0 to {first - 1.0:.0f} m")
        if route.end_s > last:
            raise TownError(f"{where}.end_s: {route.end_s:g} m, past the end of its last road's lane; "
                            f"allowed: up to {last:.0f} m")
        length = plan_route(rm, route).length
        if length < MIN_ROUTE:
            raise TownError(f"{where}: route {route.name} covers {length:.0f} m (from start_s {route.start_s:g} to "
                            f"end_s {route.end_s:g}); allowed: {MIN_ROUTE:g} m or more")
    return rm


def _shortest_lane(rm, a: str, b: str) -> float:
    """The length of the shortest lane from junction a to b (inner lanes of a bend are shorter)."""
    return min(lane.length for lane in rm.network.graph[f"{a}>{b}"][f"{b}<{a}"])


def load(name_or_path: str | Path):
    """A town by name or path, checked whole (both steps), as its road map."""
    from benchmark.sim.town import load_town

    return road_map(load_town(name_or_path))
