"""Towns as data: the YAML schema, its validation, and the loader.

A town file names junctions (points with a control type), roads between them (lanes per
direction, speed limit, curvature, sidewalks, parked cars and barriers) and routes (junction
sequences). Geometry is derived from it in `benchmark.sim.road_map`; a user adds a town by
writing a file, no code.
"""

from __future__ import annotations

import difflib
from dataclasses import MISSING, dataclass, field, fields
from pathlib import Path
from typing import Any

from benchmark.config import read_yaml

TOWN_DIR = Path(__file__).parent / "towns"

JUNCTION_TYPES = ("signalised", "priority", "roundabout", "link", "end")
OBSTACLE_KINDS = ("parked_car", "barrier")


class TownError(ValueError):
    """A town file that does not follow the schema; the message names the offending key."""


@dataclass(frozen=True)
class Junction:
    """A node of the town graph. `priority` junctions give way to the roads listed in `major`
    (the other arms get a stop sign); `link` joins two roads without a junction (bends, lane
    count changes); `end` is a dead end where traffic leaves the town."""

    name: str
    pos: tuple[float, float]
    type: str = "signalised"
    major: tuple[str, ...] = ()
    radius: float = 12.0
    offset: float = 0.0
    green: float = 20.0
    yellow: float = 3.0
    all_red: float = 2.0
    crosswalks: bool = True


@dataclass(frozen=True)
class Obstacle:
    """A parked car or barrier on the kerb strip (`lane: -1`) or in a driving lane."""

    kind: str
    s: float
    side: str = "forward"
    lane: int = -1


@dataclass(frozen=True)
class Road:
    """Lanes `forward` run from `start` to `end`, lanes `backward` the other way."""

    start: str
    end: str
    forward: int = 1
    backward: int = 1
    speed_limit: float | None = None
    curvature: float = 0.0
    sidewalks: bool = True
    obstacles: tuple[Obstacle, ...] = ()

    @property
    def name(self) -> str:
        return f"{self.start}-{self.end}"


@dataclass(frozen=True)
class Route:
    """A route passes the junctions `path` in order; it starts `start_s` metres along the first
    road and ends `end_s` metres along the last one."""

    name: str
    path: tuple[str, ...]
    start_s: float = 10.0
    end_s: float = 30.0


@dataclass(frozen=True)
class Traffic:
    """Vehicles per km of lane and pedestrians per km of sidewalk, drawn uniformly per episode;
    derived from the paper's CARLA counts scaled to road length (see docs/deviations.md)."""

    vehicles_per_km: tuple[float, float] = (10.0, 20.0)
    pedestrians_per_km: tuple[float, float] = (10.0, 20.0)


@dataclass(frozen=True)
class Town:
    name: str
    junctions: dict[str, Junction]
    roads: tuple[Road, ...]
    routes: tuple[Route, ...]
    traffic: Traffic = field(default_factory=Traffic)
    lane_width: float = 3.5
    sidewalk_width: float = 2.5
    speed_limit: float = 8.0
    description: str = ""

    def route(self, name_or_index: str | int) -> Route:
        if isinstance(name_or_index, int):
            return self.routes[name_or_index]
        for route in self.routes:
            if route.name == name_or_index:
                return route
        raise TownError(unknown("route", str(name_or_index), [r.name for r in self.routes]))


def unknown(what: str, name: str, allowed: list[str]) -> str:
    """The one-line error for a bad name: what was given, the close matches, all valid names."""
    close = difflib.get_close_matches(name, allowed, n=1)
    hint = f" (did you mean {close[0]!r}?)" if close else ""
    return f"unknown {what} {name!r}{hint}; valid: {', '.join(allowed)}"


