"""Driving metrics of MILE's closed-loop evaluation, rebuilt without CARLA.

Scores are computed as MILE's evaluation computed them, Roach's carla_gym (zhejz/carla-roach,
which wayveai/mile vendors) on the CARLA leaderboard 1.0's coefficients: driving_score =
route_completion x infraction_penalty, the outside- and wrong-lane route progress as a share of
the completed route in the penalty, per-km rates by completed route km, collisions de-duplicated
as carla_gym's `criteria/collision.py` does, episodes ended by its `terminal/leaderboard.py` rules
(MILE's 90 s blocked limit, the two route deviation rules), and the per-step reward is Roach's,
the one MILE reports.  docs/metrics.md gives each rule with the carla_gym function it follows.
Only numpy and the standard library are imported so scores can be recomputed from a JSON log
anywhere.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Mapping

import numpy as np

PENALTY: dict[str, float] = {
    "collision_pedestrian": 0.50,
    "collision_vehicle": 0.60,
    "collision_static": 0.65,
    "red_light": 0.70,
    "stop_sign": 0.80,
}
"""CARLA leaderboard 1.0 multiplicative penalty per infraction."""

INFRACTION_TYPES: tuple[str, ...] = tuple(PENALTY) + ("outside_lane", "route_deviation", "agent_blocked")
"""Every logged event type; outside_lane acts on IP through the distance fraction,
route_deviation and agent_blocked only end the episode."""

SCORING_VERSION = 3  # of the rules below; an evaluation's key holds it, so records scored by other rules rerun
BLOCKED_SECONDS = 90.0  # MILE's evaluation; the leaderboard uses 180 s.
BLOCKED_SPEED = 0.1  # m/s
DEVIATION_METRES = 30.0  # farther from the route ends it at once
OFF_ROUTE_METRES = 15.0  # route progress made farther than this from the route counts towards...
OFF_ROUTE_FRACTION = 0.3  # ...this fraction of the route length, beyond which it ends (carla_gym route_deviation.py)
COMPLETION_FRACTION = 0.99  # more than this share of the route...
COMPLETION_DISTANCE = 10.0  # ...and nearer than this (m) to its end (TaskVehicle._is_route_completed)
GUARD_SPEED = 0.5  # m/s: carla_gym has no timeout; an episode ends unfinished only after route length / this
COLLISION_AREA_METRES = 3.0  # a contact this close to a registered spot is the same collision...
COLLISION_FORGET_METRES = 5.0  # ...and a spot is kept until the ego is this far (max_area_of_collision)
MAP_ACTOR = 0  # the map's own geometry: CARLA's actor id 0, which never arms the same-actor memory
PER_KM_FLOOR = 0.001  # km: the least completed route distance a per-km rate and the lane share divide by
PER_KM_CONVENTION = "each route's count / its route progress km (at least 0.001 km), mean over routes"

V_MAX = 6.0  # m/s, Roach's maximum desired speed
VEHICLE_MARGIN = 8.0  # m
VEHICLE_RANGE = 9.5  # m, a vehicle or pedestrian farther than this is no hazard (proximity_threshold)
PEDESTRIAN_MARGIN = 6.0  # m
LIGHT_MARGIN = 5.0  # m, red/yellow light or stop sign
SLOWDOWN_METRES = 5.0  # m beyond the margin over which the target speed ramps to V_MAX


@dataclass(frozen=True)
class Infraction:
    """One logged event; `actor` is the other actor's id for collisions. `speed` (the ego's, m/s)
    and `bearing` (where the other actor stands in the ego's frame, degrees, 0 ahead, +-180 behind) tell
    a rear-ending from being rear-ended; neither enters a score."""

    type: str
    time: float
    position: tuple[float, float]
    actor: int | None = None
    speed: float | None = None
    bearing: float | None = None

    def __post_init__(self) -> None:
        if self.type not in INFRACTION_TYPES:
            raise ValueError(f"unknown infraction type {self.type!r}; expected one of {INFRACTION_TYPES}")

    def to_dict(self) -> dict[str, Any]:
        """JSON-friendly form, the one `infraction_penalty` and `recompute` read back."""
        return {
            "type": self.type,
            "time": round(float(self.time), 2),
            "position": [round(float(self.position[0]), 2), round(float(self.position[1]), 2)],
            "actor": self.actor,
            "speed": None if self.speed is None else round(float(self.speed), 2),
            "bearing": None if self.bearing is None else round(float(self.bearing), 1),
        }


def _type_of(infraction: Infraction | Mapping[str, Any]) -> str:
    return infraction.type if isinstance(infraction, Infraction) else str(infraction["type"])


def infraction_penalty(
    infractions: list[Infraction] | list[dict[str, Any]], outside_lane_fraction: float
) -> float:
    """carla_gym's `score_penalty`: product of coefficients times (1 - the outside- and wrong-lane
    share of the completed route), not clipped, so it is negative beyond a share of 1
    (EgoVehicleHandler.tick)."""
    penalty = 1.0
    for infraction in infractions:
        penalty *= PENALTY.get(_type_of(infraction), 1.0)
    return penalty * (1.0 - float(outside_lane_fraction))


def driving_score(route_completion: float, infraction_penalty: float) -> float:
    """carla_gym's `score_composed` of one route: max(RC x IP, 0), fractions."""
    return max(route_completion * infraction_penalty, 0.0)


