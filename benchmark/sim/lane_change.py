"""MOBIL lane changes (Kesting et al. 2007) with highway-env's IDMVehicle constants.

Background cars on multi-lane roads change lane when the IDM acceleration they gain beats a
threshold and the new follower need not brake harder than a limit; the expert uses the same
safety criterion for the lane changes its route needs.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from highway_env.vehicle.behavior import IDMVehicle

from benchmark.sim.road_map import LaneIndex
from benchmark.sim.vehicle import Car

if TYPE_CHECKING:
    from benchmark.sim.driver import Driver
    from benchmark.sim.world import World

MIN_GAIN = IDMVehicle.LANE_CHANGE_MIN_ACC_GAIN  # m/s^2 the change must bring
MAX_IMPOSED = IDMVehicle.LANE_CHANGE_MAX_BRAKING_IMPOSED  # m/s^2 the new follower may have to brake
COOLDOWN = 5.0  # s between two changes of one car
JUNCTION_CLEARANCE = 30.0  # m: no change this close to either end of a road


def neighbours(world: World, lane: LaneIndex, s: float, me: Car) -> tuple[tuple[Car, float] | None, tuple[Car, float] | None]:
    """(leader, bumper gap) and (follower, bumper gap) around arc position `s` of `lane`."""
    leader = follower = None
    for p in world.registry.get(lane, ()):
        if p.car is me:
            continue
        gap = -p.distance - s  # the other's s minus ours
        if gap >= 0 and (leader is None or gap < leader[1] + me.LENGTH):
            leader = (p.car, gap - me.LENGTH)
        elif gap < 0 and (follower is None or -gap < follower[1] + me.LENGTH):
            follower = (p.car, -gap - me.LENGTH)
    return leader, follower


def _acceleration(driver: Driver, car_speed: float, target: float, leader: tuple[Car, float] | None) -> float:
    if leader is None:
        return driver.idm(car_speed, target, None, 0.0, driver.p.distance_wanted)
    return driver.idm(car_speed, target, max(leader[1], 0.05), leader[0].speed, driver.p.distance_wanted)


def is_safe(driver: Driver, world: World, car: Car, target: LaneIndex) -> bool:
    """MOBIL's safety criterion, plus room beside the car in the target lane."""
    lane = world.road_map.lanes[target]
    s, _ = lane.local_coordinates(car.position)
    leader, follower = neighbours(world, target, s, car)
    if leader is not None and leader[1] < 1.0 + 0.3 * car.speed:
        return False
    if follower is not None:
        other = follower[0]
        if follower[1] < 1.0:
            return False
        imposed = driver.idm(other.speed, world.road_map.lanes[target].speed_limit, follower[1], car.speed,
                             driver.p.distance_wanted)
        if imposed < -MAX_IMPOSED:
            return False
    return True


def maybe_change(driver: Driver, world: World, car: Car) -> bool:
    """One MOBIL decision for a background car (politeness 0, as highway-env's default)."""
    road_map = world.road_map
    index = car.path[car.k]
    lane = road_map.lanes[index]
    if road_map.info[index].kind != "road" or world.time - car.last_lane_change < COOLDOWN:
        return False
    if car.s < JUNCTION_CLEARANCE or lane.length - car.s < JUNCTION_CLEARANCE:
        return False
    target_speed = lane.speed_limit
    here, _ = neighbours(world, index, car.s, car)
    current = _acceleration(driver, car.speed, target_speed, here)
    best, best_gain = None, MIN_GAIN
    for side in road_map.side_lanes(index):
        if not road_map.successors[side]:
            continue
        s, _ = road_map.lanes[side].local_coordinates(car.position)
        leader, _ = neighbours(world, side, s, car)
        gain = _acceleration(driver, car.speed, target_speed, leader) - current
        if gain > best_gain and is_safe(driver, world, car, side):
            best, best_gain = side, gain
    if best is None:
        return False
    car.path = car.path[:car.k] + [best]
    car.committed = None
    car.last_lane_change = world.time
    world.extend_path(car.path)
    car.on_state_update()
    return True
