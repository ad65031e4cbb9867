"""Skill scenarios as data: the YAML schema, its validation, and its instances.

A skill file names its skill, its pass rule (benchmark.skills.rules) and groups of instances. Each
group has a `base` scenario (town, weather, traffic seed, the ego's route, position and speed, the
lights' phases, other cars with scripted behaviours, pedestrians crossing) and `vary`, dotted keys
of the base with a list of values (instance i takes value i modulo the list's length) or a range
`{uniform: [lo, hi]}` (drawn per instance and key, seeded). docs/skills.md has the schema. Every
error is a ScenarioError on one line naming the file, the key, the value and what is allowed.
"""

from __future__ import annotations

import copy
import re
import zlib
from dataclasses import MISSING, dataclass, fields, replace
from pathlib import Path
from typing import Any

import numpy as np

from benchmark.sim.env import road_map_of
from benchmark.sim.road_map import RoadMap
from benchmark.sim.signals import GREEN, RED, YELLOW
from benchmark.sim.town import TownError, check_town, unknown
from benchmark.sim.vehicle import Car
from benchmark.sim.weather import WEATHERS
from benchmark.skills.rules import NEEDS, RULES
from benchmark.typed import read_yaml

SCENARIO_DIR = Path(__file__).parent / "scenarios"
STATES = (GREEN, YELLOW, RED)
SIDES = ("right", "left")
HALF_CAR = Car.LENGTH / 2


class ScenarioError(ValueError):
    """A skill file that does not follow the schema; the message names the file and the key."""


@dataclass(frozen=True)
class Trigger:
    """When a scripted event happens: at `time` seconds, or once the ego is within `ego_within`
    metres of the actor (CARLA scenario_runner's distance trigger)."""

    time: float | None = None
    ego_within: float | None = None


@dataclass(frozen=True)
class Step:
    """One entry of a car's script: from `at`, brake (m/s^2) down to `speed` (default 0), or
    accelerate (m/s^2) up to `speed` (default the car's initial speed)."""

    at: Trigger
    brake: float | None = None
    accelerate: float | None = None
    speed: float | None = None


@dataclass(frozen=True)
class Ego:
    """The ego on the first road of `route` (junction names): its front `to_line` metres before
    that road's end (the stop line), `lateral` metres left of the lane centre, `heading` degrees
    off the lane; the route ends `end` metres along its last road."""

    route: tuple[str, ...]
    to_line: float = 30.0
    speed: float = 0.0
    lateral: float = 0.0
    heading: float = 0.0
    end: float = 20.0


@dataclass(frozen=True)
class Light:
    """The light facing traffic entering `junction` from `arm` (default: the ego's) is in `state`
    for `remaining` more seconds; `green`, `yellow`, `all_red` replace the junction's timings."""

    junction: str
    state: str
    remaining: float
    arm: str | None = None
    green: float | None = None
    yellow: float | None = None
    all_red: float | None = None


@dataclass(frozen=True)
class CarSpec:
    """Another car: `gap` metres ahead of the ego's front on the ego's path, or on its own `route`
    with its front `to_line` metres before the first road's end (negative: into the junction).
    With a `script` it holds its speed and follows the script, ignoring everything else; without,
    it drives as the background traffic does (lights, right of way, car following)."""

    name: str = ""
    gap: float | None = None
    route: tuple[str, ...] = ()
    to_line: float | None = None
    speed: float = 0.0
    end: float = 40.0
    script: tuple[Step, ...] = ()


@dataclass(frozen=True)
class PedestrianSpec:
    """A pedestrian who steps off the kerb `at` a trigger, from the `side` (right or left) of the
    road: mid-block, `ahead` metres ahead of the ego's front on its first road, or over the
    crosswalk of `crosswalk` [junction, arm] (sides seen looking out of the junction along the arm)."""

    at: Trigger
    name: str = ""
    ahead: float | None = None
    crosswalk: tuple[str, ...] = ()
    side: str = "right"
    speed: float = 1.4


