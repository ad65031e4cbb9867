"""The world: a town's road map, its lights, traffic and pedestrians around one ego car.

As CARLA's traffic manager does, only traffic within `radius` of the ego is simulated: cars and
pedestrians beyond it are removed and new ones appear near its edge, so the cost per step stays
flat however large the town is. Every random draw comes from one seeded generator.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np
from highway_env import utils

from benchmark.metrics import MAP_ACTOR
from benchmark.sim import lane_change
from benchmark.sim.criteria import RunRedLight, RunStopSign
from benchmark.sim.driver import Driver
from benchmark.sim.pedestrians import RADIUS as PED_RADIUS
from benchmark.sim.pedestrians import Crowd
from benchmark.sim.road_map import LaneIndex, RoadMap
from benchmark.sim.routes import RoutePlan
from benchmark.sim.signals import Signals
from benchmark.sim.vehicle import Car
from benchmark.sim.weather import WEATHERS, Weather

OBSTACLE_SIZE = {"parked_car": (4.6, 1.9), "barrier": (1.2, 2.2)}
NPC_COLOURS = ((200, 40, 40), (230, 230, 230), (40, 40, 40), (30, 110, 60), (220, 180, 30), (120, 60, 150),
               (90, 140, 210), (160, 160, 160))


@dataclass
class WorldConfig:
    """Simulation settings; profiles override them."""

    sim_hz: int = 10  # physics and background drivers
    policy_hz: int = 5  # the agent, as MILE's sequence model
    radius: float = 70.0  # traffic is simulated within this distance of the ego (m)
    traffic_scale: float = 1.0  # times the town's densities
    jaywalk_probability: float = 0.3  # per pedestrian and minute on a sidewalk
    spawn_gap: float = 12.0  # no new car closer than this to another (m)


@dataclass
class StaticObstacle:
    id: int
    kind: str
    position: np.ndarray
    heading: float
    length: float
    width: float

    def corners(self) -> np.ndarray:
        c, s = np.cos(self.heading), np.sin(self.heading)
        half = np.array([[1, 1], [1, -1], [-1, -1], [-1, 1]]) * [self.length / 2, self.width / 2]
        return self.position + half @ np.array([[c, s], [-s, c]])


@dataclass
class Snapshot:
    """Arrays of every vehicle and static obstacle, built once per physics step for the drivers."""

    position: np.ndarray  # (N, 2) vehicles and obstacles
    velocity: np.ndarray  # (N, 2)
    circles: np.ndarray  # (N, 3, 2) footprint as three circles along the body
    index_of: dict[int, int]
    ped_pos: np.ndarray  # (P, 2)
    ped_vel: np.ndarray  # (P, 2)


class Passage(NamedTuple):
    """A car's planned use of a lane: drivers look these up to yield and to change lanes."""

    car: Car
    distance: float  # from the car's centre to the lane's start (negative: on the lane)
    speed: float
    entry: LaneIndex  # the first lane of the car's path inside this lane's junction


@dataclass
class Event:
    """Something the ego did that the metrics judge."""

    type: str  # collision_vehicle, collision_pedestrian, collision_static, red_light, stop_sign
    time: float
    position: tuple[float, float]
    actor: int | None = None
    bearing: float | None = None  # collisions: the other actor's direction from the ego, deg, 0 ahead, +-180 behind


