"""The rule-based driver of every background car and of the privileged expert.

Longitudinal: IDM (highway-env's parameters) towards the nearest obstacle on the path ahead:
vehicles, pedestrians (predicted 1.5 s ahead), static obstacles, and virtual stops at stop lines
for red/yellow lights, stop signs and right of way. Lateral: pure pursuit on the path centreline.
Right of way is time-to-collision aware: a car enters a junction movement only if every car on
a conflicting movement that goes first (higher priority, or equal and earlier) reaches the
conflict zone later than this car needs to clear it, plus a gap.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from highway_env.vehicle.behavior import IDMVehicle

from benchmark.sim.signals import RED, YELLOW
from benchmark.sim.vehicle import MAX_STEERING, Car

if TYPE_CHECKING:
    from benchmark.sim.world import World


@dataclass
class DriverParams:
    """Defaults are highway-env's IDM constants, with urban acceleration."""

    max_speed: float | None = None  # cap below the speed limit (the expert drives at Roach's 6 m/s)
    acceleration: float = 2.0
    comfort_braking: float = -IDMVehicle.COMFORT_ACC_MIN * 0.6
    time_wanted: float = IDMVehicle.TIME_WANTED
    delta: float = IDMVehicle.DELTA
    distance_wanted: float = 2.5  # bumper to bumper at standstill
    stop_distance: float = 1.0  # to a stop line
    junction_gap: float = 2.0  # seconds of margin when crossing a conflicting flow
    lookahead: float = 40.0
    lateral_acceleration: float = 2.0  # in bends (m/s^2)
    sample_step: float = 1.5
    # IDM's time headway and comfortable braking towards a stop line (None: as behind a car). A
    # shorter headway brakes later and firmer: where a camera can tell the light's colour.
    stop_headway: float | None = None
    stop_braking: float | None = None


CLEARANCE_VEHICLE = 2.3  # path point to circle centre: half width 1.0 + circle 1.1 + margin
CLEARANCE_PEDESTRIAN = 2.2
PED_HORIZONS = (0.0, 0.75, 1.5)


def car_needs_stop(car: Car, junction: str, world: World) -> bool:
    """A stop sign it has not yet stopped at, on the arm by which it enters `junction`."""
    for k in range(car.k, min(car.k + 4, len(car.path))):
        meta = car.map.info[car.path[k]]
        if meta.kind == "movement" and meta.junction == junction and meta.arm_in is not None:
            return car.map.arms[junction][meta.arm_in].stop_sign and car.stopped_at != junction
    return False