@dataclass(frozen=True)
class Scenario:
    """One instance, ready to drive."""

    skill: str
    rule: str
    name: str
    town: str
    ego: Ego
    weather: str = "CloudyNoon"
    seed: int = 0
    traffic: float = 0.0  # times the town's vehicle and pedestrian densities
    duration: float = 12.0
    lights: tuple[Light, ...] = ()
    cars: tuple[CarSpec, ...] = ()
    pedestrians: tuple[PedestrianSpec, ...] = ()


@dataclass(frozen=True)
class Skill:
    name: str
    rule: str
    description: str
    instances: tuple[Scenario, ...]


def fail(where: str, message: str) -> ScenarioError:
    return ScenarioError(f"{where}: {message}")


KINDS = {"float": "a number", "float | None": "a number", "int": "an integer", "str": "a name",
         "str | None": "a name", "tuple[str, ...]": "a list of names"}


def _value(value: Any, annotation: str, where: str) -> Any:
    """`value` checked against a field's annotation (kept as a string)."""
    number = isinstance(value, (int, float)) and not isinstance(value, bool)
    if value is None and annotation.endswith("None"):
        return None
    if annotation.startswith("float") and number:
        return float(value)
    if annotation == "int" and number and float(value).is_integer():
        return int(value)
    if annotation.startswith("str") and isinstance(value, (str, int)) and not isinstance(value, bool):
        return str(value)
    if annotation == "tuple[str, ...]" and isinstance(value, list) and all(isinstance(v, (str, int)) for v in value):
        return tuple(str(v) for v in value)
    raise fail(where, f"{value!r} is not allowed; expected {KINDS[annotation]}")


def _fields(cls: type, data: Any, where: str, **fixed: Any):
    """Dataclass `cls` from a mapping: every key known, typed as its field, none missing."""
    if not isinstance(data, dict):
        raise fail(where, f"expected a mapping, got {data!r}")
    allowed = [f.name for f in fields(cls) if f.name not in fixed]
    for key in data:
        if key not in allowed:
            raise fail(where, f"unknown key {key!r}; allowed: {', '.join(allowed)}")
    missing = [f.name for f in fields(cls) if f.name not in fixed and f.name not in data
               and f.default is MISSING and f.default_factory is MISSING]
    if missing:
        raise fail(where, f"missing key(s) {', '.join(missing)}")
    typed = {f.name: _value(data[f.name], f.type, f"{where}.{f.name}") for f in fields(cls) if f.name in data}
    return cls(**typed, **fixed)


def _positive(value: float | None, where: str, what: str, zero: bool = False) -> None:
    if value is not None and (value < 0 or (value == 0 and not zero)):
        raise fail(where, f"{value!r} is not allowed; {what}, {'0' if zero else 'above 0'} or more")


def _trigger(data: Any, where: str) -> Trigger:
    if isinstance(data, (int, float)) and not isinstance(data, bool):
        data = {"time": data}
    trigger = _fields(Trigger, data, where)
    if (trigger.time is None) == (trigger.ego_within is None):
        raise fail(where, f"{data!r}: give seconds (at: 2.0) or a distance ({{ego_within: 20}}), one of them")
    _positive(trigger.time, where, "seconds from the start", zero=True)
    _positive(trigger.ego_within, where + ".ego_within", "metres")
    return trigger


def _step(data: Any, where: str) -> Step:
    spec = dict(data) if isinstance(data, dict) else data
    at = _trigger(spec.pop("at", None), where + ".at") if isinstance(spec, dict) and "at" in spec else None
    if at is None:
        raise fail(where, "missing key 'at' (seconds, or {ego_within: metres})")
    step = _fields(Step, spec, where, at=at)
    if (step.brake is None) == (step.accelerate is None):
        raise fail(where, f"{data!r}: a step brakes or accelerates (brake: 6.0 or accelerate: 2.0), one of them")
    _positive(step.brake, where + ".brake", "a deceleration in m/s^2")
    _positive(step.accelerate, where + ".accelerate", "an acceleration in m/s^2")
    _positive(step.speed, where + ".speed", "a speed in m/s", zero=True)
    return step