def _build(cls: type, data: Any, where: str, **fixed: Any):
    """Instantiate dataclass `cls` from a mapping, naming any unknown or mistyped key."""
    if not isinstance(data, dict):
        raise TownError(f"{where}: expected a mapping, got {type(data).__name__}")
    allowed = [f.name for f in fields(cls) if f.name not in fixed]
    for key in data:
        if key not in allowed:
            raise TownError(f"{where}: unknown key {key!r}; allowed: {', '.join(allowed)}")
    kwargs = dict(fixed)
    for f in fields(cls):
        if f.name in data:
            kwargs[f.name] = _coerce(data[f.name], f.type, f"{where}.{f.name}")
    required = [f.name for f in fields(cls) if f.name not in kwargs
                and f.default is MISSING and f.default_factory is MISSING]
    if required:
        raise TownError(f"{where}: missing key(s) {', '.join(required)}")
    return cls(**kwargs)


def _coerce(value: Any, annotation: str, where: str) -> Any:
    """Check a scalar or tuple value against the dataclass annotation (kept as a string)."""
    if annotation.startswith("tuple[float"):
        if not (isinstance(value, (list, tuple)) and len(value) == 2):
            raise TownError(f"{where}: expected a pair of numbers, got {value!r}")
        return tuple(float(_number(v, where)) for v in value)
    if annotation == "tuple[str, ...]":
        if not isinstance(value, (list, tuple)):
            raise TownError(f"{where}: expected a list of names, got {value!r}")
        return tuple(str(v) for v in value)
    if annotation in ("float", "float | None"):
        return None if value is None and "None" in annotation else float(_number(value, where))
    if annotation == "int":
        if not isinstance(value, int) or isinstance(value, bool):
            raise TownError(f"{where}: expected an integer, got {value!r}")
        return value
    if annotation == "bool":
        if not isinstance(value, bool):
            raise TownError(f"{where}: expected true or false, got {value!r}")
        return value
    if annotation == "str":
        return str(value)
    return value


