"""Routes: from a junction sequence to a lane path (with the lane changes a turn needs) and the
reference polyline that route completion and deviation are measured on."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from benchmark.sim.lanes import PolylineLane
from benchmark.sim.road_map import LaneIndex, RoadMap
from benchmark.sim.town import Route


@dataclass
class RoutePlan:
    name: str
    lanes: list[LaneIndex]  # consecutive lanes; a side lane of the previous one is a lane change
    start_s: float
    reference: PolylineLane  # the route's centreline from start to end
    length: float


def _movement(road_map: RoadMap, junction: str, came: str, goes: str, lane_in: int | None) -> LaneIndex:
    """The junction movement from arm `came` to arm `goes`, preferring one from `lane_in`."""
    a, b = f"{junction}<{came}", f"{junction}>{goes}"
    options = road_map.network.graph[a][b]
    ids = range(len(options))
    if lane_in is not None:
        for i in ids:
            if getattr(options[i], "from_lane", None) == lane_in:
                return (a, b, i)
    return (a, b, 0)


def _ring(road_map: RoadMap, junction: str, came: str, goes: str) -> list[LaneIndex]:
    """Entry, ring segments and exit of a roundabout, by walking the lane graph."""
    entry = next(i for i in road_map.lanes if i[0] == f"{junction}<{came}" and i[2] == 0)
    path = [entry]
    while True:
        succ = road_map.successors[path[-1]]
        exit_ = [i for i in succ if i[1] == f"{junction}>{goes}"]
        if exit_:
            return path + exit_[:1]
        path.append(next(i for i in succ if i[1].startswith(f"{junction}@")))
        if len(path) > 20:
            raise ValueError(f"no way round {junction} from {came} to {goes}")


def plan_route(road_map: RoadMap, route: Route, max_length: float | None = None) -> RoutePlan:
    """Lane path for `route`; `max_length` shortens it (profiles use that for cheap evaluation)."""
    path = route.path
    lanes: list[LaneIndex] = []
    for n in range(len(path) - 1):
        a, b = path[n], path[n + 1]
        road = f"{a}>{b}", f"{b}<{a}"
        arrival = lanes[-1] if lanes else None
        if n + 2 < len(path):
            if road_map.town.junctions[b].type == "roundabout":
                through = _ring(road_map, b, a, path[n + 2])
                need = 0
            else:
                nlanes = len(road_map.network.graph[road[0]][road[1]])
                through = [_movement(road_map, b, a, path[n + 2], None)]
                mv = road_map.lanes[through[0]]
                need = getattr(mv, "from_lane", 0)
                through = [_movement(road_map, b, a, path[n + 2], need)] if need < nlanes else through
        else:
            through, need = [], None
        start = getattr(road_map.lanes[arrival], "to_lane", 0) if arrival else (need or 0)
        lanes.append((*road, start))
        if need is not None:
            step = 1 if need > start else -1
            for i in range(start + step, need + step, step) if need != start else ():
                lanes.append((*road, i))
        lanes.extend(through)
    pieces, start_s = [], route.start_s
    for k, index in enumerate(lanes):
        if k + 1 < len(lanes) and lanes[k + 1][:2] == index[:2]:
            continue  # a lane change: measure the route on the lane the car ends up in
        lane = road_map.lanes[index]
        s0 = start_s if all(lane_[:2] == index[:2] for lane_ in lanes[:k]) else 0.0
        s1 = lane.length if k + 1 < len(lanes) else min(route.end_s, lane.length)
        s = np.arange(s0, s1, 1.0)
        pieces.append(lane.positions(np.append(s, s1)))
    reference = PolylineLane(np.concatenate(pieces), 3.5, 10.0)
    plan = RoutePlan(route.name, lanes, min(start_s, road_map.lanes[lanes[0]].length - 1), reference, reference.length)
    if max_length is not None and plan.length > max_length:
        plan = _shorten(road_map, plan, max_length)
    return plan


def _shorten(road_map: RoadMap, plan: RoutePlan, max_length: float) -> RoutePlan:
    """Cut the route after `max_length` metres: keep lanes until then and the reference up to it."""
    reference = PolylineLane(plan.reference.positions(np.append(np.arange(0, max_length, 1.0), max_length)), 3.5, 10.0)
    end = reference.position(reference.length, 0)
    keep, covered = [], -plan.start_s
    for index in plan.lanes:
        keep.append(index)
        covered += road_map.lanes[index].length
        s, r = road_map.lanes[index].local_coordinates(end)
        if abs(r) < 2.0 and 0 <= s <= road_map.lanes[index].length:
            break
    return RoutePlan(plan.name, keep + _tail(road_map, keep[-1]), plan.start_s, reference, reference.length)


def random_route(road_map: RoadMap, rng: np.random.Generator, length: float, name: str = "random") -> Route:
    """A random drive through the town graph of about `length` metres, as the paper's data
    collection randomises routes: a random road, then a random turn at every junction."""
    town = road_map.town
    edges = [(r.start, r.end) for r in town.roads if r.forward] + [(r.end, r.start) for r in town.roads if r.backward]
    exits: dict[str, list[str]] = {}
    for a, b in edges:
        exits.setdefault(a, []).append(b)
    a, b = edges[int(rng.integers(len(edges)))]
    path, total = [a, b], float(np.linalg.norm(np.subtract(town.junctions[b].pos, town.junctions[a].pos)))
    while total < length:
        here = path[-1]
        through = road_map.network.graph.get(f"{here}<{path[-2]}", {})
        options = [c for c in exits.get(here, []) if c != path[-2]
                   and (town.junctions[here].type == "roundabout" or f"{here}>{c}" in through)]
        if not options:
            break
        nxt = options[int(rng.integers(len(options)))]
        total += float(np.linalg.norm(np.subtract(town.junctions[nxt].pos, town.junctions[path[-1]].pos)))
        path.append(nxt)
    return Route(name, tuple(path), start_s=5.0, end_s=20.0)


def _tail(road_map: RoadMap, last: LaneIndex) -> list[LaneIndex]:
    """A lane beyond the route's end, so that a car can drive past the finish line."""
    succ = road_map.successors.get(last, [])
    return succ[:1]
