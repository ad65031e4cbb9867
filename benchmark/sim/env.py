"""The gymnasium env `mile-bench/UrbanDriving-v0`: one route of one town in one weather.

Action Box(-1, 1, (2,)) = [acceleration (negative brakes), steering (+ right)], at 5 Hz.
`info` carries the tick's metric events and, at the end, the route's scores
(benchmark.metrics): the env is the single place where a drive is judged.
"""

from __future__ import annotations

from functools import lru_cache
from itertools import groupby

import gymnasium as gym
import numpy as np

from benchmark import metrics
from benchmark.sim import hazards, town_contract
from benchmark.sim.criteria import LaneCriterion
from benchmark.sim.expert import from_action
from benchmark.sim.road_map import RoadMap
from benchmark.sim.routes import RoutePlan, plan_route, random_route
from benchmark.sim.signals import RED, YELLOW
from benchmark.sim.town import TownError, unknown
from benchmark.sim.weather import get_weather
from benchmark.sim.world import World, WorldConfig

N_ROUTE_POINTS = 10
N_NEIGHBOURS = 8


@lru_cache(maxsize=8)
def road_map_of(town: str) -> RoadMap:
    """Towns are immutable: build each geometry once per process. A town is checked whole against
    its contract when it is loaded, before anything drives (benchmark/sim/town_contract.py): a
    TownError on one line naming the file and the key."""
    return town_contract.load(town)


