"""Lift-splat's geometry with oracle depth: each camera pixel, lifted through lift-splat's own K, M
and grid at the depth the renderer drew it at, lands in the BEV cell whose label is what the pixel
shows, on each profile's camera and lifting grid as MILE builds them.

If MILE's camera path cannot learn the BEV, this tells whether its geometry could: with a perfect
depth head, road pixels must fall on road cells and vehicle pixels on vehicle cells. A wrong sign
(a mirrored BEV), a transposed K or a grid origin one cell off must, and does, break it.

What is compared, per cell of the lifting grid, over a few frames with cars ahead:
- Road surface: the label's road, lane marking and light stop-line areas (the last two are painted
  on the road: a cell centre falling on a 0.15 m line makes a road cell a marking one), and the
  ground pixels whose class maps to road or marking (`BEV_OF_GROUND`). The label gives a cell the
  class at its centre, so the lifted cell takes the class of the pixel lifted nearest its centre.
- Vehicles: every pixel of a box's visible surface, at its depth. Every point of a box's surface
  lies over its footprint, so with the right geometry a vehicle pixel lands in a footprint cell
  whatever its height (keeping only the lower rows would leave the roof's cells unmatched; lifting
  whole footprints would not test the camera). A side face's pixels all land on the footprint's
  edge, in a cell the footprint may only clip, whose centre the label then calls road: so a cell
  is a vehicle one in the label where a footprint overlaps it at all (`touched_cells`), and in the
  lift where any vehicle pixel lands. With the labels' own centre rule ("centre") the vehicle IoU
  measures that discretisation instead: small 0.72, ci 0.53, paper 0.84 on these frames.
- Only the cells inside the camera's frustum and lift-splat's depth range (the cell centre's
  ground point projects into the image at a depth in [depth_min, depth_max]) that the camera sees
  (some pixel's surface point, from the renderer's own rays and depths, lies in the cell). A car's
  far end, hidden by its cabin, cars behind cars, the road behind them and, at ci and small, the
  far road between the image's rows (a row spans metres of ground there) are unseen: no depth can
  place them. `ious(...)["frustum"]` counts them as misses: it is what the camera can give at most.
"""

from __future__ import annotations

from dataclasses import replace
from functools import lru_cache

import numpy as np
import pytest

from benchmark.config import compose
from benchmark.models.lift_splat import LiftConfig, cell_index, lift_points
from benchmark.models.registry import build_model, model_config
from benchmark.profiles import Profile, profile_from
from benchmark.sensors.bev import (GREEN_LIGHT, LANE_MARKING, RED_LIGHT, ROAD, VEHICLE, YELLOW_LIGHT, BevConfig,
                                   BevRenderer)
from benchmark.sensors.bev import _boxes as bev_boxes
from benchmark.sensors.camera import CameraConfig, CameraRenderer, extrinsics, intrinsics, pixel_rays, project
from benchmark.sensors.camera.scene import LABEL_OBSTACLE, LABEL_PEDESTRIAN
from benchmark.sensors.frames import grid_centres, to_pixels, world_to_ego
from benchmark.sensors.ground import BEV_OF_GROUND
from benchmark.sim.env import UrbanDrivingEnv
from benchmark.sim.expert import Expert

PROFILES = ("ci", "small", "paper")
OTHER, ROAD_SURFACE, CAR = 0, 1, 2  # the classes compared
NAMES = {ROAD_SURFACE: "road", CAR: "vehicle"}
# Frames with cars ahead: (town, seed, expert steps after the reset).
SCENES = (("Town02", 0, 20), ("Town02", 2, 0), ("Town05", 4, 0), ("Town02", 1, 20))
THRESHOLD = 0.8
MIN_CAR_CELLS = 10  # seen vehicle cells over the scenes (ci 21, small 97, paper 65 when chosen)


@lru_cache(maxsize=None)
def geometry(profile: str) -> tuple[CameraConfig, LiftConfig, np.ndarray, np.ndarray, Profile]:
    """The profile's camera, MILE's lifting config and the K, M it builds its LiftSplat with
    (benchmark.models.registry), and the profile."""
    cfg = compose([f"profile={profile}", "model=mile"])
    prof = profile_from(cfg)
    camera = prof.sensors.camera
    return camera, model_config(cfg.model)[1].lift, intrinsics(camera), extrinsics(camera), prof


