"""The front camera: geometry (K, M, where boxes land), determinism, weathers, traffic light lamps."""

from __future__ import annotations

from types import SimpleNamespace as NS

import numpy as np
import pytest

from benchmark.sensors.camera import (CameraConfig, CameraRenderer, car_boxes, extrinsics, intrinsics, pixel_rays,
                                      project, traffic_light_poses)
from benchmark.sensors.camera.scene import (HEAD_SIZE, LABEL_PEDESTRIAN, LABEL_TRAFFIC_LIGHT, LAMP_SPACING,
                                            PEDESTRIAN_SIZE, POLE_HEIGHT)
from benchmark.sensors.ground import Ground, ground_of
from benchmark.sim.env import UrbanDrivingEnv, road_map_of
from benchmark.sim.weather import TEST_WEATHERS, TRAIN_WEATHERS, WEATHERS

SMALL = CameraConfig.at_resolution(150, 240)


@pytest.fixture(scope="module")
def town05():
    return road_map_of("Town05")


@pytest.fixture(scope="module")
def env():
    e = UrbanDrivingEnv(town="Town05", weather="ClearNoon", route=0, seed=3,
                        world={"radius": 40.0, "traffic_scale": 0.5})
    e.reset()
    for _ in range(5):
        e.step(np.array([0.3, 0.0]))
    return e


def fake_world(ego_position, heading, cars=(), people=(), signals=None, weather="ClearNoon", time=0.0):
    """What the camera reads of a world (`CameraWorld`), its clock at 10 Hz."""
    return NS(ego=NS(position=np.asarray(ego_position, float), heading=heading), cars=list(cars),
              crowd=NS(people=list(people)), obstacles=[], signals=signals, weather=WEATHERS[weather], seed=0,
              time=time, ticks=int(round(time * 10)))


def box_corners(x, y, yaw, hx, hy, z0, z1) -> np.ndarray:
    c, s = np.cos(yaw), np.sin(yaw)
    return np.array([(x + sx * hx * c - sy * hy * s, y + sx * hx * s + sy * hy * c, z)
                     for sx in (-1, 1) for sy in (-1, 1) for z in (z0, z1)])


def test_config_shapes_and_intrinsics():
    cfg = CameraConfig()
    assert cfg.shape == (320, 832)
    assert SMALL.crop == (16, 34, 224, 114) and SMALL.shape == (80, 208)
    k = intrinsics(cfg)
    f = 480 / np.tan(np.radians(50))
    np.testing.assert_allclose(k, [[f, 0, 480 - 64], [0, f, 300 - 138], [0, 0, 1]])
    m = extrinsics(cfg)
    np.testing.assert_allclose(m[:3, 3], (-1.5, 0.0, 2.0))
    np.testing.assert_allclose(m[:3, :3] @ [0, 0, 1], [1, 0, 0])  # optical axis = ego forward
    np.testing.assert_allclose(m[:3, :3] @ [1, 0, 0], [0, -1, 0])  # image right = ego right
    np.testing.assert_allclose(m[:3, :3] @ [0, 1, 0], [0, 0, -1])  # image down = ego down


@pytest.mark.parametrize("cfg", [CameraConfig(), SMALL])
def test_ground_point_round_trip(cfg):
    """World ground point -> pixel (K, M, ego pose) -> pixel ray (K^-1, M) -> back on the ground."""
    position, heading = np.array([12.0, -7.0]), 0.7
    rng = np.random.default_rng(0)
    fwd = rng.uniform(6, 60, 20)
    lat = rng.uniform(-0.5, 0.5, 20) * fwd
    c, s = np.cos(heading), np.sin(heading)
    pts = np.stack([position[0] + fwd * c - lat * s, position[1] + fwd * s + lat * c, np.zeros(20)], axis=1)
    uv, depth = project(pts, cfg, position, heading)
    assert (depth > 0).all()
    k, m = intrinsics(cfg), extrinsics(cfg)
    rays_cam = np.linalg.inv(k) @ np.stack([uv[:, 0], uv[:, 1], np.ones(20)])
    d = m[:3, :3] @ rays_cam  # (3, n) ego frame
    t = -m[2, 3] / d[2]
    ego_pts = m[:3, 3:4] + d * t
    world_x = position[0] + ego_pts[0] * c - ego_pts[1] * s
    world_y = position[1] + ego_pts[0] * s + ego_pts[1] * c
    np.testing.assert_allclose(np.stack([world_x, world_y], axis=1), pts[:, :2], atol=1e-9)
    # The renderer's per-pixel rays are K^-1 M through the pixel centres.
    rays = pixel_rays(cfg)
    v, u = 7, 11
    want = m[:3, :3] @ np.linalg.inv(k) @ [u + 0.5, v + 0.5, 1.0]
    np.testing.assert_allclose(rays[v, u], want / np.linalg.norm(want), atol=1e-12)