class Driver:
    def __init__(self, params: DriverParams | None = None) -> None:
        self.p = params or DriverParams()

    # ---------------------------------------------------------------- longitudinal
    def idm(self, speed: float, target: float, gap: float | None, other_speed: float, s0: float,
            headway: float | None = None, braking: float | None = None) -> float:
        p = self.p
        headway = p.time_wanted if headway is None else headway
        braking = p.comfort_braking if braking is None else braking
        acc = p.acceleration * (1 - (speed / max(target, 0.1)) ** p.delta)
        if gap is not None:
            dv = speed - other_speed
            wanted = s0 + speed * headway + speed * dv / (2 * np.sqrt(p.acceleration * braking))
            acc -= p.acceleration * (max(wanted, 0.0) / max(gap, 0.05)) ** 2
        return acc

    def path_samples(self, car: Car) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Centreline points, their arc distance ahead of the car and headings, up to lookahead."""
        pts, dist, head = [], [], []
        offset = -car.s
        for k in range(car.k, len(car.path)):
            if k > car.k and car.is_lane_change(k):
                continue
            lane = car.map.lanes[car.path[k]]
            start = max(car.s + car.LENGTH / 2, 0.0) if k == car.k else 0.0
            end = min(lane.length, self.p.lookahead - offset)
            if end > start:
                s = np.arange(start, end, self.p.sample_step)
                pts.append(lane.positions(s))
                dist.append(s + offset)
                head.append(lane.seg_heading[lane._segment(s)])
            offset += lane.length
            if offset >= self.p.lookahead:
                break
        if offset < self.p.lookahead:  # the plan ends (a dead end): look a few metres past it too
            lane = car.map.lanes[car.path[-1]]
            s = lane.length + np.arange(0.0, 8.0, self.p.sample_step)
            pts.append(lane.positions(s))
            dist.append(s - lane.length + offset)
            head.append(np.full(len(s), lane.seg_heading[-1]))
        return np.concatenate(pts), np.concatenate(dist), np.concatenate(head)

    def nearest_obstacle(self, car: Car, world: World, pts: np.ndarray, dist: np.ndarray,
                         head: np.ndarray) -> tuple[float | None, float, str | None]:
        """(gap to the nearest obstacle on the path, its speed along the path, its kind)."""
        best, best_speed, kind = None, 0.0, None
        if len(pts) == 0:
            return best, best_speed, kind
        snap = world.snapshot
        near = np.abs(snap.circles - car.position).max(axis=-1) < self.p.lookahead + 3  # (N, 3)
        near[snap.index_of[car.id]] = False
        cand = np.nonzero(near.any(axis=1))[0]
        if len(cand):
            c = snap.circles[cand]  # (M, 3, 2)
            d = np.linalg.norm(pts[:, None, None] - c[None], axis=-1)  # (K, M, 3)
            hit = (d < CLEARANCE_VEHICLE).any(axis=2)  # (K, M)
            if hit.any():
                k_idx, m_idx = np.nonzero(hit)
                first = np.argmin(k_idx)
                k, m = k_idx[first], cand[m_idx[first]]
                v = snap.velocity[m] @ np.array([np.cos(head[k]), np.sin(head[k])])
                best, best_speed, kind = dist[k] - car.LENGTH / 2 + 0.5, max(float(v), 0.0), "vehicle"
        if len(snap.ped_pos):
            close = np.abs(snap.ped_pos - car.position).max(axis=1) < self.p.lookahead + 5
            if close.any():
                pp = snap.ped_pos[close][None] + np.asarray(PED_HORIZONS)[:, None, None] * snap.ped_vel[close][None]
                d = np.linalg.norm(pts[:, None, None] - pp.reshape(1, -1, 2)[:, :, None], axis=-1)[..., 0]
                hit = np.nonzero((d < CLEARANCE_PEDESTRIAN).any(axis=1))[0]
                if len(hit) and (best is None or dist[hit[0]] - car.LENGTH / 2 - 1.0 < best):
                    best, best_speed, kind = dist[hit[0]] - car.LENGTH / 2 - 1.0, 0.0, "pedestrian"
        return best, best_speed, kind

    # ---------------------------------------------------------------- junctions
    def stop_reason(self, car: Car, world: World) -> tuple[float | None, str | None]:
        """Distance from the car's front to a stop line it must stop at, and why."""
        dist_end = -car.s
        for k in range(car.k, len(car.path)):
            index = car.path[k]
            lane = car.map.lanes[index]
            dist_end += lane.length
            if dist_end - car.LENGTH / 2 > self.p.lookahead:
                break
            if k + 1 >= len(car.path) or car.is_lane_change(k + 1):
                continue
            nxt = car.path[k + 1]
            meta = car.map.info[nxt]
            if meta.kind != "movement" or meta.arm_in is None or car.map.info[index].kind != "road":
                continue
            front = dist_end - car.LENGTH / 2
            if car.committed == nxt:
                return None, None
            reason = self.control_reason(car, world, meta.junction, meta.arm_in, nxt, front)
            if reason:
                return front, reason
            if front < self.commit_distance(car.speed):
                car.committed = nxt
            return None, None
        return None, None

    def waits_at_control(self, other: Car, world: World, entry, meta, speed: float) -> bool:
        """Whether `other` will stop at its line anyway (red, stoppable yellow, unserved stop sign)."""
        if meta.kind != "movement" or meta.arm_in is None:
            return False
        front = self.distance_to(other, entry) - other.LENGTH / 2
        light = world.signals.state(meta.junction, meta.arm_in)
        if light == RED or (light == YELLOW and front > self.commit_distance(speed)):
            return True
        return car_needs_stop(other, meta.junction, world)

    @staticmethod
    def distance_to(car: Car, lane) -> float:
        """From the car's centre to the start of `lane` along its path (0 if on or past it)."""
        d = -car.s
        for k in range(car.k, len(car.path)):
            if car.path[k] == lane:
                return max(d, 0.0)
            if not (k > car.k and car.is_lane_change(k)):
                d += car.map.lanes[car.path[k]].length
        return 0.0

    def travel_time(self, distance: float, speed: float, limit: float) -> float:
        """Seconds to cover `distance` from `speed`, accelerating as these drivers do up to `limit`:
        a car waiting at a line is about to move, so its current speed alone would be optimistic."""
        a = self.p.acceleration
        if distance <= 0:
            return 0.0
        to_limit = max(limit**2 - speed**2, 0.0) / (2 * a)
        if distance <= to_limit:
            return (-speed + np.sqrt(speed**2 + 2 * a * distance)) / a
        return (limit - speed) / a + (distance - to_limit) / max(limit, 0.1)

    def commit_distance(self, speed: float) -> float:
        return speed**2 / (2 * self.p.comfort_braking) + 1.0

    def control_reason(self, car: Car, world: World, junction: str, arm: str, movement, front: float) -> str | None:
        light = world.signals.state(junction, arm)
        # A car already waiting at the line to turn may clear on yellow, as drivers do at a
        # permissive left when the oncoming flow stops; others stop if they comfortably can.
        waiting = front < 2.5 and car.speed < 1.0
        if light == RED or (light == YELLOW and not waiting and front > self.commit_distance(car.speed)):
            return "red_light" if light == RED else "yellow_light"
        if car.map.arms[junction][arm].stop_sign and car.stopped_at != junction:
            if car.speed < 0.1 and front < 4.0:
                car.stopped_at = junction
            else:
                return "stop_sign"
        if front > 25.0:
            return None  # far from the line: decide right of way when close
        if world.crossing.intersection(car.map.info[movement].crosswalks):
            return "pedestrian"  # people on a crosswalk this movement drives across
        if self.must_yield(car, world, movement, front):
            return "yield"
        return None

    def must_yield(self, car: Car, world: World, movement, front: float) -> bool:
        meta = car.map.info[movement]
        speed = car.speed
        t_arrive = max(front, 0.0) / max(speed, 2.0)
        limit = car.map.lanes[movement].speed_limit
        for other_lane, (s_first, s_last, o_first, o_last) in meta.conflicts.items():
            t_clear = self.travel_time(max(front, 0.0) + s_last + car.LENGTH, speed, limit)
            for other, d_start, o_speed, entry in world.registry.get(other_lane, ()):
                if other is car:
                    continue
                d_conflict = d_start + o_first  # other's centre to the start of the conflict zone
                if d_conflict < -(o_last - o_first) - other.LENGTH:
                    continue  # it has cleared the conflict zone
                if d_conflict <= other.LENGTH / 2:
                    return True  # it is in the conflict zone now
                o_meta = car.map.info[entry]
                inside = car.map.info[other.path[other.k]].kind != "road"
                if not inside and other.committed != entry:
                    if self.waits_at_control(other, world, entry, o_meta, o_speed):
                        continue
                    o_front = self.distance_to(other, entry) - other.LENGTH / 2
                    o_arrive = max(o_front, 0.0) / max(o_speed, 2.0)
                    first = (o_meta.priority, -o_arrive, -other.id) > (meta.priority, -t_arrive, -car.id)
                    if not first:
                        continue
                t_other = self.travel_time(d_conflict - other.LENGTH / 2, o_speed, limit)
                if t_other < t_clear + self.p.junction_gap:
                    return True
        exit_lane = car.map.successors[movement]
        for out in exit_lane[:1]:
            for other, d_start, o_speed, _ in world.registry.get(out, ()):
                if other is not car and -8.0 < d_start < 0 and o_speed < 2.0:
                    return True  # do not block the junction: no room after it
        return False

    # ---------------------------------------------------------------- control
    def control(self, car: Car, world: World) -> tuple[float, float]:
        """(acceleration m/s^2, front wheel angle rad) for this step."""
        lane = car.map.lanes[car.path[car.k]]
        target = lane.speed_limit if self.p.max_speed is None else min(lane.speed_limit, self.p.max_speed)
        pts, dist, head = self.path_samples(car)
        target = min(target, self.curve_speed(dist, head))
        gap, other_speed, _ = self.nearest_obstacle(car, world, pts, dist, head)
        acc = self.idm(car.speed, target, gap, other_speed, self.p.distance_wanted)
        stop, _ = self.stop_reason(car, world)
        if stop is not None:
            acc = min(acc, self.idm(car.speed, target, max(stop - self.p.stop_distance, 0.05), 0.0, 0.5,
                                    self.p.stop_headway, self.p.stop_braking))
        if car.remaining() < car.LENGTH:
            acc = min(acc, -car.speed)  # end of the plan: stop
        return acc, self.steering(car, pts, dist)

    def curve_speed(self, dist: np.ndarray, head: np.ndarray) -> float:
        """Highest speed from which every bend ahead can be taken at the lateral acceleration
        limit, braking comfortably on the way."""
        if len(head) < 3:
            return np.inf
        turn = np.abs((np.diff(head) + np.pi) % (2 * np.pi) - np.pi)  # (K-1,)
        curvature = turn / np.maximum(np.diff(dist), 1e-3)
        v_bend = np.sqrt(self.p.lateral_acceleration / np.maximum(curvature, 1e-4))
        return float(np.min(np.sqrt(v_bend**2 + 2 * self.p.comfort_braking * np.maximum(dist[1:] - dist[0], 0.0))))

    def steering(self, car: Car, pts: np.ndarray, dist: np.ndarray) -> float:
        """Pure pursuit on the path, converted to highway-env's bicycle model front wheel angle."""
        lookahead = float(np.clip(2.0 + 0.6 * car.speed, 4.0, 12.0))
        lane = car.map.lanes[car.path[car.k]]
        s = car.s + lookahead
        if s <= lane.length or car.k + 1 >= len(car.path) or len(pts) == 0:
            target = lane.position(s, 0)
        else:
            target = pts[min(np.searchsorted(dist, lookahead - car.LENGTH / 2), len(pts) - 1)]
        rel = target - car.position
        alpha = np.arctan2(rel[1], rel[0]) - car.heading
        curvature = 2 * np.sin(alpha) / max(np.linalg.norm(rel), 1.0)
        beta = np.arcsin(np.clip(curvature * car.LENGTH / 2, -1, 1))
        return float(np.clip(np.arctan(2 * np.tan(beta)), -MAX_STEERING, MAX_STEERING))
