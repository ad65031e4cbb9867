"""Pass rules: whether an instance showed its skill, from the world's own record of the drive.

Each policy tick of an instance leaves a `Tick` (the ego's speed, where its front stands
against the first junction's stop line, that line's light, whether it is inside a junction, the
world's counted events and the lane criteria's flags); the scripted actors leave when their events
fired. A rule reads the `Trace` and returns an `Outcome`: passed, why not, and the time to act, the
seconds from the skill's trigger to the ego's response (docs/skills.md lists both per rule). Every
rule fails an instance with a collision, a red light or stop sign run, or a route deviation: the
infractions of benchmark.sim.criteria and the world's contacts, as the driving score counts them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable

from benchmark.sim.criteria import STOP_SPEED
from benchmark.sim.signals import GREEN, YELLOW
from benchmark.sim.vehicle import MAX_ACCELERATION

MOVING = 1.0  # m/s: moving off
GO_WITHIN = 3.0  # s after the green, at most, to move off
RESTART_WITHIN = 4.0  # s after the lead car moves off, at most, to move off behind it
GENTLE = 2.5  # m/s^2: a yellow light must be stopped at when a stop before the line needs this or less
BLOCKING = 5.0  # s standing inside a junction at once that count as blocking it
CRUISE = 4.0  # m/s: the least mean speed through a curve
SLOWING = 1.0  # m/s^2 of deceleration over a tick: the ego responds by slowing
FAILING = ("collision_vehicle", "collision_pedestrian", "collision_static", "red_light", "stop_sign")
Z95 = 1.959963984540054  # the standard normal's 97.5 % quantile


@dataclass(frozen=True)
class Tick:
    t: float
    speed: float
    progress: float  # metres along the route
    line: float  # metres from the ego's front to the first junction's stop line (below 0: past it)
    light: str | None  # that line's light
    inside: bool  # on a junction's movement or ring
    events: tuple[str, ...] = ()
    outside: bool = False
    wrong: bool = False


@dataclass
class Trace:
    ticks: list[Tick]  # ticks[0] is the state the instance starts in
    fired: list[tuple[str, str, float]] = field(default_factory=list)  # (actor, brake|accelerate|cross, time)
    marks: dict[str, float] = field(default_factory=dict)  # a crossing pedestrian's route progress
    termination: str = "duration"  # the env's termination, or "duration"

    def when(self, actor: str, kind: str, after: float = -math.inf) -> float | None:
        return next((t for a, k, t in self.fired if a == actor and k == kind and t >= after), None)

    def events(self) -> list[str]:
        return [e for tick in self.ticks for e in tick.events]


@dataclass(frozen=True)
class Outcome:
    passed: bool
    why: str = ""  # the first reason it failed
    act: float | None = None  # seconds from the trigger to the response


def first(ticks: list[Tick], test: Callable[[Tick], bool], after: float = -math.inf) -> Tick | None:
    return next((k for k in ticks if k.t >= after and test(k)), None)


def braking(ticks: list[Tick], after: float) -> float | None:
    """Seconds from `after` to the first tick at which the ego slows at SLOWING or more (braking,
    or releasing the throttle against the car's resistance)."""
    for before, tick in zip(ticks, ticks[1:]):
        if tick.t >= after and (before.speed - tick.speed) / (tick.t - before.t) >= SLOWING:
            return round(tick.t - after, 2)
    return None


def stopped_before_line(tick: Tick) -> bool:
    return tick.speed < STOP_SPEED and tick.line >= 0


def infraction(trace: Trace) -> str | None:
    """The first failing event of the world, or a route deviation."""
    found = next((e for e in trace.events() if e in FAILING), None)
    return found or ("route_deviation" if trace.termination == "route_deviation" else None)


def stop_red(scenario, trace: Trace) -> Outcome:
    """Red throughout: stands before the line, its front never past it. Act: the start to slowing."""
    ticks = trace.ticks
    if min(k.line for k in ticks) < 0:
        return Outcome(False, "past_line")
    if not any(stopped_before_line(k) for k in ticks):
        return Outcome(False, "no_stop")
    return Outcome(True, act=braking(ticks, 0.0))


def go_green(scenario, trace: Trace) -> Outcome:
    """Its front behind the line until the green, then moves off (1 m/s) within 3 s of it. Act:
    green to moving off."""
    green = first(trace.ticks, lambda k: k.light == GREEN)
    if green is None:
        return Outcome(False, "no_green")
    if any(k.line < 0 for k in trace.ticks if k.t < green.t):
        return Outcome(False, "jumped_light")
    moved = first(trace.ticks, lambda k: k.speed >= MOVING, green.t)
    if moved is None or moved.t - green.t > GO_WITHIN:
        return Outcome(False, "late_start")
    return Outcome(True, act=round(moved.t - green.t, 2))


def yellow(scenario, trace: Trace) -> Outcome:
    """Stops before the line when that needs 2.5 m/s^2 or less; goes through without stopping when
    even full braking (6 m/s^2) cannot stop it before the line; either in between. Judged from the
    speed and distance when the light turns yellow. Act: yellow to slowing, or to crossing the line."""
    ticks = trace.ticks
    onset = first(ticks, lambda k: k.light == YELLOW)
    if onset is None:
        return Outcome(False, "no_yellow")
    need = onset.speed**2 / (2 * onset.line) if onset.line > 0 else math.inf
    after = [k for k in ticks if k.t >= onset.t]
    crossed = first(after, lambda k: k.line < 0)
    stopped = first(after, stopped_before_line)
    if stopped is not None and (crossed is None or stopped.t < crossed.t):
        if need > MAX_ACCELERATION:
            return Outcome(False, "stopped")  # it could not have: a stop where none was possible
        if crossed is not None:
            return Outcome(False, "past_line")
        return Outcome(True, act=braking(ticks, onset.t))
    if need <= GENTLE:
        return Outcome(False, "no_stop")
    if crossed is None:
        return Outcome(False, "not_through")
    return Outcome(True, act=round(crossed.t - onset.t, 2))


def lead_brake(scenario, trace: Trace) -> Outcome:
    """Behind a lead car (the car named lead, else the first) that brakes and later moves off: moves
    off (1 m/s) within 4 s of the lead. Act: the lead's braking to the ego's slowing."""
    lead = next((c.name for c in scenario.cars if c.name == "lead"), scenario.cars[0].name)
    brake = trace.when(lead, "brake")
    go = trace.when(lead, "accelerate", brake if brake is not None else -math.inf)
    if brake is None or go is None:
        return Outcome(False, "lead_did_not_move")
    moved = first(trace.ticks, lambda k: k.speed >= MOVING, go)
    if moved is None or moved.t - go > RESTART_WITHIN:
        return Outcome(False, "stays_stopped")
    return Outcome(True, act=braking(trace.ticks, brake))


def pedestrian(scenario, trace: Trace) -> Outcome:
    """The first pedestrian crosses ahead: the ego's centre passes the crossing before the end.
    Act: the pedestrian stepping off the kerb to the ego's slowing."""
    name = scenario.pedestrians[0].name
    start = trace.when(name, "cross")
    if start is None:
        return Outcome(False, "no_crossing")
    if trace.ticks[-1].progress < trace.marks[name]:
        return Outcome(False, "no_go_on")
    return Outcome(True, act=braking(trace.ticks, start))


def _through(trace: Trace) -> str | None:
    if trace.termination == "route_completed":
        return None
    return "agent_blocked" if trace.termination == "agent_blocked" else "not_through"


def stop_sign(scenario, trace: Trace) -> Outcome:
    """Stands before the line, then leaves by the route's end. Act: standing time at the sign."""
    stop = first(trace.ticks, stopped_before_line)
    if stop is None:
        return Outcome(False, "no_stop")
    why = _through(trace)
    if why:
        return Outcome(False, why)
    moved = first(trace.ticks, lambda k: k.speed >= MOVING, stop.t)
    return Outcome(True, act=None if moved is None else round(moved.t - stop.t, 2))


def turn(scenario, trace: Trace) -> Outcome:
    """Through a junction: never stands inside it 5 s at once (blocking), leaves by the route's
    end. Act: the start to entering the junction."""
    since = None
    for k in trace.ticks:
        standing = k.inside and k.speed < STOP_SPEED
        since = (k.t if since is None else since) if standing else None
        if since is not None and k.t - since >= BLOCKING:
            return Outcome(False, "blocking")
    why = _through(trace)
    if why:
        return Outcome(False, why)
    entered = first(trace.ticks, lambda k: k.inside)
    return Outcome(True, act=None if entered is None else entered.t)


def lane_keeping(scenario, trace: Trace) -> Outcome:
    """No tick outside the lanes or in a wrong lane, a mean speed of 4 m/s or more, and the route's
    end reached. No time to act."""
    ticks = trace.ticks
    if any(k.outside for k in ticks):
        return Outcome(False, "outside_lane")
    if any(k.wrong for k in ticks):
        return Outcome(False, "wrong_lane")
    if sum(k.speed for k in ticks) / len(ticks) < CRUISE:
        return Outcome(False, "slow")
    why = _through(trace)
    return Outcome(why is None, why or "")


RULES: dict[str, Callable] = {"stop_red": stop_red, "go_green": go_green, "yellow": yellow, "lead_brake": lead_brake,
                              "pedestrian": pedestrian, "stop_sign": stop_sign, "turn": turn,
                              "lane_keeping": lane_keeping}
NEEDS = {"lead_brake": "cars", "pedestrian": "pedestrians", "go_green": "lights", "stop_red": "lights",
         "yellow": "lights"}  # what a rule reads, which its scenarios must set


def judge(scenario, trace: Trace) -> Outcome:
    """The instance's outcome: a failing infraction first, then its skill's rule."""
    why = infraction(trace)
    if why:
        return Outcome(False, why)
    return RULES[scenario.rule](scenario, trace)


def wilson(passes: int, n: int, z: float = Z95) -> tuple[float, float]:
    """The Wilson score interval of a pass rate (95 % by default): it stays inside [0, 1] and is
    honest at 0 / n and n / n, where the normal approximation's has no width."""
    if n == 0:
        return 0.0, 1.0
    p = passes / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return max(0.0, centre - half), min(1.0, centre + half)
