"""Sets an instance's stage in the world: the env on the ego's route, the lights' phases, the ego's
pose and speed, other cars (scripted or driving as traffic) and pedestrians held at the kerb until
their trigger; then steps it and records the `Trace` its rule reads.

Scripted behaviour goes through the world's own hooks: its `driver` (a `ScenarioDriver` that
drives the scripted cars by their scripts and every other car as the background drivers do) and
its `crowd` (a `ScenarioCrowd` whose held pedestrians start at their trigger, then walk as any
pedestrian does). Physics, criteria, collisions and scores are the world's and the env's.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from benchmark.profiles import Profile
from benchmark.sensors.suite import SensorConfig, make_urban_env
from benchmark.sim.criteria import LaneCriterion
from benchmark.sim.driver import Driver
from benchmark.sim.pedestrians import Crowd, Pedestrian
from benchmark.sim.road_map import LaneIndex, RoadMap
from benchmark.sim.routes import plan_route
from benchmark.sim.signals import SignalPlan
from benchmark.sim.town import Route
from benchmark.sim.vehicle import Car
from benchmark.sim.world import NPC_COLOURS, World
from benchmark.skills.rules import Tick, Trace
from benchmark.skills.scenario import HALF_CAR, CarSpec, PedestrianSpec, Scenario, Trigger, first_lane, road_name, timings

HOLD_GAIN = 1.0  # 1/s: a scripted car holds its speed (or reaches its target) by this gain


def ready(trigger: Trigger, world: World, position: np.ndarray) -> bool:
    if trigger.time is not None:
        return world.time >= trigger.time - 1e-9
    return float(np.linalg.norm(world.ego.position - position)) <= trigger.ego_within


class Script:
    """A car's script: its steps fire in order, each once its trigger holds; the last fired one acts."""

    def __init__(self, spec: CarSpec, fired: list) -> None:
        self.spec, self.fired, self.active = spec, fired, -1

    def acceleration(self, car: Car, world: World) -> float:
        steps = self.spec.script
        while self.active + 1 < len(steps) and ready(steps[self.active + 1].at, world, car.position):
            self.active += 1
            step = steps[self.active]
            self.fired.append((self.spec.name, "brake" if step.brake is not None else "accelerate", world.time))
        hold = HOLD_GAIN * (self.spec.speed - car.speed)
        if self.active < 0:
            return hold
        step = steps[self.active]
        if step.brake is not None:
            return -step.brake if car.speed > (step.speed or 0.0) else 0.0
        target = self.spec.speed if step.speed is None else step.speed
        return min(step.accelerate, HOLD_GAIN * (target - car.speed))


class ScenarioDriver(Driver):
    """The background drivers' rules for every car but the scripted ones, which follow their script
    (and their path, by the same pure pursuit)."""

    def __init__(self, driver: Driver, scripts: dict[int, Script]) -> None:
        super().__init__(driver.p)
        self.scripts = scripts

    def control(self, car: Car, world: World) -> tuple[float, float]:
        script = self.scripts.get(car.id)
        if script is None:
            return super().control(car, world)
        pts, dist, _ = self.path_samples(car)
        return script.acceleration(car, world), self.steering(car, pts, dist)


class ScenarioCrowd(Crowd):
    """The world's crowd, whose held pedestrians wait at the kerb until their trigger."""

    @classmethod
    def adopt(cls, crowd: Crowd, fired: list) -> ScenarioCrowd:
        new = cls.__new__(cls)
        new.__dict__.update(crowd.__dict__)
        new.held, new.fired = {}, fired
        return new

    def may_start(self, p: Pedestrian, world) -> bool:
        if p.id not in self.held:
            return super().may_start(p, world)
        name, trigger = self.held[p.id]
        if not ready(trigger, world, p.position):
            return False
        del self.held[p.id]
        self.fired.append((name, "cross", world.time))
        return True