def _distance(a: tuple[float, float], b: tuple[float, float]) -> float:
    return math.hypot(a[0] - b[0], a[1] - b[1])


class CollisionFilter:
    """Counts a contact once, as carla_gym's `criteria/collision.py` (the leaderboard's
    CollisionTest) does; a physics engine reports one crash as many contacts.

    Per tick, the contacts are tested first (`register`, the sensor's `_on_collision`), then the
    memory is pruned (`tick`, `Collision.tick`): a contact within 3 m of a registered spot of the
    ego is the same collision, a spot is forgotten once the ego is more than 5 m from it, and the
    last actor hit is not counted again. carla_gym's 5 s expiry of that actor compares the
    episode's clock with the simulator's absolute clock (`relative_simulation_time -
    collision_time`, the latter the event's timestamp), so it never expires within an episode:
    the same actor counts again only after another actor was hit. The map's geometry
    (MAP_ACTOR) never becomes the last actor. At most one collision counts per tick: the sensor
    keeps only the latest event's info for the tick to return.
    """

    def __init__(self) -> None:
        self.locations: list[tuple[float, float]] = []
        self.last_actor: int | None = None
        self.counted: dict[str, Any] | None = None

    def register(self, actor: int, ego_position: tuple[float, float], event: dict[str, Any] | None = None) -> bool:
        """True if this contact counts as a new collision; `event` then becomes the tick's one.
        As in CARLA, the area rule registers and tests the ego's own location."""
        if self.last_actor is not None and actor == self.last_actor:
            return False
        if any(_distance(p, ego_position) <= COLLISION_AREA_METRES for p in self.locations):
            return False
        self.locations.append((float(ego_position[0]), float(ego_position[1])))
        if actor != MAP_ACTOR:
            self.last_actor = actor
        self.counted = event
        return True

    def tick(self, ego_position: tuple[float, float]) -> dict[str, Any] | None:
        """End of a tick: forget the spots the ego has left; the tick's counted collision, if any."""
        self.locations = [p for p in self.locations if _distance(p, ego_position) <= COLLISION_FORGET_METRES]
        counted, self.counted = self.counted, None
        return counted