@pytest.mark.parametrize("cfg", [CameraConfig(), SMALL])
def test_boxes_land_where_k_and_m_project_them(town05, cfg):
    """A car and a pedestrian: the bounding box of their label pixels is the bounding box of their
    projected corners (pixels whose centres fall inside), to a pixel; the nearer one occludes."""
    cam = CameraRenderer(town05, cfg)
    ego_pos, heading = np.array([40.0, 121.25]), 0.1
    car = NS(position=np.array([55.0, 118.0]), heading=0.5, LENGTH=5.0, WIDTH=2.0, color=(200, 40, 40), id=7)
    ped = NS(position=np.array([52.0, 126.0]), id=3)
    world = fake_world(ego_pos, heading, cars=[car], people=[ped])
    img, labels = cam.render(world, labels=True)
    assert img.shape == cfg.shape + (3,) and img.dtype == np.uint8
    assert labels.shape == cfg.shape and labels.dtype == np.int32
    hx, hy, hz = (v / 2 for v in PEDESTRIAN_SIZE)
    targets = {7: np.concatenate([box_corners(x, y, car.heading, a, b, z0, z1)
                                  for x, y, a, b, z0, z1, _ in car_boxes(car.position, car.heading, 5.0, 2.0)]),
               LABEL_PEDESTRIAN + 3: box_corners(*ped.position, 0.0, hx, hy, 0.0, 2 * hz)}
    for code, corners in targets.items():
        uv, depth = project(corners, cfg, ego_pos, heading)
        assert (depth > 0).all()
        want = np.array([np.ceil(uv[:, 0].min() - 0.5), np.floor(uv[:, 0].max() - 0.5),
                         np.ceil(uv[:, 1].min() - 0.5), np.floor(uv[:, 1].max() - 0.5)])
        rows, cols = np.nonzero(labels == code)
        got = np.array([cols.min(), cols.max(), rows.min(), rows.max()])
        assert np.abs(got - want).max() <= 1, (code, got, want)
    # Where nothing stands the label is 0 (sky at the top row, ground at the bottom row).
    assert labels[0, 0] == 0 and labels[-1, 0] == 0


def test_occlusion_by_depth(town05):
    """Two cars on one line of sight: only the nearer one's id is seen where they overlap; a
    pedestrian before the near car hides it, whatever the order of the lists."""
    cam = CameraRenderer(town05, SMALL)
    near = NS(position=np.array([52.0, 121.25]), heading=0.0, LENGTH=5.0, WIDTH=2.0, color=(200, 200, 200), id=1)
    far = NS(position=np.array([62.0, 121.25]), heading=0.0, LENGTH=5.0, WIDTH=2.0, color=(200, 40, 40), id=2)
    ped = NS(position=np.array([47.0, 121.25]), id=4)
    ego = np.array([40.0, 121.25])
    for cars in ([near, far], [far, near]):
        _, labels = cam.render(fake_world(ego, 0.0, cars=cars, people=[ped]), labels=True)
        assert (labels == 1).sum() > 0
        uv, _ = project(np.array([[52.0, 122.0, 0.5], [47.0, 121.25, 1.0]]), SMALL, ego, 0.0)
        (u1, v1), (u2, v2) = np.floor(uv).astype(int)
        assert labels[v1, u1] == 1
        assert labels[v2, u2] == LABEL_PEDESTRIAN + 4
        rows, cols = np.nonzero(labels == 2)
        if len(rows):  # the far car may peek out above the near one's roof, never through it
            assert rows.max() < np.nonzero(labels == 1)[0].min() + 1


