"""Towns as data: what a town holds, and the loader (the format's contract: benchmark/sim/town_contract.py).

A town file names junctions (points with a control type), roads between them (lanes per
direction, speed limit, curvature, sidewalks, parked cars and barriers) and routes (junction
sequences). Geometry is derived from it in `benchmark.sim.road_map`; a user adds a town by
writing a file, no code.
"""

from __future__ import annotations

import difflib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from benchmark.typed import read_yaml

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
    source: str = ""  # the file (or shipped town) it was read from: the head of its errors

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


def parse_town(data: Any, source: str = "town") -> Town:
    """Check a town mapping (as read from YAML) against the contract (benchmark/sim/town_contract.py)
    and return the Town; errors name `source` and the key."""
    from benchmark.sim.town_contract import parse

    return parse(data, source)


def repeated_key(text: str) -> str | None:
    """The first key a mapping of this YAML text repeats, with both lines: YAML keeps the last one
    silently, so a junction, route or spec key given twice would vanish without a word."""
    import yaml

    try:
        root = yaml.compose(text)
    except (yaml.YAMLError, UnicodeDecodeError):
        return None  # not YAML: read_yaml names where parsing stopped

    def walk(node: Any, where: str) -> str | None:
        if isinstance(node, yaml.MappingNode):
            seen: dict[str, int] = {}
            for key, child in node.value:
                name = f"{where}.{key.value}" if where else str(key.value)
                if key.value in seen:
                    return f"{name} (lines {seen[key.value] + 1} and {key.start_mark.line + 1})"
                seen[key.value] = key.start_mark.line
                found = walk(child, name)
                if found:
                    return found
        elif isinstance(node, yaml.SequenceNode):
            for i, child in enumerate(node.value):
                found = walk(child, f"{where}[{i}]")
                if found:
                    return found
        return None

    return walk(root, "")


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


def shipped_route_count(name: str) -> int:
    """The routes of shipped town `name` (TownError naming the valid ones for another name), counted
    in its file without building its lanes, so that a spec checks its route indices without
    highway-env. tests/test_spec_imports.py loads each shipped town whole and compares."""
    check_town(name)
    return len(read_yaml(TOWN_DIR / f"{name}.yaml", TownError, f"town file {name}")["routes"])


def load_town(name_or_path: str | Path) -> Town:
    """Load a shipped town by name (Town01..Town06) or any town file by path."""
    check_town(name_or_path)
    path = Path(name_or_path) if is_town_path(name_or_path) else TOWN_DIR / f"{name_or_path}.yaml"
    source = str(path) if is_town_path(name_or_path) else path.stem
    data = read_yaml(path, TownError, f"town file {path}")
    twice = repeated_key(path.read_text())
    if twice:
        raise TownError(f"{source}: {twice}: given twice; each key once")
    return parse_town(data, source=source)