def _number(value: Any, where: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise TownError(f"{where}: expected a number, got {value!r}")
    return float(value)


def parse_town(data: Any, source: str = "town") -> Town:
    """Validate a town mapping (as read from YAML) and return the Town; errors name the key."""
    if not isinstance(data, dict):
        raise TownError(f"{source}: expected a mapping at the top level")
    top = {"name", "description", "lane_width", "sidewalk_width", "speed_limit", "traffic",
           "junctions", "roads", "routes"}
    for key in data:
        if key not in top:
            raise TownError(f"{source}: unknown key {key!r}; allowed: {', '.join(sorted(top))}")
    for key in ("name", "junctions", "roads", "routes"):
        if key not in data:
            raise TownError(f"{source}: missing key {key!r}")
    junctions = {}
    for name, spec in (data["junctions"] or {}).items():
        j = _build(Junction, spec, f"{source}.junctions.{name}", name=str(name))
        if j.type not in JUNCTION_TYPES:
            raise TownError(f"{source}.junctions.{name}.type: {unknown('junction type', j.type, list(JUNCTION_TYPES))}")
        junctions[str(name)] = j
    roads = []
    for i, spec in enumerate(data["roads"] or []):
        where = f"{source}.roads[{i}]"
        spec = dict(spec) if isinstance(spec, dict) else spec
        obstacles = tuple(
            _build(Obstacle, o, f"{where}.obstacles[{k}]") for k, o in enumerate(spec.pop("obstacles", []) or [])
        ) if isinstance(spec, dict) else ()
        road = _build(Road, spec, where, obstacles=obstacles)
        for end in (road.start, road.end):
            if end not in junctions:
                raise TownError(f"{where}: {unknown('junction', end, list(junctions))}")
        for side in ("forward", "backward"):
            if getattr(road, side) < 0:
                raise TownError(f"{where}.{side}: a lane count, 0 or more, got {getattr(road, side)}")
        if road.forward + road.backward == 0:
            raise TownError(f"{where}: forward and backward are both 0; a road needs lanes one way at least")
        for k, o in enumerate(road.obstacles):
            if o.kind not in OBSTACLE_KINDS:
                raise TownError(f"{where}.obstacles[{k}].kind: {unknown('obstacle kind', o.kind, list(OBSTACLE_KINDS))}")
            if o.side not in ("forward", "backward"):
                raise TownError(f"{where}.obstacles[{k}].side: must be 'forward' or 'backward', got {o.side!r}")
            if getattr(road, o.side) == 0:
                raise TownError(f"{where}.obstacles[{k}].side: {o.side!r}, but road {road.name} has no {o.side} "
                                f"lanes (forward {road.forward}, backward {road.backward})")
        roads.append(road)
    _check_graph(junctions, roads, source)
    routes = tuple(_build(Route, spec, f"{source}.routes[{i}]") for i, spec in enumerate(data["routes"] or []))
    if not routes:
        raise TownError(f"{source}.routes: a town needs at least one route (a list of junction paths), got none")
    edges = {(r.start, r.end) for r in roads if r.forward} | {(r.end, r.start) for r in roads if r.backward}
    for i, route in enumerate(routes):
        for a, b in zip(route.path, route.path[1:]):
            if (a, b) not in edges:
                raise TownError(f"{source}.routes[{i}] ({route.name}): no lanes from {a} to {b}")
        if len(route.path) < 2:
            raise TownError(f"{source}.routes[{i}] ({route.name}): path needs at least 2 junctions")
    traffic = _build(Traffic, data.get("traffic", {}), f"{source}.traffic")
    scalars = {k: _number(data[k], f"{source}.{k}") for k in ("lane_width", "sidewalk_width", "speed_limit") if k in data}
    return Town(name=str(data["name"]), junctions=junctions, roads=tuple(roads), routes=routes,
                traffic=traffic, description=str(data.get("description", "")), **scalars)


def _check_graph(junctions: dict[str, Junction], roads: list[Road], source: str) -> None:
    """Each junction type has an arm count it can be built with; `major` must name neighbours."""
    arms: dict[str, list[str]] = {name: [] for name in junctions}
    for road in roads:
        arms[road.start].append(road.end)
        arms[road.end].append(road.start)
    for name, j in junctions.items():
        n = len(arms[name])
        need = {"link": (2, 2), "end": (1, 1), "signalised": (3, 4), "priority": (3, 4), "roundabout": (3, 6)}[j.type]
        if not need[0] <= n <= need[1]:
            raise TownError(f"{source}.junctions.{name}: a {j.type} junction needs {need[0]}-{need[1]} roads, has {n}")
        for m in j.major:
            if m not in arms[name]:
                raise TownError(f"{source}.junctions.{name}.major: {unknown('neighbour', m, arms[name])}")


def available_towns() -> list[str]:
    return sorted(p.stem for p in TOWN_DIR.glob("*.yaml"))


def is_town_path(name_or_path: str | Path) -> bool:
    """A town given as a file (a .yaml/.yml name), not as one of the package's names."""
    return Path(name_or_path).suffix in (".yaml", ".yml")


def check_town(name_or_path: str | Path) -> None:
    """TownError unless `name_or_path` is a shipped town's name or an existing town file."""
    if is_town_path(name_or_path):
        if not Path(name_or_path).is_file():
            raise TownError(f"town file {name_or_path}: no such file")
    elif str(name_or_path) not in available_towns():
        raise TownError(unknown("town", str(name_or_path), available_towns()) + ", or a path to a town .yaml file")


def load_town(name_or_path: str | Path) -> Town:
    """Load a shipped town by name (Town01..Town06) or any town file by path."""
    check_town(name_or_path)
    path = Path(name_or_path) if is_town_path(name_or_path) else TOWN_DIR / f"{name_or_path}.yaml"
    data = read_yaml(path, TownError, f"town file {path}")
    return parse_town(data, source=str(path) if is_town_path(name_or_path) else path.stem)
