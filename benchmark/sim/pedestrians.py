"""Pedestrians: walk sidewalks, cross at crosswalks on their signal (or when no car is close at
unsignalised ones), and sometimes jaywalk across a road mid-block after a short look.

Each pedestrian walks along one walkway (a polyline between sidewalk nodes) and picks the next
walkway at random at its end, so cost is a few vector operations per pedestrian and step.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from benchmark.sim.lanes import PolylineLane
from benchmark.sim.road_map import RoadMap

RADIUS = 0.35
WALK_SPEED = (1.0, 1.6)


@dataclass
class Pedestrian:
    id: int
    path: PolylineLane  # current walkway (or jaywalk segment), walked from s=0
    walkway: int  # index into road_map.walkways, -1 while jaywalking
    s: float
    speed: float
    end_node: tuple[str, str, str] | None
    waiting: bool = False  # at a kerb, for the signal or a gap
    blocked: bool = False  # paused this step because a car stands in the way
    jaywalking: bool = False
    after: tuple[int, float, bool] | None = None  # where a jaywalk rejoins the sidewalk

    @property
    def position(self) -> np.ndarray:
        return self.path.position(min(self.s, self.path.length), 0)

    @property
    def velocity(self) -> np.ndarray:
        if self.waiting or self.blocked:
            return np.zeros(2)  # drivers then see where the person stands, not where they would walk
        h = self.path.heading_at(min(self.s, self.path.length))
        return self.speed * np.array([np.cos(h), np.sin(h)])


class Crowd:
    """All pedestrians near the ego and their walkway graph."""

    def __init__(self, road_map: RoadMap, rng: np.random.Generator, jaywalk_probability: float) -> None:
        self.map = road_map
        self.rng = rng
        self.jaywalk_probability = jaywalk_probability
        self.lanes = [PolylineLane(w.points, 1.0, 1.5) for w in road_map.walkways]
        self.reversed = [PolylineLane(w.points[::-1], 1.0, 1.5) for w in road_map.walkways]
        self.at_node: dict[tuple, list[int]] = {}
        for i, w in enumerate(road_map.walkways):
            self.at_node.setdefault(w.a, []).append(i)
            self.at_node.setdefault(w.b, []).append(i)
        self.sidewalks_by_road: dict[str, list[int]] = {}
        for i, w in enumerate(road_map.walkways):
            if w.kind == "sidewalk":
                self.sidewalks_by_road.setdefault(w.road, []).append(i)
        self.people: list[Pedestrian] = []
        self.next_id = 0

    def spawn(self, walkway: int, s: float) -> Pedestrian:
        w = self.map.walkways[walkway]
        forward = self.rng.random() < 0.5
        path = self.lanes[walkway] if forward else self.reversed[walkway]
        s = s if forward else path.length - s
        p = Pedestrian(self.next_id, path, walkway, s, float(self.rng.uniform(*WALK_SPEED)), w.b if forward else w.a)
        self.next_id += 1
        self.people.append(p)
        return p

    def positions(self) -> tuple[np.ndarray, np.ndarray]:
        if not self.people:
            return np.zeros((0, 2)), np.zeros((0, 2))
        return np.array([p.position for p in self.people]), np.array([p.velocity for p in self.people])

    def step(self, dt: float, world) -> None:
        circles = world.snapshot.circles.reshape(-1, 2)  # vehicle and obstacle footprints
        for p in self.people:
            if p.waiting and not self.may_start(p, world):
                continue
            p.waiting = False
            ahead = p.path.position(min(p.s + 0.8, p.path.length), 0)
            p.blocked = bool(len(circles) and np.min(np.abs(circles - ahead).max(axis=1)) < 1.6)
            if p.blocked:
                continue  # a car stands in the way: wait for it rather than walk into it
            p.s += p.speed * dt
            if p.s >= p.path.length:
                if p.jaywalking:
                    self.finish_jaywalk(p)
                else:
                    self.next_walkway(p, world)
            elif not p.jaywalking and self.map.walkways[p.walkway].kind == "sidewalk" and \
                    self.rng.random() < self.jaywalk_probability * dt / 60.0:
                self.start_jaywalk(p, world)

    def next_walkway(self, p: Pedestrian, world) -> None:
        options = [i for i in self.at_node.get(p.end_node, []) if i != p.walkway] or [p.walkway]
        i = options[int(self.rng.integers(len(options)))]
        w = self.map.walkways[i]
        forward = w.a == p.end_node
        p.walkway, p.s, p.jaywalking = i, 0.0, False
        p.path = self.lanes[i] if forward else self.reversed[i]
        p.end_node = w.b if forward else w.a
        if w.kind == "crosswalk":
            p.waiting = not self.may_start(p, world)

    def may_start(self, p: Pedestrian, world) -> bool:
        """A crosswalk: on a signalised arm, red for its traffic now and for the whole crossing;
        elsewhere (and when jaywalking) no car that would reach the crossing within a few seconds."""
        if p.jaywalking:
            return self.road_clear(p, world, horizon=4.0)
        w = self.map.walkways[p.walkway]
        if w.kind != "crosswalk":
            return True
        crossing = p.path.length / p.speed + 2.0
        if w.junction in world.signals.plans and world.road_map.arms[w.junction][w.arm].signal_group is not None:
            return world.signals.walk(w.junction, w.arm, crossing) and self.road_clear(p, world, 0.0, distance=3.0)
        return self.road_clear(p, world, horizon=3.0)

    def road_clear(self, p: Pedestrian, world, horizon: float, distance: float = 6.0) -> bool:
        """No vehicle closer to the crossing line than `distance` plus its speed times `horizon`."""
        a, b = p.path.points[0], p.path.points[-1]
        ab = b - a
        pos, vel = world.snapshot.position, world.snapshot.velocity
        if len(pos) == 0:
            return True
        t = np.clip(((pos - a) @ ab) / (ab @ ab), 0, 1)
        dist = np.linalg.norm(pos - (a + t[:, None] * ab), axis=1)
        speed = np.linalg.norm(vel, axis=1)
        return bool(np.all(dist > distance + speed * horizon))

    def start_jaywalk(self, p: Pedestrian, world) -> None:
        """Cross straight to the other sidewalk of the same road, from where the pedestrian stands."""
        w = self.map.walkways[p.walkway]
        others = [i for i in self.sidewalks_by_road.get(w.road, []) if i != p.walkway]
        if not others:
            return
        here = p.position
        other = self.lanes[others[0]]
        s_other, _ = other.local_coordinates(here)
        s_other = float(np.clip(s_other, 0.0, other.length))
        there = other.position(s_other, 0)
        p.path = PolylineLane(np.stack([here, there]), 1.0, 1.5)
        p.s, p.jaywalking, p.waiting = 0.0, True, True
        forward = self.rng.random() < 0.5
        ow = self.map.walkways[others[0]]
        p.walkway, p.end_node = others[0], (ow.b if forward else ow.a)
        # After crossing, continue along the other sidewalk from the point reached.
        p.after = (others[0], s_other, forward)

    def finish_jaywalk(self, p: Pedestrian) -> None:
        walkway, s_other, forward = p.after
        p.path = self.lanes[walkway] if forward else self.reversed[walkway]
        p.s = s_other if forward else p.path.length - s_other
        p.jaywalking = False

    def remove(self, ids: set[int]) -> None:
        self.people = [p for p in self.people if p.id not in ids]