@lru_cache(maxsize=None)
def frames(profile: str) -> list[dict]:
    """Per scene: the renderer's image labels, depth and ground class, the BEV label on the
    lifting grid, the cells the vehicles' footprints overlap and the parked cars' label codes."""
    camera, lift, _, _, prof = geometry(profile)
    out = []
    for town, seed, steps in SCENES:
        env = UrbanDrivingEnv(town=town, weather="ClearNoon", route="random", seed=seed, world=prof.world)
        env.reset(seed=seed)
        expert = Expert()
        for _ in range(steps):
            env.step(expert(env.world))
        renderer = CameraRenderer(env.road_map, camera)
        buffers: dict = {}
        _, labels = renderer.render(env.world, labels=True, buffers=buffers)
        bev = BevRenderer(env.road_map, BevConfig(size=lift.grid, resolution=lift.resolution, behind=lift.behind))
        out.append({**buffers, "labels": labels, "bev": bev.render(env.world)["bev"],
                    "touched": touched_cells(lift, env.world),
                    "parked": {LABEL_OBSTACLE + i for i, o in enumerate(env.world.obstacles) if o.kind == "parked_car"}})
    return out


def touched_cells(lift: LiftConfig, world) -> np.ndarray:
    """(G * G,) bool: the cells that a vehicle's footprint (the BEV labels' boxes) overlaps at
    all, by the separating axis test of the cell's square and the footprint's rectangle."""
    centres = grid_centres(lift.grid, lift.resolution, lift.behind).reshape(-1, 2)
    half = lift.resolution / 2
    out = np.zeros(len(centres), bool)
    for cls, _, position, heading, length, width in bev_boxes(world):
        if cls != VEHICLE:
            continue
        rel = heading - world.ego.heading
        along, across = np.array([np.cos(rel), np.sin(rel)]), np.array([-np.sin(rel), np.cos(rel)])
        d = centres - world_to_ego(position, world.ego.position, world.ego.heading)
        apart = np.zeros(len(centres), bool)
        for axis in (np.array([1.0, 0.0]), np.array([0.0, 1.0]), along, across):
            reach = half * np.abs(axis).sum() + length / 2 * abs(along @ axis) + width / 2 * abs(across @ axis)
            apart |= np.abs(d @ axis) >= reach - 1e-9
        out |= ~apart
    return out


def pixel_classes(frame: dict) -> np.ndarray:
    """(H, W) compared class of what each pixel shows."""
    labels = frame["labels"]
    car = ((labels >= 1) & (labels < LABEL_PEDESTRIAN)) | np.isin(labels, list(frame["parked"]))
    ground = frame["ground"]
    road = (ground >= 0) & np.isin(BEV_OF_GROUND[np.maximum(ground, 0)], (ROAD, LANE_MARKING))
    return np.where(car, CAR, np.where(road, ROAD_SURFACE, OTHER))


def label_classes(frame: dict, rule: str) -> np.ndarray:
    """(G * G,) compared class of the label: at each cell's centre, or (`touch`) a vehicle
    wherever a footprint touches the cell."""
    bev = frame["bev"].reshape(-1)
    road = np.isin(bev, (ROAD, LANE_MARKING, GREEN_LIGHT, YELLOW_LIGHT, RED_LIGHT))
    car = (bev == VEHICLE) | (frame["touched"] if rule == "touch" else False)
    return np.where(car, CAR, np.where(road, ROAD_SURFACE, OTHER))


