"""The boxes the camera draws above the ground, read from the world: cars (a body and a cabin box),
pedestrians, static obstacles (barriers, parked cars) and the town's traffic lights (a pole and a
head whose lamp follows the world's signals), with their label codes and colours."""

from __future__ import annotations

import numpy as np

from benchmark.sensors.camera.scene import (BARRIER_HEIGHT, HEAD_SIZE, KIND_BARRIER, KIND_HEAD, KIND_PEDESTRIAN,
                                            KIND_POLE, LABEL_OBSTACLE, LABEL_PEDESTRIAN, LABEL_TRAFFIC_LIGHT,
                                            LIGHT_STATE, PEDESTRIAN_SIZE, POLE_HEIGHT, POLE_WIDTH, VIEW_DISTANCE,
                                            car_boxes, traffic_light_poses)
from benchmark.sensors.camera.world_view import CameraWorld, EgoPose


class Actors:
    """Per frame, the boxes near enough to the ego (`boxes`); the lights' poses are the town's."""

    def __init__(self, road_map) -> None:
        self.light_poses = poses = traffic_light_poses(road_map)
        self.light_pos = np.array([p[2] for p in poses]).reshape(len(poses), 2)
        d, wd, ht = HEAD_SIZE  # half sizes and z range of a light's two boxes
        self.pole = np.array([POLE_WIDTH / 2, POLE_WIDTH / 2, 0.0, POLE_HEIGHT])
        self.head = np.array([d / 2, wd / 2, POLE_HEIGHT, POLE_HEIGHT + ht])

    def boxes(self, world: CameraWorld, pose: EgoPose) -> dict[str, np.ndarray] | None:
        """The boxes near enough (M of them), None if there are none: world position x, y (M,),
        yaw, half sizes hx, hy, z range z0, z1, kind (KIND_*), label (LABEL_* code), colour (M, 3),
        extra (a pedestrian's id, a light head's lit lamp); in the ego frame, centre bx, by and the
        yaw's cos and sin."""
        b = self._gather(world, pose.x, pose.y)
        if b is None:
            return None
        c, s = pose.cos, pose.sin
        rx, ry = b["x"] - pose.x, b["y"] - pose.y
        b["bx"], b["by"] = rx * c + ry * s, -rx * s + ry * c
        yaw = b["yaw"] - pose.heading
        b["cos"], b["sin"] = np.cos(yaw), np.sin(yaw)
        return b

    def _gather(self, world: CameraWorld, ex: float, ey: float) -> dict[str, np.ndarray] | None:
        rows = []  # x, y, yaw, hx, hy, z0, z1, kind, label, r, g, b, extra
        lim2 = (VIEW_DISTANCE + 5.0) ** 2
        for car in world.cars:
            x, y = car.position
            if (x - ex) ** 2 + (y - ey) ** 2 > lim2:
                continue
            r, g, b = car.color
            for bx, by, hx, hy, z0, z1, kind in car_boxes(car.position, car.heading, car.LENGTH, car.WIDTH):
                rows.append((bx, by, car.heading, hx, hy, z0, z1, kind, car.id, r / 255, g / 255, b / 255, 0))
        for p in world.crowd.people:
            x, y = p.position
            if (x - ex) ** 2 + (y - ey) ** 2 > lim2:
                continue
            rows.append((x, y, 0.0, PEDESTRIAN_SIZE[0] / 2, PEDESTRIAN_SIZE[1] / 2, 0.0, PEDESTRIAN_SIZE[2], KIND_PEDESTRIAN,
                         LABEL_PEDESTRIAN + p.id, 0, 0, 0, p.id))
        for i, o in enumerate(world.obstacles):
            x, y = o.position
            if (x - ex) ** 2 + (y - ey) ** 2 > lim2:
                continue
            if o.kind == "barrier":
                rows.append((x, y, o.heading, o.length / 2, o.width / 2, 0.0, BARRIER_HEIGHT, KIND_BARRIER,
                             LABEL_OBSTACLE + i, 0.9, 0.4, 0.05, 0))
            else:
                for bx, by, hx, hy, z0, z1, kind in car_boxes(o.position, o.heading, o.length, o.width):
                    rows.append((bx, by, o.heading, hx, hy, z0, z1, kind, LABEL_OBSTACLE + i, 0.45, 0.47, 0.50, 0))
        if len(self.light_pos):
            d2 = ((self.light_pos - (ex, ey)) ** 2).sum(axis=1)
            signals, hp, hh = world.signals, self.pole, self.head
            for k in np.nonzero(d2 < lim2)[0]:
                j, nb, (x, y), yaw = self.light_poses[k]
                code = LIGHT_STATE.get(signals.state(j, nb) if signals is not None else None, -1)
                code_k = LABEL_TRAFFIC_LIGHT + int(k)
                rows.append((x, y, yaw, hp[0], hp[1], hp[2], hp[3], KIND_POLE, code_k, 0.28, 0.28, 0.30, 0))
                rows.append((x, y, yaw, hh[0], hh[1], hh[2], hh[3], KIND_HEAD, code_k, 0.12, 0.12, 0.11, code))
        if not rows:
            return None
        a = np.array(rows, np.float64)
        return {"x": a[:, 0], "y": a[:, 1], "yaw": a[:, 2], "hx": a[:, 3], "hy": a[:, 4], "z0": a[:, 5],
                "z1": a[:, 6], "kind": a[:, 7].astype(np.int64), "label": a[:, 8].astype(np.int64),
                "colour": a[:, 9:12].astype(np.float32), "extra": a[:, 12].astype(np.int64)}