class UrbanDrivingEnv(gym.Env):
    metadata = {"render_modes": []}

    def __init__(self, town: str = "Town05", weather: str = "ClearNoon", route: int | str = 0,
                 seed: int | None = None, world: WorldConfig | dict | None = None,
                 max_route_length: float | None = None, route_length: float = 1000.0) -> None:
        """`route` is a route of the town (index or name), or "random": a new random drive of
        `route_length` metres at every reset, drawn from the reset's seed (data collection)."""
        self.road_map = road_map_of(town)
        self.weather = get_weather(weather)
        names = [r.name for r in self.road_map.town.routes]
        if isinstance(route, str) and route not in names + ["random"]:
            raise TownError(unknown("route", route, names + ["random"]))
        if isinstance(route, int) and not 0 <= route < len(names):
            raise TownError(f"unknown route {route}; {town} has routes 0-{len(names) - 1}")
        self.route, self.route_length, self.max_route_length = route, route_length, max_route_length
        self.plan: RoutePlan | None = None if route == "random" else \
            plan_route(self.road_map, self.road_map.town.route(route), max_route_length)
        self.config = world if isinstance(world, WorldConfig) else WorldConfig(**(world or {}))
        self.seed_value = seed
        self.action_space = gym.spaces.Box(-1.0, 1.0, (2,), np.float32)
        self.observation_space = gym.spaces.Dict({
            "speed": gym.spaces.Box(0.0, 50.0, (1,), np.float32),
            "route": gym.spaces.Box(-np.inf, np.inf, (N_ROUTE_POINTS, 2), np.float32),
            "vehicles": gym.spaces.Box(-np.inf, np.inf, (N_NEIGHBOURS, 4), np.float32),
            "light": gym.spaces.Box(0.0, 1.0, (3,), np.float32),
        })
        self.world: World | None = None

    # ---------------------------------------------------------------- gym API
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        seed = self.seed_value if seed is None else seed
        if self.route == "random":
            drive = random_route(self.road_map, np.random.default_rng(seed), self.route_length, f"random-{seed}")
            self.plan = plan_route(self.road_map, drive, self.max_route_length)
        self.world = World(self.road_map, self.plan, self.config, 0 if seed is None else int(seed), self.weather)
        self.metrics = metrics.RouteMetrics(self.plan.length)
        self.collisions = metrics.CollisionFilter()
        self.termination = metrics.TerminationMonitor(self.plan.length)
        self.lanes = LaneCriterion(self.road_map, self.world.ego.position)
        self.progress = 0.0
        self.previous_steer = 0.0
        self.done_reason: str | None = None
        return self.observe(), {"plan": self.plan.name, "route_length": self.plan.length}

    def step(self, action):
        w = self.world
        before = w.ego.position.copy()
        acceleration, wheel = from_action(action)
        events = w.step(acceleration, wheel)
        ego = w.ego
        s, dist = self.plan.reference.project(ego.position, self.progress - 10.0, self.progress + 30.0)
        self.progress = max(self.progress, s)
        logged = [self._log(e) for e in self._counted(events)]
        outside, wrong = self.lanes.tick(ego.position, ego.heading)
        terms = self.reward_terms(float(np.asarray(action)[1]))
        travelled = float(np.linalg.norm(ego.position - before))
        self.metrics.tick(w.time, tuple(ego.position), travelled, self.progress, outside, terms["total"], wrong)
        end = self.plan.reference.position(self.plan.length, 0)
        reason = self.termination.update(w.time, ego.speed, self.progress, dist, float(np.linalg.norm(ego.position - end)))
        info = {"events": logged, "reward_terms": terms, "progress": self.progress, "outside_lane": outside,
                "wrong_lane": wrong, "npc_collisions": w.npc_collisions}
        if reason is not None:
            if reason in ("route_deviation", "agent_blocked"):
                inf = metrics.Infraction(reason, w.time, (float(ego.position[0]), float(ego.position[1])))
                self.metrics.add(inf)
            self.done_reason = reason
            info["route"] = self.result()
        return self.observe(), terms["total"], reason == "route_completed", reason not in (None, "route_completed"), info

    def _counted(self, events: list) -> list:
        """The step's events that count: every red light and stop sign; of the collisions, at most
        one a physics step, de-duplicated by metrics.CollisionFilter (contacts first, then the
        memory's pruning at the ego's position of that step, as carla_gym's sensor and tick)."""
        counted = [e for e in events if not e.type.startswith("collision")]
        contacts = [e for e in events if e.type.startswith("collision")]
        for _, tick in groupby(contacts, key=lambda e: e.time):  # the world logs them in time order
            tick = list(tick)
            for e in tick:
                self.collisions.register(e.actor, e.position, e)
            hit = self.collisions.tick(tick[0].position)
            counted += [hit] if hit is not None else []
        self.collisions.tick(tuple(self.world.ego.position))
        return sorted(counted, key=lambda e: e.time)

    def _log(self, e) -> dict:
        inf = metrics.Infraction(e.type, e.time, (float(e.position[0]), float(e.position[1])), e.actor,
                                 float(self.world.ego.speed), e.bearing)
        self.metrics.add(inf)
        return inf.to_dict()

    def result(self) -> dict:
        out = self.metrics.result(self.done_reason or "running")
        out.update(route=self.plan.name, route_length=self.plan.length, npc_collisions=self.world.npc_collisions,
                   sim_time=self.world.time)
        return out

    # ---------------------------------------------------------------- reward and observation
    def reward_terms(self, steer: float) -> dict[str, float]:
        """Roach's reward: desired speed from the hazards (benchmark.sim.hazards), offset and heading
        error to the lane."""
        w, ego = self.world, self.world.ego
        lane = self.road_map.lanes[ego.path[ego.k]]
        stops = [d for d in (hazards.light_distance(w), hazards.stop_distance(w)) if d is not None]
        desired = metrics.desired_speed(hazards.vehicle_distance(w), hazards.pedestrian_distance(w),
                                        min(stops) if stops else None)
        heading_error = ego.heading - lane.heading_at(min(max(ego.s, 0.0), lane.length))
        terms = metrics.step_reward(ego.speed, desired, ego.lateral, heading_error, steer, self.previous_steer)
        self.previous_steer = steer
        return terms

    def light_distance(self) -> float | None:
        """Distance from the ego's front to the next stop line with a red/yellow light or stop sign
        along its path: the privileged observation's (the reward's is hazards.light_distance)."""
        ego, rm = self.world.ego, self.road_map
        d = -ego.s - ego.LENGTH / 2
        for k in range(ego.k, len(ego.path)):
            d += rm.lanes[ego.path[k]].length
            if d > 40.0:
                return None
            meta = rm.info[ego.path[k]]
            nxt = ego.path[k + 1] if k + 1 < len(ego.path) else None
            if meta.kind != "road" or nxt is None or rm.info[nxt].kind != "movement" or ego.is_lane_change(k + 1):
                continue
            junction, arm = rm.info[nxt].junction, rm.info[nxt].arm_in
            if rm.arms[junction][arm].stop_sign and ego.stopped_at != junction:
                return max(d, 0.0)
            if self.world.signals.state(junction, arm) in (RED, YELLOW):
                return max(d, 0.0)
            return None
        return None

    def observe(self) -> dict[str, np.ndarray]:
        """Privileged state: speed, route ahead and nearest vehicles in the ego frame, next light."""
        w, ego = self.world, self.world.ego
        c, s = np.cos(ego.heading), np.sin(ego.heading)
        rot = np.array([[c, -s], [s, c]])
        ahead = self.progress + np.linspace(2.0, 2.0 * N_ROUTE_POINTS, N_ROUTE_POINTS)
        route = (self.plan.reference.positions(np.minimum(ahead, self.plan.length)) - ego.position) @ rot
        vehicles = np.zeros((N_NEIGHBOURS, 4), np.float32)
        if w.cars:
            pos = np.array([car.position for car in w.cars])
            order = np.argsort(np.linalg.norm(pos - ego.position, axis=1))[:N_NEIGHBOURS]
            for row, i in enumerate(order):
                car = w.cars[i]
                rel = (car.position - ego.position) @ rot
                vel = car.speed * np.array([np.cos(car.heading), np.sin(car.heading)]) @ rot
                vehicles[row] = [*rel, *vel]
        light = np.zeros(3, np.float32)
        dist = self.light_distance()
        if dist is not None:
            light[0] = 1.0
            light[1] = min(dist / 40.0, 1.0)
        light[2] = min(ego.speed / 10.0, 1.0)
        return {"speed": np.array([ego.speed], np.float32), "route": route.astype(np.float32),
                "vehicles": vehicles, "light": light}
