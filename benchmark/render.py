"""Pictures of what the sensors see.

python -m benchmark.render --town Town05 --weather WetSunset --seed 3 --out DIR [--route 0] [--steps 40]
writes town.png (the whole town from above, each route in its colour), camera.png, bev.png (paper
Fig. 2 colours, the ego in black), route.png, lidar.png and weathers.png (one scene under all eight
weathers), after the expert has driven `steps` steps. --town takes a name or a town file.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
from PIL import Image, ImageDraw

from benchmark.cli import add_profile, add_town, add_weather
from benchmark.profiles import get_profile
from benchmark.sensors.bev import BevConfig, BevRenderer, colourise, ego_box
from benchmark.sensors.camera import CameraConfig, CameraRenderer
from benchmark.sensors.frames import to_pixels
from benchmark.sensors.lidar import Lidar, LidarConfig
from benchmark.sensors.route_map import RouteMapConfig, route_map
from benchmark.sim.env import UrbanDrivingEnv, road_map_of
from benchmark.sim.expert import Expert
from benchmark.sim.routes import plan_route
from benchmark.sim.town import TownError
from benchmark.sim.weather import WEATHERS, get_weather


ROUTE_COLOURS = [(220, 60, 60), (40, 120, 220), (230, 160, 20), (40, 170, 90), (160, 70, 200),
                 (0, 170, 190), (200, 90, 140), (120, 120, 30), (90, 90, 90), (240, 110, 60)]


def town_picture(road_map, size: int = 900, margin: float = 20.0) -> Image.Image:
    """The whole town from above: every lane (grey), sidewalks (light), junction names, each route's
    centreline in its own colour with its name at its start."""
    points = np.concatenate([lane.points for lane in road_map.lanes.values()])
    low, high = points.min(axis=0) - margin, points.max(axis=0) + margin
    scale = size / float((high - low).max())

    def px(xy: np.ndarray) -> list[tuple[float, float]]:
        xy = np.atleast_2d(xy)
        return [((x - low[0]) * scale, (high[1] - y) * scale) for x, y in xy]  # north up

    image = Image.new("RGB", (int((high - low)[0] * scale), int((high - low)[1] * scale)), (250, 250, 247))
    draw = ImageDraw.Draw(image)
    for walk in road_map.walkways:
        draw.line(px(walk.points), fill=(215, 215, 205), width=max(1, int(2.0 * scale)))
    for lane in road_map.lanes.values():
        draw.line(px(lane.points), fill=(150, 150, 150), width=max(1, int(lane.width * scale)))
    for k, route in enumerate(road_map.town.routes):
        plan = plan_route(road_map, route)
        colour = ROUTE_COLOURS[k % len(ROUTE_COLOURS)]
        draw.line(px(plan.reference.points), fill=colour, width=max(2, int(0.8 * scale)))
        draw.text(px(plan.reference.points[0])[0], f"{k}: {route.name}", fill=colour)
    for name, junction in road_map.town.junctions.items():
        draw.text(px(np.array(junction.pos))[0], name, fill=(0, 0, 0))
    return image


def lidar_picture(points: np.ndarray, cfg: LidarConfig, px_per_m: int = 8) -> Image.Image:
    """Top view of every point within the lidar's range, brighter with height, on black, and the
    outline of the histogram grid that the models read (it ends `size x resolution - behind`
    metres ahead: cars beyond it are in the points, not in the grid)."""
    extent = 2 * cfg.range
    size = int(extent * px_per_m)
    image = np.zeros((size, size, 3), np.uint8)
    px = np.floor(to_pixels(points[:, :2], size, 1.0 / px_per_m, cfg.range)).astype(int)
    inside = (px[:, 0] >= 0) & (px[:, 0] < size) & (px[:, 1] >= 0) & (px[:, 1] < size)
    level = np.clip(points[inside, 2] / 2.0, 0, 1)
    colour = np.stack([80 + 175 * level, 200 - 100 * level, 255 - 200 * level], axis=1).astype(np.uint8)
    for dy in (0, 1):  # 2 x 2 pixels a point
        for dx in (0, 1):
            image[np.minimum(px[inside, 1] + dy, size - 1), np.minimum(px[inside, 0] + dx, size - 1)] = colour
    picture = Image.fromarray(image)
    half = cfg.size * cfg.resolution / 2
    corners = np.array([[cfg.size * cfg.resolution - cfg.behind, half], [-cfg.behind, -half]])
    (x0, y0), (x1, y1) = to_pixels(corners, size, 1.0 / px_per_m, cfg.range)
    ImageDraw.Draw(picture).rectangle([x0, y0, x1, y1], outline=(90, 90, 90))
    return picture


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m benchmark.render", description=__doc__.splitlines()[0])
    add_town(ap)
    add_weather(ap, "ClearNoon")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--route", type=int, default=0)
    ap.add_argument("--steps", type=int, default=40, help="expert steps before the picture")
    add_profile(ap, "paper", "the sensor sizes to draw at")
    ap.add_argument("--out", required=True)
    args = ap.parse_args(argv)
    try:
        road_map_of(args.town)  # a name or a town file, checked whole
        get_weather(args.weather)
        profile = get_profile(args.profile)
    except TownError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    town_picture(road_map_of(args.town)).save(out / "town.png")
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
    print(f"wrote town.png, camera.png, bev.png, route.png, lidar.png, weathers.png to {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
