"""Pictures of what the sensors see.

python -m benchmark.render --town Town05 --weather WetSunset --seed 3 --out DIR [--route 0] [--steps 40]
writes camera.png, bev.png (paper Fig. 2 colours, the ego in black), route.png, lidar.png and
weathers.png (one scene under all eight weathers), after the expert has driven `steps` steps.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
from PIL import Image, ImageDraw

from benchmark.profiles import get_profile
from benchmark.sensors.bev import BevConfig, BevRenderer, colourise
from benchmark.sensors.camera import CameraConfig, CameraRenderer
from benchmark.sensors.frames import to_pixels
from benchmark.sensors.lidar import Lidar, LidarConfig
from benchmark.sensors.route_map import RouteMapConfig, route_map
from benchmark.sim.env import UrbanDrivingEnv
from benchmark.sim.expert import Expert
from benchmark.sim.town import TownError, available_towns, unknown
from benchmark.sim.weather import WEATHERS, get_weather


def ego_box(cfg: BevConfig, image: Image.Image, scale: int, length: float = 5.0, width: float = 2.0) -> None:
    corners = np.array([[1, 1], [1, -1], [-1, -1], [-1, 1]]) * [length / 2, width / 2]
    px = to_pixels(corners, cfg.size, cfg.resolution, cfg.behind) * scale
    ImageDraw.Draw(image).polygon([tuple(p) for p in px], fill=(0, 0, 0))


def lidar_picture(points: np.ndarray, cfg: LidarConfig, scale: int = 8) -> Image.Image:
    """Top view of the points, brighter with height, on black."""
    size = cfg.size * scale
    image = np.zeros((size, size, 3), np.uint8)
    px = np.floor(to_pixels(points[:, :2], cfg.size, cfg.resolution, cfg.behind) * scale).astype(int)
    inside = (px[:, 0] >= 0) & (px[:, 0] < size) & (px[:, 1] >= 0) & (px[:, 1] < size)
    level = np.clip(points[inside, 2] / 2.0, 0, 1)
    colour = np.stack([80 + 175 * level, 200 - 100 * level, 255 - 200 * level], axis=1).astype(np.uint8)
    image[px[inside, 1], px[inside, 0]] = colour
    return Image.fromarray(image)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m benchmark.render", description=__doc__.splitlines()[0])
    ap.add_argument("--town", default="Town05")
    ap.add_argument("--weather", default="ClearNoon")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--route", type=int, default=0)
    ap.add_argument("--steps", type=int, default=40, help="expert steps before the picture")
    ap.add_argument("--profile", default="paper", help="sensor sizes to draw at (default: the paper's)")
    ap.add_argument("--out", required=True)
    args = ap.parse_args(argv)
    try:
        if args.town not in available_towns():
            raise TownError(unknown("town", args.town, available_towns()))
        get_weather(args.weather)
        profile = get_profile(args.profile)
    except TownError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    env = UrbanDrivingEnv(town=args.town, weather=args.weather, route=args.route, seed=args.seed,
                          world=profile.world)
    env.reset(seed=args.seed)
    expert = Expert()
    for _ in range(args.steps):
        env.step(expert(env.world))
    world = env.world
    sensors = profile.sensors
    camera_cfg = sensors.camera or CameraConfig()
    camera = CameraRenderer(env.road_map, camera_cfg)
    Image.fromarray(camera.render(world)).save(out / "camera.png")

    bev_cfg = sensors.bev or BevConfig()
    scale = max(1, 384 // bev_cfg.size)
    bev = Image.fromarray(colourise(BevRenderer(env.road_map, bev_cfg).render(world)["bev"]))
    bev = bev.resize((bev_cfg.size * scale,) * 2, Image.NEAREST)
    ego_box(bev_cfg, bev, scale)
    bev.save(out / "bev.png")

    route_cfg = sensors.route or RouteMapConfig()
    route = route_map(route_cfg, env.plan.reference, env.progress, world.ego.position, world.ego.heading)
    Image.fromarray(route).resize((256, 256), Image.NEAREST).save(out / "route.png")

    lidar_cfg = sensors.lidar or LidarConfig()
    lidar_picture(Lidar(lidar_cfg).points(world), lidar_cfg).save(out / "lidar.png")

    tiles = []
    for name, weather in WEATHERS.items():
        world.weather = weather
        tile = Image.fromarray(camera.render(world))
        ImageDraw.Draw(tile).text((6, 4), f"{name} ({weather.split})", fill=(255, 255, 255))
        tiles.append(tile)
    w, h = tiles[0].size
    sheet = Image.new("RGB", (2 * w, 4 * h))
    for k, tile in enumerate(tiles):
        sheet.paste(tile, ((k % 2) * w, (k // 2) * h))
    sheet.save(out / "weathers.png")
    print(f"wrote camera.png, bev.png, route.png, lidar.png, weathers.png to {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
