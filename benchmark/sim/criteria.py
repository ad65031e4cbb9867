"""The ego's infractions of the road's rules, as carla_gym's criteria find them.

Each class follows one file of carla_gym's `core/task_actor/common/criteria/` (zhejz/carla-roach,
vendored by wayveai/mile), with the world's own quantities standing in for CARLA's: an arm's stop
line for a light's stop-line waypoints, a lane's centreline for CARLA's waypoints, a movement
lane for a junction's. docs/metrics.md lists the stand-ins and where they differ.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from benchmark.sim.road_map import LaneIndex, RoadMap
from benchmark.sim.signals import RED

if TYPE_CHECKING:
    from benchmark.sim.vehicle import Car
    from benchmark.sim.world import World

LIGHT_DISTANCE = 30.0  # m from the light's stop line within which it is tested (RunRedLight distance_light)
TAIL_NEAR = 0.8  # the tail segment runs from -0.8 x half length...
TAIL_BEYOND = 1.0  # ...to -(half length + 1 m) behind the centre
STOP_PROXIMITY = 50.0  # m, a stop sign farther than this affects nothing (RunStopSign proximity_threshold)
STOP_SPEED = 0.1  # m/s, a stop
STOP_LOOKAHEAD = 20  # points of the lane ahead, 1 m apart, tested against a sign's trigger volume
OUT_OF_LANE = 1.3  # m beyond half the lane width (OutsideRouteLane allowed_out_distance)
WRONG_VEHICLE_ANGLE = 120.0  # deg: after a junction, the car against its new lane's direction
WRONG_WAYPOINT_ANGLE = 150.0  # deg: a jump of the nearest lane's direction toggles the wrong-lane flag


def tail_segment(car: Car) -> tuple[np.ndarray, np.ndarray]:
    """The car's tail segment (RunRedLight.tick: `tail_close_pt`, `tail_far_pt`)."""
    forward = np.array([np.cos(car.heading), np.sin(car.heading)])
    extent = car.LENGTH / 2
    return car.position - TAIL_NEAR * extent * forward, car.position - (extent + TAIL_BEYOND) * forward


def segments_touch(a: np.ndarray, b: np.ndarray, c: np.ndarray, d: np.ndarray) -> bool:
    """Closed segments ab and cd intersect (shapely's `intersection(...).is_empty` is False)."""
    def orient(p, q, r) -> float:
        return float((q[0] - p[0]) * (r[1] - p[1]) - (q[1] - p[1]) * (r[0] - p[0]))

    def on(p, q, r) -> bool:  # r, collinear with pq, lies on the segment
        return min(p[0], q[0]) - 1e-9 <= r[0] <= max(p[0], q[0]) + 1e-9 and \
            min(p[1], q[1]) - 1e-9 <= r[1] <= max(p[1], q[1]) + 1e-9

    o1, o2, o3, o4 = orient(a, b, c), orient(a, b, d), orient(c, d, a), orient(c, d, b)
    if o1 * o2 < 0 and o3 * o4 < 0:
        return True
    return any(o == 0 and on(p, q, r) for o, p, q, r in ((o1, a, b, c), (o2, a, b, d), (o3, c, d, a), (o4, c, d, b)))


class StopLines:
    """The stop lines of a town's lights or of its stop signs, with their midpoints in one array
    so that the few near the ego are found at once."""

    def __init__(self, road_map: RoadMap, signs: bool) -> None:
        self.keys = [(j, nb) for j, arms in road_map.arms.items() for nb, arm in arms.items()
                     if arm.stop_line is not None and (arm.stop_sign if signs else arm.signal_group is not None)]
        self.arms = [road_map.arms[j][nb] for j, nb in self.keys]
        self.mids = np.array([(a.stop_line[0] + a.stop_line[1]) / 2 for a in self.arms]).reshape(-1, 2)

    def near(self, point: np.ndarray, distance: float) -> list[int]:
        """Indices of the lines whose midpoint is within `distance` of `point`, in town order."""
        return list(np.nonzero(np.linalg.norm(self.mids - point, axis=1) <= distance)[0])


class RunRedLight:
    """`criteria/run_red_light.py`: a red light is run when the car's tail segment touches the stop
    line of a red light within 30 m, driving into the junction; the same light is not counted
    again until another is run."""

    def __init__(self, road_map: RoadMap) -> None:
        self.lights = StopLines(road_map, signs=False)
        self.last: tuple[str, str] | None = None

    def tick(self, world: World) -> tuple[str, str] | None:
        """The light (junction, arm) run at this physics step, or None."""
        ego = world.ego
        tail = tail_segment(ego)
        forward = np.array([np.cos(ego.heading), np.sin(ego.heading)])
        run = None
        for i in self.lights.near(ego.position, LIGHT_DISTANCE):
            key, arm = self.lights.keys[i], self.lights.arms[i]
            if world.signals.state(*key) != RED or self.last == key:
                continue
            if forward @ -arm.u > 0 and segments_touch(*tail, *arm.stop_line):
                self.last = run = key
        return run


def trigger_volume(road_map: RoadMap, junction: str, arm: str) -> tuple[np.ndarray, float]:
    """A stop sign's trigger volume: centre and half side of a square on the arm's incoming
    lanes, from the stop line back as deep as they are wide. carla_gym squares every volume
    (`point_inside_boundingbox`, "bugfix slim bbox") and tests it unrotated."""
    a = road_map.arms[junction][arm]
    p, q = a.stop_line
    half = float(np.linalg.norm(q - p)) / 2
    return (p + q) / 2 + half * a.u, half


