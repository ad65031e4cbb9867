"""Training targets the baselines need that the shards do not store as such, derived from the
fields they do store (so the data set, and its digest, stay as collected).

- Ego motion: each frame's `route` holds the route's centreline at 2, 4, ..., 20 m past the
  ego's progress, in that frame's ego coordinates. Two consecutive frames see the same stretch of
  centreline, shifted by the distance driven (from the recorded speeds): a rigid 2-D fit of the
  one onto the other gives the motion between them exactly up to that distance's error, and
  chaining the fits gives each future frame's pose in the current frame (waypoints).
- Other vehicles' futures (LAV): `vehicles` holds the 8 nearest cars' positions and velocities;
  tracked from frame to frame by nearest neighbour around their constant-velocity prediction.
- Roach's reward, for the coach's value head: speed, position, rotation and action terms of
  `benchmark.metrics.step_reward` from the same fields.
"""

from __future__ import annotations

import torch

from benchmark import metrics
from benchmark.sim.env import N_ROUTE_POINTS
from benchmark.sim.vehicle import Car
from benchmark.sim.world import WorldConfig

ROUTE_SPACING = 2.0  # m between the env's route points (UrbanDrivingEnv.observe: 2, 4, ..., 20 m ahead)
FRAME_SECONDS = 1.0 / WorldConfig().policy_hz  # the data's rate (5 Hz in every profile)
TRACK_GATE = 1.5  # m: a car's next position must lie this close to its predicted one


def _interpolate(points: torch.Tensor, arcs: torch.Tensor) -> torch.Tensor:
    """points (N, P, 2) sampled every ROUTE_SPACING m from ROUTE_SPACING on; arcs (N, Q) -> (N, Q, 2)."""
    u = (arcs / ROUTE_SPACING - 1.0).clamp(0, points.shape[1] - 1)
    lo = u.floor().long().clamp(max=points.shape[1] - 2)
    frac = (u - lo)[..., None]
    a = points.gather(1, lo[..., None].expand(-1, -1, 2))
    b = points.gather(1, (lo + 1)[..., None].expand(-1, -1, 2))
    return a + frac * (b - a)


def relative_motion(route_a: torch.Tensor, route_b: torch.Tensor, speed_a: torch.Tensor, speed_b: torch.Tensor
                    ) -> torch.Tensor:
    """The pose (x, y, heading) of frame b in frame a, for consecutive frames a, b.

    route_* (N, P, 2) ego-frame route points, speed_* (N,) m/s -> (N, 3)."""
    distance = FRAME_SECONDS * (speed_a + speed_b) / 2  # (N,)
    arcs = ROUTE_SPACING * torch.arange(1, N_ROUTE_POINTS + 1, device=route_a.device)  # (P,)
    target_arcs = distance[:, None] + arcs  # (N, P): b's points along a's route
    # A point pair counts if it lies within a's span and a's route has not ended there (the env
    # repeats the end point past the end of the route).
    spacing = (route_a[:, 1:] - route_a[:, :-1]).norm(dim=-1)  # (N, P-1)
    span = ROUTE_SPACING * (1 + torch.cumprod((spacing > 0.5 * ROUTE_SPACING).float(), 1).sum(1))  # (N,)
    w = (target_arcs <= span[:, None]).float()  # (N, P)
    w[:, 0] = 1.0  # the nearest pair always counts (a straight line needs two points; a stop has one)
    w[:, 1] = torch.maximum(w[:, 1], (span >= 2 * ROUTE_SPACING).float())
    a = _interpolate(route_a, target_arcs)  # (N, P, 2) in frame a
    b = route_b
    wsum = w.sum(1, keepdim=True)
    ca = (w[..., None] * a).sum(1) / wsum  # (N, 2)
    cb = (w[..., None] * b).sum(1) / wsum
    da, db = a - ca[:, None], b - cb[:, None]
    dot = (w * (db * da).sum(-1)).sum(1)
    cross = (w * (db[..., 0] * da[..., 1] - db[..., 1] * da[..., 0])).sum(1)
    theta = torch.atan2(cross, dot)  # rotation taking b's axes to a's
    c, s = torch.cos(theta), torch.sin(theta)
    tx = ca[:, 0] - (c * cb[:, 0] - s * cb[:, 1])
    ty = ca[:, 1] - (s * cb[:, 0] + c * cb[:, 1])
    return torch.stack([tx, ty, theta], dim=-1)


