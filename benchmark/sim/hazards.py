"""The hazards that limit the desired speed of Roach's reward, as carla_gym finds them.

carla_gym's `reward/valeo_action.py` asks `utils/hazard_actor.py` for the first vehicle and the
first pedestrian (nearest first, among the 10 nearest within 15 m) that stand within 9.5 m ahead
of the ego's centre, and `TrafficLightHandler.get_light_state` for the light whose stop line lies
on the lane under a point 0.8 half-lengths behind the centre; the stop sign is the one its
criterion targets until the ego has stopped. Distances are from the ego's centre.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from benchmark.metrics import VEHICLE_RANGE as HAZARD_RANGE
from benchmark.sim.criteria import TAIL_NEAR, trigger_volume
from benchmark.sim.signals import RED, YELLOW

if TYPE_CHECKING:
    from benchmark.sim.world import World

SEARCH_RANGE = 15.0  # m, the object finders' distance_threshold...
SEARCH_COUNT = 10  # ...and max_detection_number
VEHICLE_CONE = 45.0  # deg either side of ahead
SAME_HEADING = 150.0  # deg, a vehicle turned farther than this from the ego is oncoming
LIGHT_RANGE = 18.0  # m from the point behind the centre to a light's stop line (dist_threshold)


def within_ahead(relative: np.ndarray, max_distance: float, cone: float) -> bool:
    """hazard_actor.is_within_distance_ahead, in the ego's frame (x ahead)."""
    distance = float(np.linalg.norm(relative))
    if distance < 0.001:
        return True
    if distance > max_distance:
        return False
    return abs(float(np.degrees(np.arctan2(relative[1], relative[0])))) < cone


def _in_ego_frame(world: World, points: np.ndarray) -> np.ndarray:
    ego = world.ego
    c, s = np.cos(ego.heading), np.sin(ego.heading)
    return (np.asarray(points) - ego.position) @ np.array([[c, -s], [s, c]])


def _nearest(world: World, points: np.ndarray) -> np.ndarray:
    """Indices of the SEARCH_COUNT nearest points within SEARCH_RANGE of the ego, nearest first."""
    if not len(points):
        return np.zeros(0, int)
    d = np.linalg.norm(np.asarray(points) - world.ego.position, axis=1)
    order = np.argsort(d, kind="stable")
    return order[d[order] <= SEARCH_RANGE][:SEARCH_COUNT]


def vehicle_distance(world: World) -> float | None:
    """lbc_hazard_vehicle: the first car heading the ego's way within 9.5 m in a 45 deg cone."""
    cars = world.cars
    points = np.array([c.position for c in cars]) if cars else np.zeros((0, 2))
    rel = _in_ego_frame(world, points)
    for i in _nearest(world, points):
        turned = (cars[i].heading - world.ego.heading + np.pi) % (2 * np.pi) - np.pi
        if abs(np.degrees(turned)) <= SAME_HEADING and within_ahead(rel[i], HAZARD_RANGE, VEHICLE_CONE):
            return float(np.linalg.norm(rel[i]))
    return None


def pedestrian_distance(world: World) -> float | None:
    """lbc_hazard_walker: the first person off the sidewalk within 9.5 m, in a cone that widens
    as they come closer (162 / (clip(d, 1.5, 10.5) + 0.3) deg)."""
    people = world.crowd.people
    walkways = world.road_map.walkways
    points = np.array([p.position for p in people]) if people else np.zeros((0, 2))
    rel = _in_ego_frame(world, points)
    for i in _nearest(world, points):
        p = people[i]
        if not p.jaywalking and walkways[p.walkway].kind != "crosswalk":
            continue  # on the sidewalk
        d = float(np.linalg.norm(rel[i]))
        if within_ahead(rel[i], HAZARD_RANGE, 162.0 / (np.clip(d, 1.5, 10.5) + 0.3)):
            return d
    return None


def light_distance(world: World) -> float | None:
    """get_light_state with valeo_action's offset: the red or yellow light whose stop line is on
    the ego's lane (under the point 0.8 half-lengths behind its centre, driving its way), within
    18 m of that point; the distance from the centre to that lane's point of the line."""
    ego, road_map = world.ego, world.road_map
    forward = np.array([np.cos(ego.heading), np.sin(ego.heading)])
    hit = ego.position - TAIL_NEAR * ego.LENGTH / 2 * forward
    lights = world.red_lights.lights
    near = lights.near(hit, LIGHT_RANGE)
    if not near:
        return None
    lane_index, _, _ = road_map.nearest_lane(hit)
    found = None
    for i in near:
        (j, nb), arm = lights.keys[i], lights.arms[i]
        for k in range(arm.lanes_in):
            index = (f"{nb}>{j}", f"{j}<{nb}", k)
            if index == lane_index and forward @ -arm.u > 0:
                state = world.signals.state(j, nb)
                lane = road_map.lanes[index]
                point = lane.position(lane.length, 0.0)
                found = float(np.linalg.norm(point - ego.position)) if state in (RED, YELLOW) else None
                break
    return found


def stop_distance(world: World) -> float | None:
    """The stop sign that RunStopSign targets, until the ego has stopped: its volume's distance."""
    criterion = world.stop_signs
    if criterion.target is None or criterion.stopped:
        return None
    centre, _ = trigger_volume(world.road_map, *criterion.target)
    return float(np.linalg.norm(centre - world.ego.position))