def lift_at_depth(lift: LiftConfig, K: np.ndarray, M: np.ndarray, depth: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(H, W) flat cell (-1 outside the grid or the depth range) of every pixel at its depth, and
    (H, W) its squared distance to that cell's centre in cells: lift_points at full resolution
    (stride 1, so at the pixels' centres), whose points are affine in the depth, at depths 1 and
    2, then cell_index and its grid convention."""
    ends = lift_points(replace(lift, depth_min=1.0, depth_max=2.0, depth_bins=2), K, M, depth.shape, 1)  # (2, H, W, 3)
    ok = (depth >= lift.depth_min) & (depth <= lift.depth_max)  # inf (the sky) is not
    points = ends[0] + (np.where(ok, depth, 1.0)[..., None] - 1.0) * (ends[1] - ends[0])
    row = lift.grid - (points[..., 0] + lift.behind) / lift.resolution  # cell_index's rows and columns, unfloored
    col = lift.grid / 2 - points[..., 1] / lift.resolution
    off_centre = (row % 1 - 0.5) ** 2 + (col % 1 - 0.5) ** 2
    return np.where(ok, cell_index(lift, points), -1), off_centre


def seen_cells(camera: CameraConfig, lift: LiftConfig, depth: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(G * G,) bool each: the cells in the frustum and depth range that some pixel's surface point lies
    in, by the renderer's own rays and the BEV label's grid convention (not lift-splat's code)."""
    g = lift.grid
    centres = grid_centres(g, lift.resolution, lift.behind).reshape(-1, 2)
    uv, z = project(np.c_[centres, np.zeros(len(centres))], camera, np.zeros(2), 0.0)
    h, w = camera.shape
    frustum = ((uv[:, 0] >= 0) & (uv[:, 0] < w) & (uv[:, 1] >= 0) & (uv[:, 1] < h)
               & (z >= lift.depth_min) & (z <= lift.depth_max))
    rays = pixel_rays(camera)  # unit, ego frame; the forward part is z_cam per metre along the ray
    ok = np.isfinite(depth) & (depth >= lift.depth_min) & (depth <= lift.depth_max)
    points = np.asarray(camera.position) + rays[ok] * (depth[ok] / rays[ok][:, 0])[:, None]
    col, row = np.floor(to_pixels(points[:, :2], g, lift.resolution, lift.behind)).astype(np.int64).T
    inside = (row >= 0) & (row < g) & (col >= 0) & (col < g)
    seen = np.zeros(g * g, bool)
    seen[row[inside] * g + col[inside]] = True
    return frustum & seen, frustum


def lifted_classes(cells: np.ndarray, off_centre: np.ndarray, classes: np.ndarray, n: int, rule: str) -> np.ndarray:
    """(n,) the class of the pixel lifted nearest each cell's centre (OTHER where none lands), as
    the label's is its class there; with `touch`, a vehicle wherever a vehicle pixel lands."""
    ok = np.nonzero(cells >= 0)[0]
    order = ok[np.lexsort((off_centre[ok], cells[ok]))]  # by cell, nearest the centre first
    first = np.r_[True, cells[order][1:] != cells[order][:-1]][:len(order)]
    out = np.full(n, OTHER)
    out[cells[order][first]] = classes[order][first]
    if rule == "touch":
        out[np.unique(cells[ok][classes[ok] == CAR])] = CAR
    return out


def ious(profile: str, rule: str = "touch", K: np.ndarray | None = None, M: np.ndarray | None = None,
         lift: LiftConfig | None = None) -> dict[str, dict[str, float]]:
    """{"seen": IoU per class over the seen frustum cells, "frustum": over all frustum cells},
    summed over the scenes, with lift-splat's K, M and grid (or the ones given, to break them)."""
    camera, lift0, K0, M0, _ = geometry(profile)
    K, M, lift = (K0 if K is None else K), (M0 if M is None else M), lift or lift0
    n = lift0.grid ** 2
    inter, union = {k: np.zeros(3) for k in ("seen", "frustum")}, {k: np.zeros(3) for k in ("seen", "frustum")}
    for frame in frames(profile):
        cells, off_centre = lift_at_depth(lift, K, M, frame["depth"])
        pred = lifted_classes(cells.reshape(-1), off_centre.reshape(-1), pixel_classes(frame).reshape(-1), n, rule)
        truth = label_classes(frame, rule)
        for key, region in zip(("seen", "frustum"), seen_cells(camera, lift0, frame["depth"])):
            for c in NAMES:
                inter[key][c] += ((pred == c) & (truth == c) & region).sum()
                union[key][c] += (((pred == c) | (truth == c)) & region).sum()
    return {key: {name: inter[key][c] / max(union[key][c], 1) for c, name in NAMES.items()} for key in inter}


@pytest.mark.parametrize("profile", PROFILES)
def test_the_model_lifts_with_this_geometry(profile):
    """The K, M, grid and stride here are those of MILE's own LiftSplat: its cells of the stride-8
    feature pixels at the depth bins are lift_points' and cell_index's with them; and the
    lifting grid covers the BEV labels' area."""
    camera, lift, K, M, prof = geometry(profile)
    splat = build_model(compose([f"profile={profile}", "model=mile"]).model, prof.sensors).encoder.splat
    assert splat.cfg == lift
    h, w = camera.shape
    points = lift_points(lift, K, M, (h // 8, w // 8), 8)[:, 0]  # every row has the same cells
    np.testing.assert_array_equal(splat.index.numpy(), cell_index(lift, points).reshape(-1))
    bev = prof.sensors.bev
    assert (lift.grid * lift.resolution, lift.behind) == pytest.approx((bev.size * bev.resolution, bev.behind))



def _cells_reached(profile: str, stride: int) -> int:
    camera, lift, K, M, _ = geometry(profile)
    h, w = camera.shape
    index = cell_index(lift, lift_points(lift, K, M, (h // stride, w // stride), stride)[:, 0])
    return len(np.unique(index[index >= 0]))


def test_at_small_stride_4_reaches_most_of_the_cells_the_papers_stride_8_does():
    """Each feature column is one ray: small's 208-pixel crop at stride 8 has 26 of them, and beyond
    about 12 m the cells between two rays get no feature; the paper's 832 pixels have 104."""
    paper, small8, small4 = _cells_reached("paper", 8), _cells_reached("small", 8), _cells_reached("small", 4)
    assert (paper, small8, small4) == (1176, 644, 1022)
    assert small8 < 0.6 * paper and small4 > 0.85 * paper
    cfg = compose(["profile=small", "model=mile", "model.encoder.feature_stride=4"])
    splat = build_model(cfg.model, profile_from(cfg).sensors).encoder.splat
    assert len(np.unique(splat.index[splat.valid].numpy())) == small4  # the model lifts at that stride

@pytest.mark.parametrize("profile", PROFILES)
def test_pixels_lifted_at_their_depth_land_on_their_label(profile):
    camera, lift, *_ = geometry(profile)
    cars = sum(int((seen_cells(camera, lift, f["depth"])[0] & (label_classes(f, "touch") == CAR)).sum())
               for f in frames(profile))
    assert cars >= MIN_CAR_CELLS, f"{profile}: {cars} vehicle cells in view in SCENES, too few to test: pick others"
    result = ious(profile)
    for name, value in result["seen"].items():
        assert value >= THRESHOLD, (f"{profile}: {name} IoU {value:.3f} over the seen frustum cells; all: {result}; "
                                    f"with the labels' centre rule: {ious(profile, 'centre')}")


@pytest.mark.parametrize("profile", PROFILES)
def test_a_broken_geometry_fails(profile):
    """A mirrored lateral axis, a transposed K and a grid origin one cell off (ahead, or to the
    side: the camera's mount) each drop a class below the threshold."""
    _, lift, K, M, _ = geometry(profile)
    mirrored, beside = M.copy(), M.copy()
    mirrored[1, :3] *= -1  # the camera's x maps to ego +y: left and right swapped
    beside[1, 3] += lift.resolution
    broken = {"mirrored": {"M": mirrored}, "transposed K": {"K": K.T.copy()},
              "origin one cell ahead": {"lift": replace(lift, behind=lift.behind + lift.resolution)},
              "origin one cell behind": {"lift": replace(lift, behind=lift.behind - lift.resolution)},
              "origin one cell to the side": {"M": beside}}
    for what, change in broken.items():
        result = ious(profile, **change)["seen"]
        assert min(result.values()) < THRESHOLD, f"{profile}, {what}: {result}"