def _route(road_map: RoadMap, route: tuple[str, ...], where: str) -> None:
    """Every junction is the town's and every leg has lanes, so the route can be planned."""
    names = list(road_map.town.junctions)
    if len(route) < 2:
        raise fail(where, f"{list(route)}: a route names at least 2 junctions")
    for name in route:
        if name not in road_map.town.junctions:
            raise fail(where, unknown("junction", name, names))
    for a, b in zip(route, route[1:]):
        if (f"{a}>{b}", f"{b}<{a}", 0) not in road_map.lanes:
            neighbours = sorted(nb for nb, arm in road_map.arms[a].items() if arm.lanes_out)
            raise fail(where, f"{list(route)}: no lanes from {a} to {b}; from {a} you can drive to {', '.join(neighbours)}")


def road_name(road_map: RoadMap, route: tuple[str, ...]) -> str:
    """The town's name of the road the route starts on (roads are named start-end either way)."""
    a, b = route[:2]
    return next(r.name for r in road_map.town.roads if {r.start, r.end} == {a, b})


def first_lane(road_map: RoadMap, route: tuple[str, ...]):
    return road_map.lanes[(f"{route[0]}>{route[1]}", f"{route[1]}<{route[0]}", 0)]


def _ego(data: Any, road_map: RoadMap, where: str) -> Ego:
    ego = _fields(Ego, data, where)
    _route(road_map, ego.route, where + ".route")
    length = first_lane(road_map, ego.route).length
    if not 0 <= ego.to_line <= length - HALF_CAR * 2:
        raise fail(where + ".to_line", f"{ego.to_line!r} is not allowed; metres from the front to the line, "
                   f"0-{length - 2 * HALF_CAR:.1f} on {ego.route[0]}-{ego.route[1]}")
    _positive(ego.speed, where + ".speed", "a speed in m/s", zero=True)
    _positive(ego.end, where + ".end", "metres along the route's last road")
    if abs(ego.lateral) > 1.5:
        raise fail(where + ".lateral", f"{ego.lateral!r} is not allowed; metres off the lane centre, -1.5 to 1.5")
    if abs(ego.heading) > 45:
        raise fail(where + ".heading", f"{ego.heading!r} is not allowed; degrees off the lane, -45 to 45")
    return ego


def timings(light: Light, road_map: RoadMap) -> tuple[float, float, float, int]:
    """(green, yellow, all_red, groups) of the light's junction, with the light's replacements."""
    junction = road_map.town.junctions[light.junction]
    groups = 1 + max(a.signal_group for a in road_map.arms[light.junction].values() if a.signal_group is not None)
    return (light.green or junction.green, light.yellow or junction.yellow,
            junction.all_red if light.all_red is None else light.all_red, groups)


def state_seconds(light: Light, road_map: RoadMap) -> float:
    """How long the light's state lasts in its junction's cycle."""
    green, yellow, all_red, groups = timings(light, road_map)
    return {GREEN: green, YELLOW: yellow, RED: groups * (green + yellow + all_red) - green - yellow}[light.state]


def _light(data: Any, road_map: RoadMap, ego: Ego, where: str) -> Light:
    light = _fields(Light, data, where)
    town = road_map.town
    signalised = [n for n, j in town.junctions.items() if j.type == "signalised"]
    if light.junction not in signalised:
        raise fail(where + ".junction", unknown("signalised junction", light.junction, signalised))
    arms = [nb for nb, arm in road_map.arms[light.junction].items() if arm.signal_group is not None]
    arm = light.arm or (ego.route[0] if ego.route[1] == light.junction else None)
    if arm is None:
        raise fail(where, f"arm missing; the ego does not enter {light.junction} first, so name the arm: one of "
                   f"{', '.join(arms)}")
    if arm not in arms:
        raise fail(where + ".arm", unknown("arm", arm, arms))
    if light.state not in STATES:
        raise fail(where + ".state", unknown("light state", light.state, list(STATES)))
    for key in ("green", "yellow", "all_red"):
        _positive(getattr(light, key), f"{where}.{key}", "seconds", zero=key == "all_red")
    longest = state_seconds(replace(light, arm=arm), road_map)
    if not 0 < light.remaining <= longest:
        raise fail(where + ".remaining", f"{light.remaining!r} is not allowed; seconds of {light.state} left, "
                   f"above 0 and at most {longest:g} (the {light.state} phase's length at {light.junction})")
    return replace(light, arm=arm)