def trajectory(route: torch.Tensor, speed: torch.Tensor) -> torch.Tensor:
    """Every frame's pose in the window's first frame: route (B, W, P, 2), speed (B, W, 1) -> (B, W, 3)."""
    B, W = route.shape[:2]
    route, speed = route.float(), speed.float()[..., 0]
    steps = relative_motion(route[:, :-1].flatten(0, 1), route[:, 1:].flatten(0, 1),
                            speed[:, :-1].flatten(), speed[:, 1:].flatten()).view(B, W - 1, 3)
    poses = [route.new_zeros(B, 3)]
    for k in range(W - 1):
        x, y, h = poses[-1].unbind(-1)
        dx, dy, dh = steps[:, k].unbind(-1)
        c, s = torch.cos(h), torch.sin(h)
        poses.append(torch.stack([x + c * dx - s * dy, y + s * dx + c * dy, h + dh], dim=-1))
    return torch.stack(poses, dim=1)  # (B, W, 3)


def in_frame(poses: torch.Tensor, frame: torch.Tensor) -> torch.Tensor:
    """Poses (..., 3) given in the window's frame, re-expressed in `frame` (..., 3) of the same window."""
    c, s = torch.cos(frame[..., 2:3]), torch.sin(frame[..., 2:3])
    d = poses[..., :2] - frame[..., :2]
    x = c * d[..., :1] + s * d[..., 1:]
    y = -s * d[..., :1] + c * d[..., 1:]
    return torch.cat([x, y, poses[..., 2:] - frame[..., 2:]], dim=-1)


def future_poses(route: torch.Tensor, speed: torch.Tensor, frames: int, count: int, stride: int) -> torch.Tensor:
    """The ego's poses `stride`, 2 `stride`, ... `count` x `stride` frames after each of the first
    `frames` frames, in that frame: route (B, W, P, 2), speed (B, W, 1) -> (B, frames, count, 3)."""
    if route.shape[1] < frames + count * stride:
        raise ValueError(f"a window of {route.shape[1]} frames has no {count * stride} future frames "
                         f"after its first {frames}")
    poses = trajectory(route, speed)  # (B, W, 3)
    current = torch.arange(frames, device=route.device)  # (F,)
    later = current[:, None] + stride * torch.arange(1, count + 1, device=route.device)  # (F, K)
    return in_frame(poses[:, later], poses[:, current][:, :, None])  # (B, F, K, 3)


def waypoints(batch: dict[str, torch.Tensor], frames: int, count: int, stride: int) -> torch.Tensor:
    """Waypoint targets of the first `frames` frames of a batch's windows: (B * frames, count, 2) metres, x forward, y left."""
    return future_poses(batch["route"], batch["speed"], frames, count, stride)[..., :2].flatten(0, 1)


