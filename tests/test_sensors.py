"""BEV labels against the camera, the route map, the lidar and the observation dict."""

import gymnasium as gym
import numpy as np
import pytest

from benchmark import ENV_ID
from benchmark.profiles import get_profile
from benchmark.sensors.bev import PEDESTRIAN, VEHICLE, BevConfig, BevRenderer, camera_view
from benchmark.sensors.camera import CameraConfig, CameraRenderer, project
from benchmark.sensors.frames import to_pixels, world_to_ego
from benchmark.sensors.lidar import Lidar, LidarConfig
from benchmark.sim.env import UrbanDrivingEnv
from benchmark.sim.expert import Expert


@pytest.fixture(scope="module")
def env():
    env = UrbanDrivingEnv(town="Town05", weather="ClearNoon", route=0, seed=1)
    env.reset(seed=1)
    expert = Expert()
    for _ in range(25):
        env.step(expert(env.world))
    return env


def cars_in_view(env, bev_cfg: BevConfig):
    ego = env.world.ego
    for car in env.world.cars:
        x, y = world_to_ego(car.position, ego.position, ego.heading)
        if 8 < x < 30 and abs(y) < 0.5 * x:
            yield car, (x, y)


def test_bev_and_camera_agree_on_vehicles(env):
    bev_cfg = BevConfig()
    bev = BevRenderer(env.road_map, bev_cfg).render(env.world)["bev"]
    cam_cfg = CameraConfig.at_resolution(300, 480)
    image, labels = CameraRenderer(env.road_map, cam_cfg).render(env.world, labels=True)
    checked = 0
    for car, xy in cars_in_view(env, bev_cfg):
        col, row = np.floor(to_pixels(np.array(xy), bev_cfg.size, bev_cfg.resolution, bev_cfg.behind)).astype(int)
        assert bev[row, col] == VEHICLE
        uv, depth = project(np.array([[*car.position, 0.75]]), cam_cfg, env.world.ego.position,
                            env.world.ego.heading)
        u, v = np.floor(uv[0]).astype(int)
        assert depth[0] > 0
        window = labels[max(v - 2, 0):v + 3, max(u - 2, 0):u + 3]
        # the car itself is there, or it is hidden behind something nearer
        assert car.id in window or (window != 0).all()
        checked += car.id in window
    assert checked >= 1, "no car ahead was visible in both views"


def test_pedestrians_and_instances(env):
    cfg = BevConfig()
    out = BevRenderer(env.road_map, cfg).render(env.world)
    assert (out["bev"] == PEDESTRIAN).any() or not env.world.crowd.people
    vehicle = out["bev"] == VEHICLE
    assert out["centre"].max() > 200 and vehicle.any()  # a Gaussian peak (sub-pixel centres stay below 255)
    # every instance pixel points at a centre whose heatmap is a peak
    rows, cols = np.nonzero(vehicle)
    target_r = np.clip(rows + out["offset"][0][vehicle], 0, cfg.size - 1)
    target_c = np.clip(cols + out["offset"][1][vehicle], 0, cfg.size - 1)
    assert np.median(out["centre"][target_r, target_c]) > 150


@pytest.mark.parametrize("profile", ["ci", "small", "paper"])
def test_camera_view_is_where_the_ground_projects_into_the_image(profile):
    """A BEV cell is in the camera's view exactly where its centre on the ground lies ahead of the
    camera and projects between the cropped image's first and last column (the released code's
    rule: rows below the image are kept); the ego's own cell and those behind are not."""
    sensors = get_profile(profile).sensors
    bev, camera = sensors.bev, sensors.camera
    view = camera_view(bev, camera)
    from benchmark.sensors.frames import grid_centres

    ground = grid_centres(bev.size, bev.resolution, bev.behind).reshape(-1, 2)
    points = np.concatenate([ground, np.zeros((len(ground), 1))], axis=1)
    uv, depth = project(points, camera, np.zeros(2), 0.0)
    expected = (depth > 0) & (uv[:, 0] >= 0) & (uv[:, 0] < camera.shape[1])
    assert np.array_equal(view.reshape(-1), expected)
    behind = (ground[:, 0] <= camera.position[0]).reshape(bev.size, bev.size)
    assert view[0, bev.size // 2] and behind.any() and not view[behind].any()  # far ahead seen, behind the camera not
    assert 0.5 < view.mean() < 0.75  # a 100-degree camera, cropped


def test_lidar_sees_the_car_ahead(env):
    lidar = Lidar(LidarConfig())
    points = lidar.points(env.world)
    ground = points[:, 2] < 0.2
    assert ground.mean() > 0.5 and (~ground).any()
    hist = lidar.histogram(points)
    assert hist.shape == (2, 64, 64) and hist[1].sum() == np.count_nonzero(
        (~ground) & (np.abs(points[:, 1]) < 16) & (points[:, 0] > -8) & (points[:, 0] < 24))


def test_observation_dict_from_the_profile():
    profile = get_profile("ci")
    env = gym.make(ENV_ID, town="Town01", route=0, seed=0, sensors=profile.sensors, world=profile.world)
    obs, _ = env.reset(seed=0)
    assert obs["image"].shape == (*profile.sensors.camera.shape, 3) and obs["image"].dtype == np.uint8
    assert obs["bev"].shape == (24, 24) and obs["lidar"].shape == (2, 16, 16)
    assert obs["route_map"].max() == 255  # the route is drawn
    assert env.observation_space.contains(obs)