def _car(data: Any, road_map: RoadMap, where: str, index: int) -> CarSpec:
    spec = dict(data) if isinstance(data, dict) else data
    script = tuple(_step(s, f"{where}.script[{k}]") for k, s in enumerate(spec.pop("script", None) or [])) \
        if isinstance(spec, dict) else ()
    car = _fields(CarSpec, spec, where, script=script)
    if (car.gap is None) == (not car.route):
        raise fail(where, "place the car by gap (metres ahead of the ego) or by route and to_line, one of them")
    if car.route:
        _route(road_map, car.route, where + ".route")
        if car.to_line is None:
            raise fail(where, "missing key 'to_line' (metres from the car's front to its first road's end)")
    _positive(car.gap, where + ".gap", "metres between the ego's front and the car's back", zero=True)
    _positive(car.speed, where + ".speed", "a speed in m/s", zero=True)
    return replace(car, name=car.name or f"car{index}")


def _pedestrian(data: Any, road_map: RoadMap, ego: Ego, where: str, index: int) -> PedestrianSpec:
    spec = dict(data) if isinstance(data, dict) else data
    if not isinstance(spec, dict) or "at" not in spec:
        raise fail(where, "missing key 'at' (when the pedestrian steps off the kerb: seconds, or {ego_within: metres})")
    person = _fields(PedestrianSpec, spec, where, at=_trigger(spec.pop("at"), where + ".at"))
    if (person.ahead is None) == (not person.crosswalk):
        raise fail(where, "place the crossing by ahead (metres ahead of the ego) or by crosswalk [junction, arm], one of them")
    if person.side not in SIDES:
        raise fail(where + ".side", unknown("side", person.side, list(SIDES)))
    _positive(person.speed, where + ".speed", "a walking speed in m/s")
    if person.ahead is not None:
        road = road_name(road_map, ego.route)
        if not any(w.kind == "sidewalk" and w.road == road for w in road_map.walkways):
            raise fail(where + ".ahead", f"road {road} has no sidewalks to cross from; cross at a crosswalk instead")
        room = ego.to_line - 2.0
        if not 0 < person.ahead <= room:
            raise fail(where + ".ahead", f"{person.ahead!r} is not allowed; metres ahead of the ego's front on its "
                       f"first road, above 0 and at most {room:.1f} (2 m before the line)")
    else:
        if len(person.crosswalk) != 2:
            raise fail(where + ".crosswalk", f"{list(person.crosswalk)}: give [junction, arm]")
        junction, arm = person.crosswalk
        walks = {(w.junction, w.arm) for w in road_map.walkways if w.kind == "crosswalk"}
        if (junction, arm) not in walks:
            raise fail(where + ".crosswalk", unknown("crosswalk", f"{junction}/{arm}",
                                                      sorted(f"{j}/{a}" for j, a in walks)))
    return replace(person, name=person.name or f"pedestrian{index}")