def effective(lanes: list[LaneIndex]) -> list[LaneIndex]:
    """A plan's lanes without those it changes out of: the lanes a car ends up driving."""
    return [lane for k, lane in enumerate(lanes) if not (k + 1 < len(lanes) and lanes[k + 1][:2] == lane[:2])]


def along(road_map: RoadMap, lanes: list[LaneIndex], x: float) -> tuple[list[LaneIndex], float]:
    """(the path from the lane holding arc length x of `lanes`, x on that lane)."""
    path = effective(lanes)
    for k, index in enumerate(path):
        length = road_map.lanes[index].length
        if x <= length or k == len(path) - 1:
            return path[k:], x
        x -= length
    raise AssertionError("a plan has lanes")


class Stage:
    """One instance driving: `obs` for the agent, `step(action)` until `done`, then `trace`."""

    def __init__(self, scenario: Scenario, profile: Profile, sensors: SensorConfig | None) -> None:
        self.scenario = scenario
        world_cfg = replace(profile.world, traffic_scale=scenario.traffic, jaywalk_probability=0.0)
        self.env = make_urban_env(sensors=sensors, world=world_cfg, town=scenario.town, weather=scenario.weather,
                                  route=0, seed=scenario.seed)
        base = self.base = self.env.unwrapped
        road_map, ego = base.road_map, scenario.ego
        lane = first_lane(road_map, ego.route)
        start = lane.length - ego.to_line - HALF_CAR
        base.plan = plan_route(road_map, Route(scenario.name, ego.route, start, ego.end))
        base.reset(seed=scenario.seed)
        world = self.world = base.world
        self.fired: list = []
        self.marks: dict[str, float] = {}
        self.line_s = base.plan.reference.project(lane.position(lane.length, 0.0), 0.0, lane.length)[0]
        for light in scenario.lights:
            self._light(light)
        car = world.ego
        car.position = lane.position(start, ego.lateral)
        car.heading = lane.heading_at(start) + np.radians(ego.heading)
        car.speed = ego.speed
        car.on_state_update()
        scripts, placed = {}, {car.id: car.position}
        for spec in scenario.cars:
            other = self._car(spec)
            placed[other.id] = other.position
            if spec.script:
                scripts[other.id] = Script(spec, self.fired)
                other.last_lane_change = np.inf  # a scripted car keeps its lane
        world.driver = ScenarioDriver(world.driver, scripts)
        gap = world.config.spawn_gap  # background traffic keeps clear of the placed cars, as it spawns
        world.cars = [c for c in world.cars if c.id in placed or
                      min(np.linalg.norm(c.position - p) for p in placed.values()) >= gap]
        world.crowd = ScenarioCrowd.adopt(world.crowd, self.fired)
        for spec in scenario.pedestrians:
            self._pedestrian(spec)
        base.lanes = LaneCriterion(road_map, car.position)  # the lane criterion starts where the ego stands
        world._build_snapshot()  # the world's refresh of what its drivers see, after the stage changed
        self.obs = self.env.observation(base.observe()) if self.env is not base else base.observe()
        self.ticks = [self._tick()]
        self.termination, self.done, self.info = "duration", False, {}

    # ---------------------------------------------------------------- setting the stage
    def _light(self, light) -> None:
        """Replace the junction's plan so that the light's group is in its state with `remaining` s left."""
        road_map, signals = self.base.road_map, self.world.signals
        green, yellow, all_red, groups = timings(light, road_map)
        plan = SignalPlan(green, yellow, all_red, groups, 0.0)
        group = road_map.arms[light.junction][light.arm].signal_group
        into = {"green": green, "yellow": green + yellow, "red": plan.cycle}[light.state] - light.remaining
        offset = (group * (green + yellow + all_red) + into) % plan.cycle
        signals.plans[light.junction] = replace(plan, offset=offset)
        assert signals.plans[light.junction].state(group, 0.0) == light.state

    def _car(self, spec: CarSpec) -> Car:
        world, road_map = self.world, self.base.road_map
        if spec.gap is not None:
            ego = world.ego
            lanes, x = ego.path[ego.k:], ego.s + 2 * HALF_CAR + spec.gap
        else:
            lane = first_lane(road_map, spec.route)
            lanes = plan_route(road_map, Route(spec.name, spec.route, 0.0, spec.end)).lanes
            x = lane.length - spec.to_line - HALF_CAR
        path, s = along(road_map, list(lanes), x)
        car = Car(road_map, world.extend_path(path), s, spec.speed, world.next_id,
                  NPC_COLOURS[world.next_id % len(NPC_COLOURS)])
        world.next_id += 1
        world.cars.append(car)
        return car

    def _pedestrian(self, spec: PedestrianSpec) -> None:
        world, road_map, crowd = self.world, self.base.road_map, self.world.crowd
        reference = self.base.plan.reference
        if spec.ahead is not None:
            ego = world.ego
            lane = road_map.lanes[ego.path[ego.k]]
            s = ego.s + HALF_CAR + spec.ahead
            point, heading = lane.position(s, 0.0), lane.heading_at(s)
            left = np.array([-np.sin(heading), np.cos(heading)])
            road = road_name(road_map, self.scenario.ego.route)
            for i in crowd.sidewalks_by_road[road]:
                along_walk, _ = crowd.lanes[i].local_coordinates(point)
                side = "left" if (crowd.lanes[i].position(along_walk, 0.0) - point) @ left > 0 else "right"
                if side == spec.side:
                    p = crowd.spawn(i, float(np.clip(along_walk, 0.0, crowd.lanes[i].length)))
                    crowd.start_jaywalk(p, world)  # across to the other sidewalk, from where it stands
                    break
            self.marks[spec.name] = reference.project(point, 0.0, reference.length)[0]
        else:
            junction, arm = spec.crosswalk
            i = next(k for k, w in enumerate(road_map.walkways)
                     if w.kind == "crosswalk" and (w.junction, w.arm) == (junction, arm))
            walk = road_map.walkways[i]
            forward = spec.side == "left"  # a crosswalk runs from the arm's left kerb ("+") to its right
            p = Pedestrian(crowd.next_id, crowd.lanes[i] if forward else crowd.reversed[i], i, 0.0, spec.speed,
                           walk.b if forward else walk.a, waiting=True)
            crowd.next_id += 1
            crowd.people.append(p)
            self.marks[spec.name] = reference.project(walk.points.mean(axis=0), 0.0, reference.length)[0]
        p.speed = spec.speed
        crowd.held[p.id] = (spec.name, spec.at)

    # ---------------------------------------------------------------- driving
    def _tick(self, events: tuple[str, ...] = (), info: dict | None = None) -> Tick:
        base, world = self.base, self.world
        route = self.scenario.ego.route
        info = info or {}
        plan = world.signals.plans.get(route[1])  # the light now, not at the last physics step's start
        group = base.road_map.arms[route[1]][route[0]].signal_group
        light = None if plan is None or group is None else plan.state(group, world.time)
        return Tick(round(world.time, 3), float(world.ego.speed), float(base.progress),
                    float(self.line_s - base.progress - HALF_CAR), light,
                    base.road_map.info[world.ego.path[world.ego.k]].kind != "road", events,
                    bool(info.get("outside_lane", False)), bool(info.get("wrong_lane", False)))

    def step(self, action: np.ndarray) -> None:
        self.obs, _, terminated, truncated, self.info = self.env.step(action)
        events = tuple(e["type"] for e in self.info["events"])
        self.ticks.append(self._tick(events, self.info))
        if terminated or truncated:
            self.termination, self.done = self.info["route"]["termination"], True
        elif self.world.time >= self.scenario.duration - 1e-9:
            self.done = True

    def trace(self) -> Trace:
        return Trace(self.ticks, list(self.fired), dict(self.marks), self.termination)