@dataclass
class World:
    road_map: RoadMap
    plan: RoutePlan
    config: WorldConfig
    seed: int
    weather: Weather = field(default_factory=lambda: WEATHERS["ClearNoon"])  # drawn by the sensors
    driver: Driver = field(default_factory=Driver)

    def __post_init__(self) -> None:
        self.rng = np.random.default_rng(self.seed)
        self.signals = Signals(self.road_map, self.rng)
        self.crowd = Crowd(self.road_map, self.rng, self.config.jaywalk_probability)
        self.time = 0.0
        self.ticks = 0  # physics steps; time is derived from it so it does not drift
        self.ego = Car(self.road_map, self.plan.lanes, self.plan.start_s, 0.0, 0, (0, 0, 0))
        self.cars: list[Car] = []
        self.next_id = 1
        self.obstacles = [StaticObstacle(-1 - i, kind, pos, h, *OBSTACLE_SIZE[kind])
                          for i, (kind, pos, h) in enumerate(self.road_map.obstacles)]
        town = self.road_map.town
        scale = self.config.traffic_scale
        self.vehicle_density = scale * float(self.rng.uniform(*town.traffic.vehicles_per_km))
        self.pedestrian_density = scale * float(self.rng.uniform(*town.traffic.pedestrians_per_km))
        self._spawn_points()
        self.npc_collisions = 0
        self.events: list[Event] = []
        self.red_lights, self.stop_signs = RunRedLight(self.road_map), RunStopSign(self.road_map)  # carla_gym's criteria, per physics step
        self._build_snapshot()  # also the lane registry and the occupied crosswalks
        self.populate(initial=True)
        self._build_snapshot()

    # ---------------------------------------------------------------- spawning
    def _spawn_points(self) -> None:
        """Candidate spawn points every 5 m on road lanes and on sidewalks."""
        lanes, ss, pts = [], [], []
        for index, lane in self.road_map.lanes.items():
            if self.road_map.info[index].kind != "road":
                continue
            s = np.arange(2.5, lane.length - 2.5, 5.0)
            lanes += [index] * len(s)
            ss.append(s)
            pts.append(lane.positions(s))
        self.lane_spawn = (lanes, np.concatenate(ss), np.concatenate(pts))
        walk_i, walk_s, walk_p = [], [], []
        for i, w in enumerate(self.road_map.walkways):
            if w.kind != "sidewalk":
                continue
            s = np.arange(1.0, w.length - 1.0, 5.0)
            walk_i += [i] * len(s)
            walk_s.append(s)
            walk_p.append(self.crowd.lanes[i].positions(s))
        self.walk_spawn = (walk_i, np.concatenate(walk_s) if walk_s else np.zeros(0),
                           np.concatenate(walk_p) if walk_p else np.zeros((0, 2)))

    def populate(self, initial: bool = False) -> None:
        """Remove traffic beyond the radius and top it up to the density near its edge."""
        R = self.config.radius
        ego = self.ego.position
        far = R + 15.0
        self.cars = [c for c in self.cars if np.linalg.norm(c.position - ego) < far and c.remaining() > c.LENGTH]
        self.crowd.people = [p for p in self.crowd.people if np.linalg.norm(p.position - ego) < far]
        lo = 12.0 if initial else 0.7 * R
        lanes, ss, pts = self.lane_spawn
        d = np.linalg.norm(pts - ego, axis=1)
        inside = d < R
        target = int(round(self.vehicle_density * inside.sum() * 5.0 / 1000.0))
        ok = np.nonzero(inside & (d >= lo))[0]
        self.rng.shuffle(ok)
        taken = [c.position for c in self.cars] + [self.ego.position]
        # People crossing the road: a car must not appear right in front of them.
        crossing = [p.position for p in self.crowd.people if p.jaywalking or p.walkway in self.crossing]
        for k in ok:
            if len(self.cars) >= target:
                break
            if min(np.linalg.norm(np.asarray(taken) - pts[k], axis=1)) < self.config.spawn_gap:
                continue
            if crossing and min(np.linalg.norm(np.asarray(crossing) - pts[k], axis=1)) < 25.0:
                continue
            path = self.extend_path([lanes[k]])
            lane = self.road_map.lanes[lanes[k]]
            car = Car(self.road_map, path, float(ss[k]), 0.5 * lane.speed_limit, self.next_id,
                      NPC_COLOURS[self.next_id % len(NPC_COLOURS)])
            self.next_id += 1
            self.cars.append(car)
            taken.append(car.position)
        w_i, w_s, w_p = self.walk_spawn
        if len(w_p):
            d = np.linalg.norm(w_p - ego, axis=1)
            inside = d < R
            target = int(round(self.pedestrian_density * inside.sum() * 5.0 / 1000.0))
            ok = np.nonzero(inside & (d >= lo))[0]
            self.rng.shuffle(ok)
            for k in ok[: max(target - len(self.crowd.people), 0)]:
                self.crowd.spawn(w_i[k], float(w_s[k]))

    def extend_path(self, path: list[LaneIndex], length: float = 150.0) -> list[LaneIndex]:
        """Append random successors until `path` is `length` metres long (background cars wander)."""
        total = sum(self.road_map.lanes[i].length for i in path)
        while total < length:
            succ = self.road_map.successors[path[-1]]
            if not succ:
                break
            nxt = succ[int(self.rng.integers(len(succ)))]
            path.append(nxt)
            total += self.road_map.lanes[nxt].length
        return path

    # ---------------------------------------------------------------- stepping
    def _build_snapshot(self) -> None:
        movers = [self.ego] + self.cars
        n, m = len(movers), len(self.obstacles)
        pos = np.empty((n + m, 2))
        vel = np.zeros((n + m, 2))
        heading = np.empty(n + m)
        half = np.empty(n + m)
        for i, c in enumerate(movers):
            pos[i], heading[i], half[i] = c.position, c.heading, c.LENGTH / 2 - 1.0
            vel[i] = c.speed * np.array([np.cos(c.heading), np.sin(c.heading)])
        for j, o in enumerate(self.obstacles):
            pos[n + j], heading[n + j], half[n + j] = o.position, o.heading, max(o.length / 2 - 1.0, 0.0)
        axis = np.stack([np.cos(heading), np.sin(heading)], axis=1) * half[:, None]
        circles = np.stack([pos + axis, pos, pos - axis], axis=1)
        index_of = {c.id: i for i, c in enumerate(movers)}
        ped_pos, ped_vel = self.crowd.positions()
        walkways = self.road_map.walkways
        self.crossing = {p.walkway for p in self.crowd.people
                         if not p.waiting and not p.jaywalking and walkways[p.walkway].kind == "crosswalk"}
        self.snapshot = Snapshot(pos, vel, circles, index_of, ped_pos, ped_vel)
        self.registry = {}
        info = self.road_map.info
        for c in movers:
            d = -c.s
            entry = c.path[c.k]  # the lane by which the car enters (or entered) the junction ahead
            for k in range(c.k, len(c.path)):
                if k > c.k and c.is_lane_change(k):
                    continue
                index = c.path[k]
                if info[index].kind == "road" or info[entry].junction != info[index].junction:
                    entry = index
                self.registry.setdefault(index, []).append(Passage(c, d, c.speed, entry))
                d += self.road_map.lanes[index].length
                if d > 60.0:
                    break

    def step(self, ego_acceleration: float, ego_steering: float) -> list[Event]:
        """Advance one policy step (sim_hz / policy_hz physics steps); returns the ego's events."""
        self.events = []
        dt = 1.0 / self.config.sim_hz
        for _ in range(self.config.sim_hz // self.config.policy_hz):
            self.signals.time = self.time
            for car in self.cars:
                if (self.ticks + car.id) % self.config.sim_hz == 0:
                    lane_change.maybe_change(self.driver, self, car)
                acceleration, wheel = self.driver.control(car, self)
                car.apply(car.command_for(acceleration), wheel)
            self.ego.apply(ego_acceleration, ego_steering)
            for car in [self.ego] + self.cars:
                car.step(dt)
            self.crowd.step(dt, self)
            self.ticks += 1
            self.time = self.ticks / self.config.sim_hz
            self._ego_rules()
            self._collisions()
            for car in self.cars:
                if car.remaining() < 80.0:
                    del car.path[: max(car.k - 1, 0)]  # forget the lanes behind, keep the last one
                    car.k = min(car.k, 1)
                    self.extend_path(car.path, length=car.remaining() + car.s + 150.0)
            self._build_snapshot()
        self.populate()
        self._build_snapshot()
        return self.events

    def _ego_rules(self) -> None:
        """Red lights and stop signs run: carla_gym's criteria tick with CARLA's 10 Hz world, as
        here, since a tail segment 1.5 m long must not step over a stop line."""
        position = (float(self.ego.position[0]), float(self.ego.position[1]))
        if self.red_lights.tick(self) is not None:
            self.events.append(Event("red_light", self.time, position, None))
        if self.stop_signs.tick(self) is not None:
            self.events.append(Event("stop_sign", self.time, position, None))

    def _bearing(self, point: np.ndarray) -> float:
        rel = np.asarray(point) - self.ego.position
        return float(np.degrees(utils.wrap_to_pi(np.arctan2(rel[1], rel[0]) - self.ego.heading)))

    def _collisions(self) -> None:
        movers = [self.ego] + self.cars
        pos = np.array([c.position for c in movers])
        d = np.linalg.norm(pos[:, None] - pos[None], axis=-1)
        corners = {}

        def poly(x):
            if x.id not in corners:
                c = x.corners()
                corners[x.id] = np.vstack([c, c[:1]])
            return corners[x.id]

        zero = np.zeros(2)
        removed: set[int] = set()
        for i, j in zip(*np.nonzero(np.triu(d < 5.6, 1))):
            a, b = movers[i], movers[j]
            if utils.are_polygons_intersecting(poly(a), poly(b), zero, zero)[0]:
                if a is self.ego:
                    self.events.append(Event("collision_vehicle", self.time, tuple(a.position), b.id,
                                             self._bearing(b.position)))
                elif b.id not in removed:
                    self.npc_collisions += 1
                    removed.add(b.id)  # one of the two leaves, so a jam does not freeze the town
        for o in self.obstacles:
            if np.linalg.norm(o.position - self.ego.position) < 5.0:
                oc = o.corners()
                if utils.are_polygons_intersecting(poly(self.ego), np.vstack([oc, oc[:1]]), zero, zero)[0]:
                    self.events.append(Event("collision_static", self.time, tuple(self.ego.position), MAP_ACTOR,
                                             self._bearing(o.position)))  # the town's own geometry
        hit_people: set[int] = set()
        for p in self.crowd.people:
            pp = p.position
            for car in movers:
                rel = pp - car.position
                if abs(rel[0]) > 3.5 or abs(rel[1]) > 3.5:
                    continue
                c, s = np.cos(car.heading), np.sin(car.heading)
                x, y = rel @ np.array([c, s]), rel @ np.array([-s, c])
                if abs(x) < car.LENGTH / 2 + PED_RADIUS and abs(y) < car.WIDTH / 2 + PED_RADIUS:
                    if car is self.ego:
                        self.events.append(Event("collision_pedestrian", self.time, tuple(car.position), 10**6 + p.id,
                                                 self._bearing(pp)))
                    else:
                        self.npc_collisions += 1
                    hit_people.add(p.id)
                    break
        if removed:
            self.cars = [c for c in self.cars if c.id not in removed]
        if hit_people:
            self.crowd.remove(hit_people)