class TerminationMonitor:
    """Decides when a route episode ends, by carla_gym's `terminal/leaderboard.py` in its order:
    the route completed (`TaskVehicle._is_route_completed`), blocked (`criteria/blocked.py`), route
    deviation (`criteria/route_deviation.py`, both halves: farther than 30 m from the route, or more
    than 30 % of the route length of route progress made farther than 15 m from it). carla_gym has
    no timeout; `guard` ends an episode unfinished only where no drive at GUARD_SPEED or faster
    can be (it is scored as any unfinished route)."""

    def __init__(self, route_length: float) -> None:
        self.route_length = route_length
        self.guard = route_length / GUARD_SPEED + BLOCKED_SECONDS
        self.last_moving: float | None = None
        self.off_route_progress = 0.0
        self.progress = 0.0

    def update(
        self, time: float, speed: float, progress: float, distance_to_route: float, distance_to_end: float,
    ) -> str | None:
        """The termination reason at this tick, or None."""
        made = max(0.0, progress - self.progress)
        self.progress = max(self.progress, progress)
        if distance_to_route > OFF_ROUTE_METRES:
            self.off_route_progress += made
        blocked = False
        if speed < BLOCKED_SPEED and self.last_moving is not None:
            blocked = time - self.last_moving > BLOCKED_SECONDS
        else:
            self.last_moving = time
        if self.progress > COMPLETION_FRACTION * self.route_length and distance_to_end < COMPLETION_DISTANCE:
            return "route_completed"
        if blocked:
            return "agent_blocked"
        if distance_to_route > DEVIATION_METRES or self.off_route_progress > OFF_ROUTE_FRACTION * self.route_length:
            return "route_deviation"
        if time > self.guard:
            return "timeout"
        return None


def _hazard_speed(distance: float | None, margin: float) -> float:
    if distance is None:
        return V_MAX
    return V_MAX * float(np.clip(distance - margin, 0.0, SLOWDOWN_METRES)) / SLOWDOWN_METRES


def desired_speed(
    vehicle_distance: float | None, pedestrian_distance: float | None, light_distance: float | None
) -> float:
    """Roach's hazard-limited target speed (m/s) from the hazards' centre distances; None means
    no such hazard (`reward/valeo_action.py`). `light_distance` is the red/yellow light's or the
    stop sign's. Which actor is a hazard is the world's to find (benchmark.sim.hazards)."""
    return min(
        V_MAX,
        _hazard_speed(vehicle_distance, VEHICLE_MARGIN),
        _hazard_speed(pedestrian_distance, PEDESTRIAN_MARGIN),
        _hazard_speed(light_distance, LIGHT_MARGIN),
    )


def step_reward(
    speed: float, desired: float, lateral_offset: float, heading_error: float, steer: float, previous_steer: float
) -> dict[str, float]:
    """Roach's per-step reward terms, as MILE reports it; heading_error in radians.

    The heading error is wrapped to [-pi, pi] so a full turn is no error.
    """
    wrapped = math.atan2(math.sin(heading_error), math.cos(heading_error))
    terms = {
        "speed": 1.0 - abs(speed - desired) / V_MAX,
        "position": -abs(lateral_offset) / 2.0,
        "rotation": -abs(wrapped),
        "action": -0.1 if abs(steer - previous_steer) > 0.01 else 0.0,
    }
    terms["total"] = sum(terms.values())
    return terms