def vehicle_futures(batch: dict[str, torch.Tensor], frames: int, count: int, stride: int
                    ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """The 8 nearest cars of each of the first `frames` frames and their tracked futures.

    -> (now (B*F, N, 4) position and velocity in the frame, futures (B*F, N, K, 2) in the same frame,
    valid (B*F, N, K) bool: the car was present and tracked up to that waypoint)."""
    vehicles = batch["vehicles"].float()  # (B, W, N, 4)
    B, W, N = vehicles.shape[:3]
    poses = trajectory(batch["route"], batch["speed"])  # (B, W, 3)
    present = vehicles[..., :2].norm(dim=-1) > 0.1  # (B, W, N): absent rows are zeros
    # Every frame's cars in the window's first frame (positions and velocities).
    c, s = torch.cos(poses[..., 2])[..., None], torch.sin(poses[..., 2])[..., None]  # (B, W, 1)
    px, py, vx, vy = vehicles.unbind(-1)
    world = torch.stack([poses[..., :1] + c * px - s * py, poses[..., 1:2] + s * px + c * py,
                         c * vx - s * vy, s * vx + c * vy], dim=-1)  # (B, W, N, 4)
    horizon = count * stride
    tracks = torch.zeros(B, frames, N, horizon, 2, device=vehicles.device)
    alive = torch.zeros(B, frames, N, horizon, dtype=torch.bool, device=vehicles.device)
    for f in range(frames):
        position, velocity = world[:, f, :, :2], world[:, f, :, 2:]
        ok = present[:, f]
        for k in range(horizon):
            t = f + k + 1
            predicted = position + FRAME_SECONDS * velocity  # (B, N, 2)
            d = (predicted[:, :, None] - world[:, t, None, :, :2]).norm(dim=-1)  # (B, N, N)
            d = d.masked_fill(~present[:, t, None, :], float("inf"))
            best, j = d.min(dim=-1)  # (B, N)
            ok = ok & (best < TRACK_GATE)
            nxt = world[:, t].gather(1, j[..., None].expand(-1, -1, 4))
            position, velocity = nxt[..., :2], nxt[..., 2:]
            tracks[:, f, :, k], alive[:, f, :, k] = position, ok
    frame = poses[:, :frames, None, None]  # (B, F, 1, 1, 3)
    pad = torch.zeros_like(tracks[..., :1])
    local = in_frame(torch.cat([tracks, pad], -1), frame)[..., :2]  # (B, F, N, H, 2)
    now = vehicles[:, :frames]  # (B, F, N, 4), already in each frame
    keep = torch.arange(stride - 1, horizon, stride, device=vehicles.device)
    return now.flatten(0, 1), local[:, :, :, keep].flatten(0, 1), alive[:, :, :, keep].flatten(0, 1)


def route_pose(route: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """The ego's lateral offset (m) and heading error (rad) to the route, from its first two points: (N, P, 2) -> (N,), (N,)."""
    p0, p1 = route[:, 0], route[:, 1]
    d = p1 - p0
    heading = torch.atan2(d[:, 1], d[:, 0])
    # Distance of the ego (the origin) from the line through p0 and p1.
    offset = (p0[:, 0] * d[:, 1] - p0[:, 1] * d[:, 0]) / d.norm(dim=-1).clamp(min=1e-6)
    return offset, heading


def roach_reward(batch: dict[str, torch.Tensor]) -> torch.Tensor:
    """Roach's reward of each transition of the windows: (B, W - 1), the terms taken on the state
    reached (frames 1 ..) as the env does after its step.

    The desired speed comes from the stored hazards: the light's stop-line distance and the
    nearest car in the ego's lane corridor ahead (pedestrians are not stored as positions: their
    term is left out). The action term compares consecutive recorded steering."""
    W = batch["speed"].shape[1]
    route = batch["route"][:, 1:].float().flatten(0, 1)  # (N, P, 2)
    speed = batch["speed"][:, 1:, 0].float().flatten()
    light = batch["light"][:, 1:].float().flatten(0, 1)  # (N, 3): flag, distance / 40, speed / 10
    cars = batch["vehicles"][:, 1:].float().flatten(0, 1)  # (N, 8, 4)
    ahead = (cars[..., 0] > 0) & (cars[..., 1].abs() < 1.5) & (cars[..., :2].norm(dim=-1) > 0.1)
    gap = torch.where(ahead, cars[..., 0] - Car.LENGTH, torch.full_like(cars[..., 0], float("inf"))).min(1).values
    desired = torch.full_like(speed, metrics.V_MAX)
    for distance, margin, on in ((gap, metrics.VEHICLE_MARGIN, gap <= metrics.VEHICLE_RANGE),
                                 (light[:, 1] * 40.0, metrics.LIGHT_MARGIN, light[:, 0] > 0.5)):
        limit = metrics.V_MAX * (distance - margin).clamp(0, metrics.SLOWDOWN_METRES) / metrics.SLOWDOWN_METRES
        desired = torch.where(on, torch.minimum(desired, limit), desired)
    offset, heading = route_pose(route)
    steer = batch["action"][..., 1].float()  # (B, W)
    changed = torch.cat([torch.zeros_like(steer[:, :1]), steer[:, 1:-1] - steer[:, :-2]], dim=1).abs() > 0.01
    reward = 1 - (speed - desired).abs() / metrics.V_MAX - offset.abs() / 2 - heading.abs()
    return reward.view(-1, W - 1) - 0.1 * changed.float()