def test_depth_and_ground_buffers(env, town05):
    """`render(..., buffers=...)` leaves the image and label bytes as they are, and gives each
    pixel's depth along the optical axis: a car's rear face at its distance, the ground at the
    point where the pixel's ray meets it (z = 0), the sky at inf; and the ground's class only where
    the ground is seen."""
    cam = CameraRenderer(town05, SMALL)
    plain, plain_labels = cam.render(env.world, labels=True)
    buffers: dict = {}
    img, labels = cam.render(env.world, labels=True, buffers=buffers)
    assert img.tobytes() == plain.tobytes() and labels.tobytes() == plain_labels.tobytes()
    car = NS(position=np.array([55.0, 121.25]), heading=0.0, LENGTH=5.0, WIDTH=2.0, color=(200, 40, 40), id=1)
    _, labels = cam.render(fake_world([40.0, 121.25], 0.0, cars=[car]), labels=True, buffers=buffers)
    depth, ground = buffers["depth"], buffers["ground"]
    assert depth.shape == ground.shape == SMALL.shape
    rear = 15.0 - 2.5 - SMALL.position[0]  # the rear face's forward distance from the camera
    assert np.median(depth[labels == 1]) == pytest.approx(rear, abs=0.05)
    assert (ground[labels == 1] == -1).all() and np.isinf(depth[0]).all() and (ground[0] == -1).all()
    seen = ground >= 0
    rays = pixel_rays(SMALL)[seen]
    height = SMALL.position[2] + rays[:, 2] * depth[seen] / rays[:, 0]
    np.testing.assert_allclose(height, 0.0, atol=1e-3)


def test_ground_raster_classes(town05):
    g = ground_of(road_map_of("Town05"))
    assert g.resolution == pytest.approx(0.1)
    # The ego's starting lane is road; far from every street is grass; junction centres are road.
    lane = next(iter(town05.lanes.values()))
    assert g.classes_at(*lane.position(lane.length / 2, 1.0)) in (Ground.ROAD, Ground.LANE_DASHED)
    assert g.classes_at(75.0, 60.0) == Ground.OFFROAD
    centre = np.array(town05.town.junctions["G2"].pos)
    assert g.classes_at(*centre) == Ground.ROAD
    assert set(np.unique(g.crop(*(centre - 40), *(centre + 40))).tolist()) >= {int(c) for c in Ground}
    assert g.classes_at(np.array([-1e4, 1e4]), np.array([0.0, 0.0])).tolist() == [0, 0]


def test_real_world_is_deterministic(env, town05):
    world = env.world
    a = CameraRenderer(town05, SMALL).render(world)
    b = CameraRenderer(town05, SMALL).render(world)
    img, labels = CameraRenderer(town05, SMALL).render(world, labels=True)
    assert a.tobytes() == b.tobytes() == img.tobytes()
    cars_seen = {int(x) for x in np.unique(labels) if 0 < x < LABEL_PEDESTRIAN}
    assert cars_seen <= {c.id for c in world.cars}
    # The road ahead is visible: the bottom centre of the image is road-grey, not green.
    r, g, b_ = img[-10:, 90:120].reshape(-1, 3).mean(axis=0)
    assert abs(r - g) < 15 and abs(g - b_) < 15


def test_weathers_look_different(env, town05):
    cam = CameraRenderer(town05, SMALL)
    world = env.world
    original = world.weather
    imgs = {}
    try:
        for name in TRAIN_WEATHERS + TEST_WEATHERS:
            world.weather = WEATHERS[name]
            imgs[name] = cam.render(world).astype(np.float64)
    finally:
        world.weather = original
    mean = {k: v.reshape(-1, 3).mean(axis=0) for k, v in imgs.items()}
    for a in TRAIN_WEATHERS:
        for b in TEST_WEATHERS:  # whole images, and the ground (ClearSunset and WetSunset share a sky)
            assert np.abs(imgs[a] - imgs[b]).mean() > 2.5, (a, b)
            assert np.abs(imgs[a][40:] - imgs[b][40:]).mean() > 5.0, (a, b)
    train = np.mean([mean[k] for k in TRAIN_WEATHERS], axis=0)
    test = np.mean([mean[k] for k in TEST_WEATHERS], axis=0)
    assert np.linalg.norm(train - test) > 8.0
    # Sunsets are warm, noons blue-skied, rain greyer and darker.
    assert mean["ClearSunset"][0] > mean["ClearSunset"][2] + 20
    assert mean["ClearNoon"][2] > mean["ClearNoon"][0] + 20
    assert mean["HardRainNoon"].mean() < mean["ClearNoon"].mean() - 10


