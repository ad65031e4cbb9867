"""From a Town (data) to geometry: highway-env lanes, junction movements, signals, sidewalks.

Conventions: x east, y north, headings counter-clockwise; traffic drives on the right; lane 0 of
a road is the kerb lane. A road lane from junction A to B runs from node "A>B" to node "B<A"; a
junction movement runs from "J<A" to "J>B"; roundabout ring nodes are "J@k".
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from highway_env.road.lane import LineType
from highway_env.road.road import RoadNetwork

from benchmark.sim.lanes import PolylineLane, arc, bezier, offset_polyline
from benchmark.sim.town import Town

LaneIndex = tuple[str, str, int]

SHOULDER = 2.0  # kerb strip between the outer lane and the sidewalk; parked cars stand here
CROSSWALK_WIDTH = 3.0
GRID = 10.0  # cell size (m) of the lane spatial index
CONFLICT_DISTANCE = 2.4  # two movement paths closer than this (m) cannot be used at once
# Right of way inside a junction, higher goes first (see docs/deviations.md).
PRIORITY = {"ring": 3, "major": 3, "signal": 2, "major_left": 2, "signal_left": 1, "minor": 1, "entry": 1}


@dataclass
class Arm:
    """Where a road meets a junction: `u` points out of the junction along the road."""

    junction: str
    neighbour: str
    angle: float
    u: np.ndarray
    extent_left: float  # road half width to the left of u (lanes only)
    extent_right: float
    lanes_in: int
    lanes_out: int
    stop_line: tuple[np.ndarray, np.ndarray] | None = None
    signal_group: int | None = None
    stop_sign: bool = False


@dataclass
class LaneInfo:
    """What a lane is for driving rules: a road lane, or a movement through a junction."""

    kind: str  # "road", "movement", "ring"
    junction: str | None = None
    arm_in: str | None = None  # neighbour the movement comes from
    turn: str = "straight"
    priority: int = 0
    # conflicting lane -> (first s on this lane that is too close, last such s, first s on other, last s on other)
    conflicts: dict[LaneIndex, tuple[float, float, float, float]] = field(default_factory=dict)
    crosswalks: list[int] = field(default_factory=list)  # walkways this movement drives across


@dataclass
class Walkway:
    """A sidewalk stretch, corner or crosswalk between two sidewalk nodes."""

    a: tuple[str, str, str]
    b: tuple[str, str, str]
    points: np.ndarray
    kind: str  # "sidewalk", "corner", "crosswalk"
    junction: str | None = None
    arm: str | None = None
    road: str | None = None
    length: float = 0.0


@dataclass
class RoadMap:
    town: Town
    network: RoadNetwork
    lanes: dict[LaneIndex, PolylineLane]
    info: dict[LaneIndex, LaneInfo]
    successors: dict[LaneIndex, list[LaneIndex]]
    arms: dict[str, dict[str, Arm]]
    junction_radius: dict[str, float]
    walkways: list[Walkway]
    obstacles: list[tuple[str, np.ndarray, float]]  # kind, position, heading
    road_centres: dict[str, np.ndarray]
    road_lanes: float = 0.0  # total km of road (both directions) for traffic density

    grid: dict[tuple[int, int], list[LaneIndex]] = field(default_factory=dict)

    def lanes_near(self, position: np.ndarray) -> list[LaneIndex]:
        """Lanes passing within about one grid cell of `position` (a spatial index, not a scan)."""
        return self.grid.get((int(position[0] // GRID), int(position[1] // GRID)), [])

    def nearest_lane(self, position: np.ndarray) -> tuple[LaneIndex, float, float]:
        """(lane, s, distance) of the nearest centreline point of any driving lane, junction
        movements included: CARLA's `get_waypoint(location, project_to_road=True)`. The lanes near
        `position` are searched, every lane where none is."""
        best: tuple[LaneIndex, float, float] | None = None
        for index in self.lanes_near(position) or list(self.lanes):
            lane = self.lanes[index]
            s, distance = lane.project(position, 0.0, lane.length)
            if best is None or distance < best[2]:
                best = (index, s, distance)
        return best

    def side_lanes(self, index: LaneIndex) -> list[LaneIndex]:
        a, b, i = index
        n = len(self.network.graph[a][b])
        return [(a, b, j) for j in (i - 1, i + 1) if 0 <= j < n]


def _road_centreline(start: np.ndarray, end: np.ndarray, curvature: float) -> np.ndarray:
    """Straight, or a circular arc of the given signed curvature (1/m, positive bends left)."""
    chord = float(np.linalg.norm(end - start))
    if abs(curvature) < 1e-6:
        n = max(2, int(chord // 20) + 2)
        return np.linspace(start, end, n)
    radius = 1.0 / abs(curvature)
    if chord > 2 * radius:
        raise ValueError(f"curvature {curvature} too tight for a road of {chord:.0f} m between its junctions "
                         f"(at most {2 / chord:.4g} 1/m: a circle through both ends)")
    d = (end - start) / chord
    left = np.array([-d[1], d[0]])
    sign = np.sign(curvature)
    centre = (start + end) / 2 + sign * left * np.sqrt(radius**2 - (chord / 2) ** 2)
    a0 = np.arctan2(*(start - centre)[::-1])
    a1 = np.arctan2(*(end - centre)[::-1])
    if sign > 0 and a1 < a0:
        a1 += 2 * np.pi
    if sign < 0 and a1 > a0:
        a1 -= 2 * np.pi
    return arc(centre, radius, a0, a1, step=2.0)


def _trim(points: np.ndarray, s0: float, s1: float) -> np.ndarray:
    """The part of a polyline between arc lengths s0 and s1."""
    lane = PolylineLane(points, 1.0, 1.0)
    s = np.concatenate([[s0], lane.cum[(lane.cum > s0) & (lane.cum < s1)], [s1]])
    return lane.positions(s)


def _extents(road, forward: bool) -> tuple[float, float]:
    """(left, right) lane extents of a road seen driving in its forward or backward direction."""
    if road.forward and road.backward:
        return (road.backward, road.forward) if forward else (road.forward, road.backward)
    n = road.forward or road.backward
    return (n / 2, n / 2)


def road_arms(town: Town) -> tuple[dict[str, np.ndarray], dict[str, dict[str, Arm]]]:
    """Each road's centreline and each junction's arms: what the town contract measures before the
    lanes are built (benchmark/sim/town_contract.py)."""
    w = town.lane_width
    pos = {n: np.array(j.pos, dtype=float) for n, j in town.junctions.items()}
    centres: dict[str, np.ndarray] = {}
    arms: dict[str, dict[str, Arm]] = {n: {} for n in town.junctions}
    for road in town.roads:
        pts = _road_centreline(pos[road.start], pos[road.end], road.curvature)
        centres[road.name] = pts
        for here, there, seq, fwd in ((road.start, road.end, pts, True), (road.end, road.start, pts[::-1], False)):
            u = seq[1] - seq[0]
            u = u / np.linalg.norm(u)
            left, right = _extents(road, fwd)
            lanes_out = road.forward if fwd else road.backward
            lanes_in = road.backward if fwd else road.forward
            arms[here][there] = Arm(here, there, float(np.arctan2(u[1], u[0])), u, left * w, right * w,
                                    lanes_in, lanes_out)
    return centres, arms


def junction_radii(town: Town, arms: dict[str, dict[str, Arm]]) -> dict[str, float]:
    """How far from its centre each junction trims its roads (m): their lanes start there."""
    radius = {}
    for name, j in town.junctions.items():
        widest = max(max(a.extent_left, a.extent_right) for a in arms[name].values())
        if j.type == "link":  # a longer transition where the lane count changes
            counts = {(a.lanes_in, a.lanes_out) for a in arms[name].values()}
            radius[name] = 3.0 if len({n for pair in counts for n in pair}) == 1 else 15.0
        elif j.type == "end":
            radius[name] = 0.0
        elif j.type == "roundabout":
            radius[name] = j.radius + widest + SHOULDER + town.sidewalk_width
        else:
            radius[name] = widest + SHOULDER + town.sidewalk_width + CROSSWALK_WIDTH
    return radius


def build_road_map(town: Town) -> RoadMap:
    w = town.lane_width
    pos = {n: np.array(j.pos, dtype=float) for n, j in town.junctions.items()}
    centres, arms = road_arms(town)
    radius = junction_radii(town, arms)

    network = RoadNetwork()
    lanes: dict[LaneIndex, PolylineLane] = {}
    info: dict[LaneIndex, LaneInfo] = {}
    successors: dict[LaneIndex, list[LaneIndex]] = {}

    def add(a: str, b: str, lane: PolylineLane, meta: LaneInfo) -> LaneIndex:
        network.add_lane(a, b, lane)
        index = (a, b, len(network.graph[a][b]) - 1)
        lanes[index], info[index], successors[index] = lane, meta, []
        return index

    total_km = 0.0
    for road in town.roads:
        pts = centres[road.name]
        length = PolylineLane(pts, 1.0, 1.0).length
        trimmed = _trim(pts, radius[road.start], length - radius[road.end])
        limit = road.speed_limit or town.speed_limit
        total_km += (road.forward + road.backward) * (length - radius[road.start] - radius[road.end]) / 1000
        for a, b, seq, n, fwd in ((road.start, road.end, trimmed, road.forward, True),
                                  (road.end, road.start, trimmed[::-1], road.backward, False)):
            left, right = _extents(road, fwd)
            for i in range(n):
                lateral = -(right - i - 0.5) * w  # lane 0 at the kerb, to the right
                kerb = LineType.CONTINUOUS_LINE if i == 0 else LineType.STRIPED
                inner = LineType.CONTINUOUS_LINE if i == n - 1 else LineType.STRIPED
                add(f"{a}>{b}", f"{b}<{a}", PolylineLane(offset_polyline(seq, lateral), w, limit, (inner, kerb)),
                    LaneInfo("road"))

    for name, j in town.junctions.items():
        if j.type == "roundabout":
            _roundabout(name, j, pos[name], arms[name], radius[name], lanes, add, w, town.speed_limit)
        elif j.type != "end":
            _movements(name, j, arms[name], lanes, add, town.speed_limit)
    _link_successors(lanes, info, successors)
    _find_conflicts(lanes, info, successors)
    for name, j in town.junctions.items():
        _controls(name, j, pos[name], arms[name], radius[name], lanes, w)
    walkways = _walkways(town, pos, arms, radius, centres) if town.sidewalk_width > 0 else []
    _crossings(lanes, info, walkways)
    obstacles = _obstacles(town, lanes, centres, radius)
    return RoadMap(town, network, lanes, info, successors, arms, radius, walkways, obstacles, centres, total_km,
                   _grid(lanes))


def _grid(lanes: dict[LaneIndex, PolylineLane]) -> dict[tuple[int, int], list[LaneIndex]]:
    grid: dict[tuple[int, int], list[LaneIndex]] = {}
    for index, lane in lanes.items():
        pts = lane.positions(np.arange(0.0, lane.length + 1.0, 2.0))
        cells = {(int(x // GRID) + dx, int(y // GRID) + dy) for x, y in pts for dx in (-1, 0, 1) for dy in (-1, 0, 1)}
        for cell in cells:
            grid.setdefault(cell, []).append(index)
    return grid


def _end_pose(lanes: dict, index: LaneIndex, at_end: bool) -> tuple[np.ndarray, float]:
    lane = lanes[index]
    s = lane.length if at_end else 0.0
    return lane.position(s, 0), lane.heading_at(s - 1e-3 if at_end else 0.0)


def _turn(h_in: float, h_out: float) -> str:
    d = (h_out - h_in + np.pi) % (2 * np.pi) - np.pi
    if abs(d) < np.radians(35):
        return "straight"
    if abs(d) > np.radians(150):
        return "uturn"
    return "left" if d > 0 else "right"


def _movements(name: str, j, arms: dict[str, Arm], lanes: dict, add, limit: float) -> None:
    """Junction turns: straight lane i to lane i, right turns kerb to kerb, left turns inner to inner."""
    for a, arm_in in arms.items():
        for b, arm_out in arms.items():
            if a == b or not arm_in.lanes_in or not arm_out.lanes_out:
                continue
            p_in, h_in = _end_pose(lanes, (f"{a}>{name}", f"{name}<{a}", 0), True)
            p_out, h_out = _end_pose(lanes, (f"{name}>{b}", f"{b}<{name}", 0), False)
            turn = _turn(h_in, h_out)
            if turn == "uturn":
                continue
            n_in, n_out = arm_in.lanes_in, arm_out.lanes_out
            # Straight on, lanes pair from the median: a lane drop merges the kerb lanes, an added
            # lane opens at the kerb. Right turns kerb to kerb, left turns inner to inner.
            straight = [(i, int(np.clip(i - (n_in - n_out), 0, n_out - 1))) for i in range(n_in)]
            pairs = {"straight": straight, "right": [(0, 0)], "left": [(n_in - 1, n_out - 1)]}[turn]
            if j.type == "link":
                pairs = straight
            prio = _movement_priority(j, a, turn, arms)
            for i, o in pairs:
                p0, h0 = _end_pose(lanes, (f"{a}>{name}", f"{name}<{a}", i), True)
                p1, h1 = _end_pose(lanes, (f"{name}>{b}", f"{b}<{name}", o), False)
                lane = PolylineLane(bezier(p0, h0, p1, h1), lanes[(f"{a}>{name}", f"{name}<{a}", i)].width, limit,
                                    (LineType.NONE, LineType.NONE))
                lane.from_lane, lane.to_lane = i, o
                add(f"{name}<{a}", f"{name}>{b}", lane, LaneInfo("movement", name, a, turn, prio))


def _movement_priority(j, arm_in: str, turn: str, arms: dict[str, Arm]) -> int:
    if j.type == "signalised":
        return PRIORITY["signal_left" if turn == "left" else "signal"]
    if j.type == "priority":
        major = _major_arms(j, arms)
        if arm_in in major:
            return PRIORITY["major_left" if turn == "left" else "major"]
        return PRIORITY["minor"]
    return PRIORITY["major"]  # link: one movement per lane


def _major_arms(j, arms: dict[str, Arm]) -> tuple[str, ...]:
    """The major road of a priority junction: as given, else the two most opposite arms."""
    if j.major:
        return j.major
    names = list(arms)
    best, pair = -2.0, (names[0], names[1])
    for x in range(len(names)):
        for y in range(x + 1, len(names)):
            opposite = -float(arms[names[x]].u @ arms[names[y]].u)
            if opposite > best:
                best, pair = opposite, (names[x], names[y])
    return pair


def _roundabout(name: str, j, centre: np.ndarray, arms: dict[str, Arm], r_j: float, lanes: dict, add,
                w: float, limit: float) -> None:
    """A one-lane ring driven counter-clockwise; entries give way to the ring."""
    R = j.radius
    keys = []  # (angle, kind, neighbour)
    for nb, arm in arms.items():
        spread = np.arctan2(w * 1.2, R)
        if arm.lanes_in:
            keys.append((arm.angle + spread, "entry", nb))
        if arm.lanes_out:
            keys.append((arm.angle - spread, "exit", nb))
    keys.sort()
    n = len(keys)
    ring_limit = min(limit, 6.0)
    for k in range(n):
        a0, a1 = keys[k][0], keys[(k + 1) % n][0]
        if a1 <= a0:
            a1 += 2 * np.pi
        add(f"{name}@{k}", f"{name}@{(k + 1) % n}", PolylineLane(arc(centre, R, a0, a1), w, ring_limit,
                                                                 (LineType.CONTINUOUS_LINE, LineType.CONTINUOUS_LINE)),
            LaneInfo("ring", name, priority=PRIORITY["ring"]))
    for k, (ang, kind, nb) in enumerate(keys):
        ring_p = centre + R * np.array([np.cos(ang), np.sin(ang)])
        tangent = ang + np.pi / 2
        if kind == "entry":
            for i in range(arms[nb].lanes_in):
                p0, h0 = _end_pose(lanes, (f"{nb}>{name}", f"{name}<{nb}", i), True)
                add(f"{name}<{nb}", f"{name}@{k}", PolylineLane(bezier(p0, h0, ring_p, tangent), w, ring_limit,
                                                                 (LineType.NONE, LineType.NONE)),
                    LaneInfo("movement", name, nb, "right", PRIORITY["entry"]))
        else:
            p1, h1 = _end_pose(lanes, (f"{name}>{nb}", f"{nb}<{name}", 0), False)
            add(f"{name}@{k}", f"{name}>{nb}", PolylineLane(bezier(ring_p, tangent, p1, h1), w, ring_limit,
                                                             (LineType.NONE, LineType.NONE)),
                LaneInfo("movement", name, None, "right", PRIORITY["ring"]))


def _link_successors(lanes: dict, info: dict, successors: dict) -> None:
    """Lane graph: a lane continues into the lanes that start at its end node and point."""
    by_start: dict[str, list[LaneIndex]] = {}
    for index in lanes:
        by_start.setdefault(index[0], []).append(index)
    for index, lane in lanes.items():
        end = lane.position(lane.length, 0)
        for nxt in by_start.get(index[1], []):
            if np.linalg.norm(lanes[nxt].position(0, 0) - end) < 0.5:
                successors[index].append(nxt)


def _find_conflicts(lanes: dict, info: dict, successors: dict) -> None:
    """Movement pairs of one junction whose paths come within CONFLICT_DISTANCE of each other."""
    by_junction: dict[str, list[LaneIndex]] = {}
    for index, meta in info.items():
        if meta.junction is not None:
            by_junction.setdefault(meta.junction, []).append(index)
    for group in by_junction.values():
        samples = {i: lanes[i].positions(np.arange(0.0, lanes[i].length, 0.5)) for i in group}
        for x, ix in enumerate(group):
            for iy in group[x + 1:]:
                px, py = samples[ix], samples[iy]
                if np.linalg.norm(px[0] - py[0]) < 0.5 or iy in successors[ix] or ix in successors[iy]:
                    continue  # they diverge from one lane (or follow each other): car following handles it
                d = np.linalg.norm(px[:, None] - py[None], axis=-1)  # (Nx, Ny)
                close = d < CONFLICT_DISTANCE
                if not close.any():
                    continue
                sx = np.nonzero(close.any(axis=1))[0] * 0.5
                sy = np.nonzero(close.any(axis=0))[0] * 0.5
                info[ix].conflicts[iy] = (sx[0], sx[-1], sy[0], sy[-1])
                info[iy].conflicts[ix] = (sy[0], sy[-1], sx[0], sx[-1])


def _crossings(lanes: dict, info: dict, walkways: list[Walkway]) -> None:
    """Which crosswalks each junction movement drives across (cars wait for people on them)."""
    for k, wk in enumerate(walkways):
        if wk.kind != "crosswalk":
            continue
        a, b = wk.points[0], wk.points[-1]
        walk = a + np.linspace(0, 1, max(2, int(wk.length))) [:, None] * (b - a)
        for index, meta in info.items():
            if meta.junction == wk.junction and meta.kind == "movement":
                pts = lanes[index].positions(np.arange(0.0, lanes[index].length, 1.0))
                if (np.linalg.norm(pts[:, None] - walk[None], axis=-1) < 1.5).any():
                    meta.crosswalks.append(k)


def _controls(name: str, j, centre: np.ndarray, arms: dict[str, Arm], r_j: float, lanes: dict, w: float) -> None:
    """Stop lines, signal groups (opposite arms share a phase) and stop signs (minor arms)."""
    if j.type not in ("signalised", "priority"):
        return
    names = sorted(arms, key=lambda n: arms[n].angle)
    if j.type == "signalised":
        if len(names) == 4:
            groups = {names[0]: 0, names[2]: 0, names[1]: 1, names[3]: 1}
        else:
            through = _major_arms(j, arms)
            groups = {n: (0 if n in through else 1) for n in names}
    major = _major_arms(j, arms)
    for n, arm in arms.items():
        if not arm.lanes_in:
            continue
        ends = [lanes[(f"{n}>{name}", f"{name}<{n}", i)] for i in range(arm.lanes_in)]
        half = w / 2
        p_right = ends[0].position(ends[0].length, -half)
        p_left = ends[-1].position(ends[-1].length, half)
        arm.stop_line = (p_right, p_left)
        if j.type == "signalised":
            arm.signal_group = groups[n]
        else:
            arm.stop_sign = n not in major


def _walkways(town: Town, pos: dict, arms: dict, radius: dict, centres: dict) -> list[Walkway]:
    """Sidewalks along roads, corners around junctions and crosswalks across arms."""
    sw = town.sidewalk_width
    walk: list[Walkway] = []
    node_pos: dict[tuple[str, str, str], np.ndarray] = {}
    for name, j in town.junctions.items():
        r = max(radius[name] - CROSSWALK_WIDTH / 2, 0.0)
        for nb, arm in arms[name].items():
            left = np.array([-arm.u[1], arm.u[0]])
            node_pos[(name, nb, "+")] = pos[name] + r * arm.u + left * (arm.extent_left + SHOULDER + sw / 2)
            node_pos[(name, nb, "-")] = pos[name] + r * arm.u - left * (arm.extent_right + SHOULDER + sw / 2)
    roads_with_walks = {(r.start, r.end) for r in town.roads if r.sidewalks}
    for name, j in town.junctions.items():
        order = sorted(arms[name], key=lambda n: arms[name][n].angle)
        walkable = {n for n in order if (name, n) in roads_with_walks or (n, name) in roads_with_walks}
        for k, nb in enumerate(order):
            if nb not in walkable:
                continue
            nxt = order[(k + 1) % len(order)]
            if nxt != nb and nxt in walkable:  # only round a corner: never across an arm without sidewalks
                a, b = (name, nb, "+"), (name, nxt, "-")
                walk.append(Walkway(a, b, np.stack([node_pos[a], node_pos[b]]), "corner", name))
            if j.type in ("signalised", "priority", "roundabout") and j.crosswalks:
                a, b = (name, nb, "+"), (name, nb, "-")
                walk.append(Walkway(a, b, np.stack([node_pos[a], node_pos[b]]), "crosswalk", name, nb))
    for road in town.roads:
        if not road.sidewalks:
            continue
        pts = centres[road.name]
        length = PolylineLane(pts, 1.0, 1.0).length
        r0 = max(radius[road.start] - CROSSWALK_WIDTH / 2, 0.0)
        r1 = max(radius[road.end] - CROSSWALK_WIDTH / 2, 0.0)
        trimmed = _trim(pts, r0, length - r1)
        left, right = _extents(road, True)
        w = town.lane_width
        for side, lateral, a, b in (
            ("-", -(right * w + SHOULDER + sw / 2), (road.start, road.end, "-"), (road.end, road.start, "+")),
            ("+", left * w + SHOULDER + sw / 2, (road.start, road.end, "+"), (road.end, road.start, "-")),
        ):
            walk.append(Walkway(a, b, offset_polyline(trimmed, lateral), "sidewalk", road=road.name))
    for wk in walk:
        wk.length = float(np.sum(np.linalg.norm(np.diff(wk.points, axis=0), axis=1)))
    return [wk for wk in walk if wk.length > 0.5]


def _obstacles(town: Town, lanes: dict, centres: dict, radius: dict) -> list[tuple[str, np.ndarray, float]]:
    """Parked cars and barriers: on the kerb strip (lane -1) or in a driving lane."""
    placed = []
    for road in town.roads:
        for ob in road.obstacles:
            fwd = ob.side == "forward"
            a, b = (road.start, road.end) if fwd else (road.end, road.start)
            n = road.forward if fwd else road.backward
            if n == 0:
                raise ValueError(f"{town.name} road {road.name}: obstacle on the {ob.side} side, which has no lanes")
            lane = lanes[(f"{a}>{b}", f"{b}<{a}", max(ob.lane, 0))]
            lateral = -(lane.width / 2 + SHOULDER / 2) if ob.lane < 0 else 0.0
            s = float(np.clip(ob.s, 0, lane.length))
            placed.append((ob.kind, lane.position(s, lateral), lane.heading_at(s)))
    return placed