def inside(point: np.ndarray, centre: np.ndarray, half: float) -> bool:
    """RunStopSign.point_inside_boundingbox: strictly inside the axis-aligned square."""
    return bool(np.all(np.abs(np.asarray(point) - centre) < half))


def lane_ahead(car: Car, count: int = STOP_LOOKAHEAD, step: float = 1.0) -> np.ndarray:
    """(n <= count, 2) centreline points of the car's path ahead of it, `step` apart: the horizon
    of `waypoint.next(1.0)` that RunStopSign.is_affected_by_stop walks (it stops where the path
    ends)."""
    wanted = car.s + step * np.arange(1, count + 1)  # in the current lane's s
    points, start = [], 0.0
    for k in range(car.k, len(car.path)):
        if k > car.k and car.is_lane_change(k):
            continue
        lane = car.map.lanes[car.path[k]]
        local = wanted - start
        keep = local <= lane.length
        points.append(lane.positions(local[keep]))
        wanted, start = wanted[~keep], start + lane.length
        if not len(wanted):
            break
    return np.concatenate(points) if points else np.zeros((0, 2))


class RunStopSign:
    """`criteria/run_stop_sign.py`: a stop sign becomes the target when its trigger volume holds
    the car or one of the 20 points of its lane ahead (driving with its lane); any stop (< 0.1 m/s)
    from then on completes it; once the car's centre has entered the volume and the volume is
    behind it, the sign is run unless the stop was made."""

    def __init__(self, road_map: RoadMap) -> None:
        self.signs = StopLines(road_map, signs=True)
        self.target: tuple[str, str] | None = None
        self.stopped = False
        self.entered = False

    def affected(self, world: World, key: tuple[str, str]) -> bool:
        centre, half = trigger_volume(world.road_map, *key)
        ego = world.ego
        if np.linalg.norm(centre - ego.position) > STOP_PROXIMITY:
            return False
        return inside(ego.position, centre, half) or any(inside(p, centre, half) for p in lane_ahead(ego))

    def tick(self, world: World) -> tuple[str, str] | None:
        """The stop sign (junction, arm) run at this physics step, or None."""
        ego, road_map = world.ego, world.road_map
        if self.target is None:
            near = self.signs.near(ego.position, STOP_PROXIMITY + 10.0)  # a volume's centre is metres from its line
            if not near:
                return None
            index, s, _ = road_map.nearest_lane(ego.position)
            if np.cos(ego.heading - road_map.lanes[index].heading_at(s)) <= 0:
                return None  # ignore all when going in a wrong lane
            self.target = next((self.signs.keys[i] for i in near if self.affected(world, self.signs.keys[i])), None)
            return None
        self.stopped = self.stopped or ego.speed < STOP_SPEED
        if not self.entered:
            self.entered = inside(ego.position, *trigger_volume(road_map, *self.target))
        run = None
        if not self.affected(world, self.target):
            if not self.stopped and self.entered:
                run = self.target
            self.target, self.stopped, self.entered = None, False, False
        return run


class LaneCriterion:
    """`criteria/outside_route_lane.py`: outside the lanes when farther than half the nearest
    lane's width + 1.3 m from its centre; the wrong-lane flag changes only when the nearest lane
    changes outside a junction: after a junction it is whether the car drives more than 120 deg
    against the new lane, else a jump of the lane's direction by 150 deg or more toggles it, and a
    smaller change clears it. Inside a junction it is off."""

    def __init__(self, road_map: RoadMap, position: np.ndarray) -> None:
        self.road_map = road_map
        self.previous = self._waypoint(position)
        self.last_lane: LaneIndex | None = None
        self.outside = False
        self.wrong = False

    def _waypoint(self, position: np.ndarray) -> tuple[LaneIndex, float, float]:
        """(lane, its direction there in degrees, distance to its centre)."""
        index, s, distance = self.road_map.nearest_lane(position)
        return index, float(np.degrees(self.road_map.lanes[index].heading_at(s))), distance

    def tick(self, position: np.ndarray, heading: float) -> tuple[bool, bool]:
        """(outside the lanes, in a wrong lane) at this tick."""
        index, yaw, distance = self._waypoint(position)
        self.outside = distance > self.road_map.lanes[index].width / 2 + OUT_OF_LANE
        if self.road_map.info[index].kind == "movement":  # inside a junction
            self.wrong = False
        elif index != self.last_lane:
            before, before_yaw, _ = self.previous
            if self.road_map.info[before].kind == "movement":
                self.wrong = abs(_wrap(yaw - np.degrees(heading))) > WRONG_VEHICLE_ANGLE
            elif abs(_wrap(yaw - before_yaw)) >= WRONG_WAYPOINT_ANGLE:
                self.wrong = not self.wrong
            else:
                self.wrong = False
        self.last_lane = index
        self.previous = (index, yaw, distance)
        return self.outside, self.wrong


def _wrap(degrees: float) -> float:
    """carla_gym's `cast_angle`: to [-180, 180)."""
    return (degrees + 180.0) % 360.0 - 180.0