def parse_scenario(data: Any, skill: str, rule: str, name: str, where: str) -> Scenario:
    """Validate one instance's mapping; the road map checks the routes, lights and crossings."""
    if not isinstance(data, dict):
        raise fail(where, f"expected a mapping, got {type(data).__name__}")
    data = dict(data)
    allowed = [f.name for f in fields(Scenario) if f.name not in ("skill", "rule", "name")]
    for key in data:
        if key not in allowed:
            raise fail(where, f"unknown key {key!r}; allowed: {', '.join(allowed)}")
    for key in ("town", "ego"):
        if key not in data:
            raise fail(where, f"missing key {key!r}")
    try:
        check_town(str(data["town"]))
    except TownError as err:
        raise fail(where + ".town", str(err)) from None
    road_map = road_map_of(str(data["town"]))
    ego = _ego(data.pop("ego"), road_map, where + ".ego")
    nested = {}
    for key in ("lights", "cars", "pedestrians"):
        items = data.pop(key, None) or []
        if not isinstance(items, list):
            raise fail(f"{where}.{key}", f"expected a list, got {items!r}")
        nested[key] = items
    lights = tuple(_light(x, road_map, ego, f"{where}.lights[{k}]") for k, x in enumerate(nested["lights"]))
    cars = tuple(_car(x, road_map, f"{where}.cars[{k}]", k) for k, x in enumerate(nested["cars"]))
    people = tuple(_pedestrian(x, road_map, ego, f"{where}.pedestrians[{k}]", k)
                   for k, x in enumerate(nested["pedestrians"]))
    scenario = _fields(Scenario, data, where, skill=skill, rule=rule, name=name, ego=ego, lights=lights, cars=cars,
                       pedestrians=people)
    if scenario.weather not in WEATHERS:
        raise fail(where + ".weather", unknown("weather", scenario.weather, list(WEATHERS)))
    _positive(scenario.traffic, where + ".traffic", "a scale of the town's densities", zero=True)
    _positive(scenario.duration, where + ".duration", "seconds")
    return scenario


# ---------------------------------------------------------------- instances
_TOKEN = re.compile(r"^([A-Za-z_]\w*)(?:\[(\d+)\])?$")


def _assign(data: dict, key: str, value: Any, where: str) -> None:
    """Set dotted `key` (e.g. cars[0].script[1].at) in `data`; every part but the last must exist."""
    node: Any = data
    parts = key.split(".")
    for n, part in enumerate(parts):
        match = _TOKEN.match(part)
        if match is None or not isinstance(node, dict):
            raise fail(where, f"vary key {key!r}: {part!r} is not a key of the base")
        name, index = match.group(1), match.group(2)
        last = n == len(parts) - 1
        if index is None:
            if last:
                node[name] = value
                return
            if name not in node:
                raise fail(where, f"vary key {key!r}: the base has no {'.'.join(parts[:n + 1])}; "
                           f"its keys there: {', '.join(node) or 'none'}")
            node = node[name]
            continue
        items = node.get(name)
        if not isinstance(items, list) or int(index) >= len(items):
            count = len(items) if isinstance(items, list) else 0
            raise fail(where, f"vary key {key!r}: the base's {name} has {count} entries, no [{index}]")
        if last:
            items[int(index)] = value
            return
        node = items[int(index)]


def _draw(spec: Any, key: str, i: int, salt: str, where: str) -> Any:
    """Instance i's value of a vary entry: a list's value i (cycled), or a seeded uniform draw."""
    if isinstance(spec, list) and spec:
        return spec[i % len(spec)]
    if isinstance(spec, dict) and set(spec) == {"uniform"}:
        lo_hi = spec["uniform"]
        ok = isinstance(lo_hi, list) and len(lo_hi) == 2 and all(
            isinstance(v, (int, float)) and not isinstance(v, bool) for v in lo_hi) and lo_hi[0] <= lo_hi[1]
        if not ok:
            raise fail(f"{where}.{key}", f"{spec!r}: a range is {{uniform: [lo, hi]}} with numbers lo <= hi")
        rng = np.random.default_rng([zlib.crc32(f"{salt}:{key}".encode()), i])
        return round(float(rng.uniform(*lo_hi)), 2)
    raise fail(f"{where}.{key}", f"{spec!r}: vary a key by a non-empty list of values or by {{uniform: [lo, hi]}}")