class FixedSignals:
    def __init__(self, state):
        self.value = state

    def state(self, junction, arm):
        return self.value


def test_traffic_light_lamp_follows_the_signal(env, town05):
    poses = traffic_light_poses(town05)
    assert len(poses) == sum(a.signal_group is not None for arms in town05.arms.values() for a in arms.values())
    k, (j, nb, pos, facing) = 0, poses[0]
    u = np.array([np.cos(facing), np.sin(facing)])  # the lamps face the approaching traffic
    right = np.array([-u[1], u[0]])
    ego = pos + 15.0 * u - 3.3 * right  # in the kerb lane, 15 m before the light
    cfg = CameraConfig()
    cam = CameraRenderer(town05, cfg)
    zc = POLE_HEIGHT + HEAD_SIZE[2] / 2
    lamps = np.array([[*(pos + u * HEAD_SIZE[0] / 2), zc + (1 - i) * LAMP_SPACING] for i in range(3)])
    uv, _ = project(lamps, cfg, ego, facing + np.pi)
    cols, rows = np.floor(uv).astype(int).T
    seen = {}
    for state in ("red", "yellow", "green"):
        img, labels = cam.render(fake_world(ego, facing + np.pi, signals=FixedSignals(state)), labels=True)
        assert (labels[rows, cols] == LABEL_TRAFFIC_LIGHT + k).all()
        seen[state] = img[rows, cols].astype(int)  # (3 lamps, rgb)
    red, yellow, green = seen["red"], seen["yellow"], seen["green"]
    assert red[0, 0] > 200 and red[0, 1] < 80 and red[2].max() < 80
    assert yellow[1, 0] > 200 and yellow[1, 1] > 150 and yellow[1, 2] < 100 and yellow[0].max() < 80
    assert green[2, 1] > 200 and green[2, 0] < 100 and green[0].max() < 80
    # The real signals: the lamp lit follows world.signals at two times with different states.
    signals = env.world.signals
    plan = signals.plans[j]
    states = {}
    for t in np.arange(0, plan.cycle, 1.0):
        signals.time = float(t)
        states.setdefault(signals.state(j, nb), float(t))
    try:
        for state, t in states.items():
            signals.time = t
            img = cam.render(fake_world(ego, facing + np.pi, signals=signals, time=t))
            lit = int(np.argmax(img[rows, cols].astype(int).sum(axis=1)))
            assert lit == {"red": 0, "yellow": 1, "green": 2}[state]
    finally:
        signals.time = env.world.time


def test_low_resolution_loses_small_lights(town05):
    """The light head is a few pixels at 80 x 208 and gone at 40 x 104 from 40 m."""
    j, nb, pos, facing = traffic_light_poses(town05)[0]
    u = np.array([np.cos(facing), np.sin(facing)])
    right = np.array([-u[1], u[0]])
    ego = pos + 40.0 * u - 3.3 * right
    sizes = []
    for cfg in (CameraConfig(), CameraConfig.at_resolution(75, 120)):
        _, labels = CameraRenderer(town05, cfg).render(fake_world(ego, facing + np.pi, signals=FixedSignals("red")),
                                                       labels=True)
        sizes.append(int((labels == LABEL_TRAFFIC_LIGHT).sum()))
    assert sizes[0] > 20 and sizes[1] < 6


def test_a_new_resolution_brings_the_papers_crop_along():
    """The sensors configs derive the crop from height and width (Table 4's variants set only those)."""
    from omegaconf import OmegaConf

    from benchmark.config import compose
    from benchmark.profiles import profile_from

    for overrides, crop in (([], (8, 17, 112, 57)), (["sensors.camera.height=150", "sensors.camera.width=240"], SMALL.crop),
                            (["sensors.camera.height=600", "sensors.camera.width=960"], CameraConfig().crop)):
        cfg = compose(["profile=ci", *overrides])
        assert tuple(OmegaConf.to_container(cfg, resolve=True)["sensors"]["camera"]["crop"]) == crop
        assert profile_from(cfg).sensors.camera == CameraConfig.at_resolution(cfg.sensors.camera.height,
                                                                               cfg.sensors.camera.width)