class RouteMetrics:
    """Per-route accumulator the environment feeds every tick."""

    def __init__(self, route_length: float) -> None:
        if route_length <= 0:
            raise ValueError(f"route_length must be positive, got {route_length}")
        self.route_length = route_length
        self.progress = 0.0
        self.metres = 0.0
        self.outside_progress = 0.0
        self.wrong_progress = 0.0
        self.reward = 0.0
        self.ticks = 0
        self.infractions: list[Infraction] = []

    def tick(
        self,
        time: float,
        position: tuple[float, float],
        travelled: float,
        progress: float,
        outside_lane: bool,
        reward: float,
        wrong_lane: bool = False,
    ) -> None:
        """Accumulate one simulator step; `time` and `position` are accepted for the
        caller's uniform call but do not enter the scores. The outside- and wrong-lane metres are
        route progress, as carla_gym's (`distance_traveled` of `criteria/outside_route_lane.py`):
        the route made in the tick, each flag adding it (driving off and back makes none)."""
        made = max(0.0, progress - self.progress)
        self.outside_progress += made if outside_lane else 0.0
        self.wrong_progress += made if wrong_lane else 0.0
        self.progress = max(self.progress, progress)
        self.metres += travelled
        self.reward += reward
        self.ticks += 1

    def add(self, infraction: Infraction) -> None:
        self.infractions.append(infraction)

    def result(self, termination: str) -> dict[str, Any]:
        """Route scores in paper units (0-100 for RC, IP, DS) plus the log to rebuild them, as
        carla_gym's `EgoVehicleHandler.tick` computes its `episode_stat`: the lane shares and the
        per-km rates divide by the route progress (at least 1 m), RC is 1 for a completed route."""
        completion = 1.0 if termination == "route_completed" else min(1.0, self.progress / self.route_length)
        completed_km = max(PER_KM_FLOOR, self.progress / 1000.0)
        outside = self.outside_progress / 1000.0 / completed_km
        wrong = self.wrong_progress / 1000.0 / completed_km
        penalty = infraction_penalty(self.infractions, outside + wrong)
        counts = {t: 0 for t in INFRACTION_TYPES}
        for infraction in self.infractions:
            counts[infraction.type] += 1
        return {
            "route_completion": 100.0 * completion,
            "infraction_penalty": 100.0 * penalty,
            "driving_score": 100.0 * driving_score(completion, penalty),
            "reward": self.reward,
            "norm_reward": self.reward / self.ticks if self.ticks else 0.0,
            "km": self.metres / 1000.0,  # driven
            "route_progress": self.progress,  # m, carla_gym's route_completed_in_m
            "ticks": self.ticks,
            "termination": termination,
            "outside_lane_fraction": outside + wrong,  # the share IP takes
            "wrong_lane_fraction": wrong,
            "infractions": counts,
            "infractions_per_km": {t: n / completed_km for t, n in counts.items()},
            "log": [i.to_dict() for i in self.infractions],
        }


_MEAN_KEYS = ("driving_score", "route_completion", "infraction_penalty", "reward", "norm_reward")


def aggregate(routes: list[dict[str, Any]]) -> dict[str, Any]:
    """Benchmark numbers over route results, per-km rates averaged per route as MILE's evaluation
    (carla_gym) does: PER_KM_CONVENTION."""
    if not routes:
        raise ValueError("aggregate() needs at least one route result; got an empty list")
    n = len(routes)
    types = list(routes[0]["infractions"])
    summary: dict[str, Any] = {k: sum(float(r[k]) for r in routes) / n for k in _MEAN_KEYS}
    summary["km"] = sum(float(r["km"]) for r in routes)
    summary["infractions"] = {t: sum(int(r["infractions"][t]) for r in routes) for t in types}
    summary["infractions_per_km"] = {t: sum(float(r["infractions_per_km"][t]) for r in routes) / n for t in types}
    summary["per_km_convention"] = PER_KM_CONVENTION
    summary["routes"] = n
    return summary


def recompute(route: dict[str, Any]) -> dict[str, float]:
    """Rebuild infraction_penalty and driving_score (0-100) from a route's JSON log."""
    penalty = infraction_penalty(route["log"], route["outside_lane_fraction"])
    completion = route["route_completion"] / 100.0
    return {"infraction_penalty": 100.0 * penalty, "driving_score": 100.0 * driving_score(completion, penalty)}


def collision_sides(routes: list[dict[str, Any]]) -> dict[str, Any]:
    """Where the other car was at each counted vehicle collision (ahead: |bearing| < 45 deg, behind: > 135,
    else side) and the ego's median speed then: hitting a car ahead at speed is the ego's failure to
    brake, being hit from behind while slow is a stop where traffic does not expect one."""
    hits = [e for r in routes for e in r["log"] if e["type"] == "collision_vehicle" and e.get("bearing") is not None]
    sides = {"ahead": 0, "side": 0, "behind": 0}
    speeds: dict[str, list[float]] = {s: [] for s in sides}
    for e in hits:
        side = "ahead" if abs(e["bearing"]) < 45.0 else "behind" if abs(e["bearing"]) > 135.0 else "side"
        sides[side] += 1
        speeds[side].append(float(e["speed"]))
    return {"count": sides, "median_speed": {s: float(np.median(v)) if v else None for s, v in speeds.items()}}
