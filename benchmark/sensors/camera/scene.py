"""What the camera draws besides the ground: label codes, view distances, the sizes of cars,
pedestrians, barriers and traffic lights (where each light stands, the two boxes a car is), the
kinds of box, a box's corners and the corner pairs of its screen bounds."""

from __future__ import annotations

import numpy as np

# Label codes of `render(world, labels=True)` (int32): 0 is sky or ground; a vehicle pixel holds
# the car's id (>= 1, the ego is not drawn); the others are a base plus an index.
LABEL_NONE = 0
LABEL_PEDESTRIAN = 1_000_000  # + pedestrian id (as the world's pedestrian collision actors)
LABEL_TRAFFIC_LIGHT = 2_000_000  # + index into traffic_light_poses(road_map), pole and head
LABEL_OBSTACLE = 3_000_000  # + index into world.obstacles (-1 - obstacle.id)

VIEW_DISTANCE = 80.0  # m: objects farther than this are not drawn
GROUND_DISTANCE = 120.0  # m: ground farther than this fades into the horizon haze
NEAR = 0.05  # m: nearest hit along a ray

CAR_HEIGHT = 1.5
PEDESTRIAN_SIZE = (0.5, 0.5, 1.8)
BARRIER_HEIGHT = 1.0
# Signal heads at twice a real signal's size (docs/deviations.md): at the small profile's
# resolution a 0.22 m lamp is about a pixel at 20 m. The pole is low enough that the red lamp
# stays in MILE's crop while the car waits at the stop line.
POLE_WIDTH, POLE_HEIGHT = 0.15, 2.4
HEAD_SIZE = (0.5, 0.7, 1.9)  # depth (along its facing), width, height; on top of the pole
LAMP_RADIUS = 0.25
LAMP_SPACING = 0.6
LIGHT_SETBACK = 1.5  # m from the incoming lanes' right edge, out onto the kerb strip

KIND_CAR, KIND_PEDESTRIAN, KIND_POLE, KIND_HEAD, KIND_BARRIER, KIND_CABIN = range(6)
BODY_HEIGHT = 0.95  # a car is a body box up to here and a shorter, narrower cabin box above
LIGHT_STATE = {"red": 0, "yellow": 1, "green": 2}
BOX_EDGES = (np.array([0, 1, 2, 3, 4, 5, 6, 7, 0, 1, 2, 3]), np.array([1, 2, 3, 0, 5, 6, 7, 4, 4, 5, 6, 7]))
CORNER_PAIRS = tuple(np.array(v) for v in zip(*[(i, j) for i in range(8) for j in range(i + 1, 8)]))


def traffic_light_poses(road_map) -> list[tuple[str, str, np.ndarray, float]]:
    """(junction, arm, position (2,), facing heading) of every signalised arm's light: on the kerb
    strip to the right of the incoming lanes at the stop line; `facing` is the direction the lamps
    face, out of the junction along the arm (towards the approaching traffic, which drives along -u)."""
    out = []
    for j, arms in road_map.arms.items():
        for nb, arm in arms.items():
            if arm.signal_group is None or arm.stop_line is None:
                continue
            right = np.array([-arm.u[1], arm.u[0]])  # right of the incoming direction -u
            out.append((j, nb, arm.stop_line[0] + LIGHT_SETBACK * right, float(np.arctan2(arm.u[1], arm.u[0]))))
    return out


def car_boxes(position, heading: float, length: float, width: float
              ) -> list[tuple[float, float, float, float, float, float, int]]:
    """The two boxes a car is drawn as, (centre x, centre y, half length, half width, z bottom,
    z top, kind), both along `heading`: the body (the full footprint, up to BODY_HEIGHT) and the
    cabin (from 0.6 m behind the front of the bonnet to 0.6 m before the rear, up to CAR_HEIGHT)."""
    x, y = float(position[0]), float(position[1])
    c, s = np.cos(heading), np.sin(heading)
    hx, hy = length / 2, width / 2
    front, back = hx - 0.3 * length, -hx + 0.12 * length  # cabin extent along the car
    mid, half = (front + back) / 2, (front - back) / 2
    return [(x, y, hx, hy, 0.0, BODY_HEIGHT, KIND_CAR),
            (x + mid * c, y + mid * s, half, hy - 0.08, BODY_HEIGHT, CAR_HEIGHT, KIND_CABIN)]


def box_corners(bx, by, cos, sin, hx, hy, z0, z1) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """x, y, z (m, 8) of the corners of m boxes (centre bx, by, yaw's cos and sin, half sizes hx,
    hy, z range z0 to z1, each (m,)): 0-3 at the bottom, 4-7 above them (BOX_EDGES' order)."""
    sx = np.array([1, 1, -1, -1, 1, 1, -1, -1], np.float64)
    sy = np.array([1, -1, -1, 1, 1, -1, -1, 1], np.float64)
    top = np.array([0, 0, 0, 0, 1, 1, 1, 1], bool)
    lx, ly = sx[None] * hx[:, None], sy[None] * hy[:, None]
    px = bx[:, None] + lx * cos[:, None] - ly * sin[:, None]
    py = by[:, None] + lx * sin[:, None] + ly * cos[:, None]
    pz = np.where(top[None], z1[:, None], z0[:, None])
    return px, py, pz