def parse_skill(data: Any, source: str) -> Skill:
    """Validate a skill file's mapping and expand its groups into instances, the groups interleaved
    (the first n instances of a skill cover its groups)."""
    if not isinstance(data, dict):
        raise fail(source, "expected a mapping at the top level")
    top = ("skill", "rule", "description", "groups")
    for key in data:
        if key not in top:
            raise fail(source, f"unknown key {key!r}; allowed: {', '.join(top)}")
    for key in ("skill", "rule", "groups"):
        if key not in data:
            raise fail(source, f"missing key {key!r}")
    skill, rule = str(data["skill"]), str(data["rule"])
    if rule not in RULES:
        raise fail(f"{source}: rule", unknown("rule", rule, list(RULES)))
    groups = data["groups"]
    if not isinstance(groups, list) or not groups:
        raise fail(f"{source}: groups", "expected a non-empty list of groups (name, count, base, vary)")
    expanded = []
    for g, group in enumerate(groups):
        where = f"{source}: groups[{g}]"
        if not isinstance(group, dict):
            raise fail(where, f"expected a mapping, got {type(group).__name__}")
        for key in group:
            if key not in ("name", "count", "base", "vary"):
                raise fail(where, f"unknown key {key!r}; allowed: name, count, base, vary")
        name = str(group.get("name", f"g{g}"))
        count = group.get("count", 1)
        if not isinstance(count, int) or isinstance(count, bool) or count < 1:
            raise fail(where + ".count", f"{count!r} is not allowed; the number of instances, 1 or more")
        base, vary = group.get("base"), group.get("vary") or {}
        if not isinstance(base, dict):
            raise fail(where + ".base", "expected a mapping: the scenario every instance starts from")
        if not isinstance(vary, dict):
            raise fail(where + ".vary", "expected a mapping of dotted keys to lists or {uniform: [lo, hi]}")
        checked = parse_scenario(base, skill, rule, f"{skill}/{name}/base", where + ".base")
        needs = NEEDS.get(rule)
        if needs and not getattr(checked, needs):
            raise fail(where + ".base", f"rule {rule} reads the scenario's {needs}, and it sets none")
        instances = []
        for i in range(count):
            item = copy.deepcopy(base)
            item["seed"] = int(base.get("seed", 0)) + i
            for key, spec in vary.items():
                _assign(item, str(key), _draw(spec, str(key), i, f"{skill}/{name}", where + ".vary"), where + ".vary")
            instances.append(parse_scenario(item, skill, rule, f"{skill}/{name}/{i}", f"{where}.instance[{i}]"))
        expanded.append(instances)
    interleaved = [group[i] for i in range(max(map(len, expanded))) for group in expanded if i < len(group)]
    return Skill(skill, rule, str(data.get("description", "")), tuple(interleaved))


def available_skills() -> list[str]:
    """The shipped skills, in the order the suite drives and prints them."""
    return [p.stem for p in sorted(SCENARIO_DIR.glob("*.yaml"), key=lambda p: (ORDER.index(p.stem)
                                                                                 if p.stem in ORDER else 99, p.stem))]


ORDER = ["stop_red", "go_green", "yellow", "lead_brake", "pedestrian", "stop_sign", "turn_left", "turn_right",
         "roundabout", "lane_keeping"]


def load_skill(name_or_path: str | Path) -> Skill:
    """A shipped skill by name or any skill file by path (.yaml)."""
    is_path = Path(name_or_path).suffix in (".yaml", ".yml")
    if is_path:
        path = Path(name_or_path)
        if not path.is_file():
            raise ScenarioError(f"skill file {path}: no such file")
    elif str(name_or_path) not in available_skills():
        raise ScenarioError(unknown("skill", str(name_or_path), available_skills()) + ", or a path to a skill .yaml file")
    else:
        path = SCENARIO_DIR / f"{name_or_path}.yaml"
    source = str(path) if is_path else path.name
    return parse_skill(read_yaml(path, ScenarioError, f"skill file {source}"), source)
