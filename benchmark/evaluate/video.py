"""A video of a closed-loop drive, one MP4 per route (`benchmark.drive --video DIR`): the front
camera, the BEV labels with the ego and its route, and for MILE its decoded BEV (marked while it
imagines), under a line with the action, the speed, the light ahead and the running driving score;
each infraction flashes with its name for a second from the tick it was logged.

The clip streams to its file as the route is driven (imageio with imageio-ffmpeg, the optional
`video` extra), every `every`-th tick; with `routes: failed` a route that completed without
infractions has its clip deleted at the end, so a 40-route evaluation leaves the clips worth
watching. Nothing is rendered when no video is asked for."""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
from PIL import Image, ImageDraw, ImageFont

from benchmark.sensors.bev import BevConfig, BevRenderer, colourise, ego_box
from benchmark.sensors.camera import CameraConfig, CameraRenderer
from benchmark.sensors.frames import to_pixels, world_to_ego

ROUTES = ("all", "failed")
FLASH_SECONDS = 1.0  # an infraction's name stays on screen this long
PANEL = 160  # px, the height of every panel (a multiple of 16, as the H.264 encoder wants)
BAR = 32  # px, the text line under the panels
FONT = ImageFont.load_default_imagefont()  # PIL's bitmap font: a tenth of the cost of its TrueType default
RED = (220, 30, 30)


@dataclass(frozen=True)
class VideoConfig:
    folder: Path
    routes: str = "all"  # all | failed: only routes that did not complete or had an infraction
    every: int = 3  # record every n-th tick (3: 1.7 frames/s of a 5 Hz drive; docs/speed.md has the cost)

    def __post_init__(self) -> None:
        if self.routes not in ROUTES:
            raise ValueError(f"video routes must be one of {', '.join(ROUTES)}, got {self.routes!r}")
        if self.every < 1:
            raise ValueError(f"video every: at least 1, got {self.every}")


def writer_for(path: Path, fps: float):
    """An MP4 writer; ImportError names the extra to install."""
    try:
        import imageio.v2 as imageio
    except ImportError as err:
        raise ImportError("videos need the video extra: pip install -e '.[video]' (imageio, imageio-ffmpeg)") from err
    return imageio.get_writer(str(path), fps=fps, codec="libx264", quality=6, macro_block_size=16,
                              ffmpeg_log_level="error", ffmpeg_params=["-preset", "ultrafast"])


class RouteVideo:
    """One route's clip, fed once per tick after the env stepped."""

    def __init__(self, cfg: VideoConfig, path: Path, road_map, camera: CameraConfig | None,
                 bev: BevConfig | None, policy_hz: int) -> None:
        """`policy_hz`: the drive's tick rate, so that the clip plays in real time."""
        self.cfg, self.path, self.road_map = cfg, path, road_map
        self.camera_cfg, self.camera = camera or CameraConfig(), None  # rendered only for an agent without one
        self.bev_cfg = replace(bev or BevConfig(), size=96, resolution=0.4)  # 38 m of road ahead, cheap
        self.bev = BevRenderer(road_map, self.bev_cfg)
        self.writer = writer_for(path, policy_hz / cfg.every)
        self.flash_ticks = max(1, round(FLASH_SECONDS * policy_hz))
        self.tick, self.flash = 0, []  # flash: (name, last tick shown)

    def add(self, env, obs: dict, action: np.ndarray, info: dict, decoded: np.ndarray | None = None,
            imagining: bool = False) -> None:
        for event in info.get("events", []):
            self.flash.append((event["type"], self.tick + self.flash_ticks - 1))
        self.flash = [(name, until) for name, until in self.flash if until >= self.tick]
        if self.tick % self.cfg.every == 0:
            self.writer.append_data(self._frame(env, obs, action, decoded, imagining))
        self.tick += 1

    def _frame(self, env, obs: dict, action: np.ndarray, decoded: np.ndarray | None, imagining: bool) -> np.ndarray:
        world = env.world
        camera = obs.get("image")
        if camera is None:  # a privileged agent's drive renders no camera: the video does
            self.camera = self.camera or CameraRenderer(self.road_map, self.camera_cfg)
            camera = self.camera.render(world)
        panels = [_fit(camera), self._labels(env)]
        if decoded is not None:
            panels.append(_fit(colourise(decoded), square=True, label="imagined BEV" if imagining else "decoded BEV"))
        frame = np.concatenate(panels, axis=1)
        width = frame.shape[1] + (-frame.shape[1]) % 16
        canvas = Image.new("RGB", (width, PANEL + BAR), (20, 20, 20))
        canvas.paste(Image.fromarray(frame), (0, 0))
        draw = ImageDraw.Draw(canvas)
        light = env.light_distance()
        ds = env.metrics.result("running")["driving_score"]
        text = (f"acc {action[0]:+.2f}  steer {action[1]:+.2f}  speed {world.ego.speed:4.1f} m/s  "
                f"light ahead {'red/stop at %.0f m' % light if light is not None else 'none'}  DS {ds:5.1f}  "
                f"t {world.time:5.1f} s")
        draw.text((6, PANEL + 10), text, fill=(235, 235, 235), font=FONT)
        if self.flash:
            names = ", ".join(dict.fromkeys(name for name, _ in self.flash))
            draw.rectangle([0, 0, width - 1, 22], fill=RED)
            draw.text((6, 6), names.upper().replace("_", " "), fill=(255, 255, 255), font=FONT)
        return np.asarray(canvas)

    def _labels(self, env) -> np.ndarray:
        """The BEV labels around the ego, the ego in black and its route ahead in red."""
        world, cfg = env.world, self.bev_cfg
        image = Image.fromarray(colourise(self.bev.render(world)["bev"]))
        draw = ImageDraw.Draw(image)
        ahead = env.plan.reference.positions(np.linspace(env.progress, min(env.progress + 40.0, env.plan.length), 20))
        px = to_pixels(world_to_ego(ahead, world.ego.position, world.ego.heading), cfg.size, cfg.resolution, cfg.behind)
        draw.line([tuple(p) for p in px], fill=RED, width=2)
        ego_box(cfg, image, 1)
        return _fit(np.asarray(image), square=True, label="BEV labels")

    def close(self, result: dict) -> Path | None:
        """End the clip; with routes "failed", delete it when the route completed cleanly."""
        self.writer.close()
        scored = {k: v for k, v in result["infractions"].items() if k not in ("route_deviation", "agent_blocked")}
        clean = result["termination"] == "route_completed" and not any(scored.values())
        if self.cfg.routes == "failed" and clean:
            self.path.unlink(missing_ok=True)
            return None
        return self.path


def _fit(image: np.ndarray, square: bool = False, label: str | None = None) -> np.ndarray:
    """An (h, w, 3) picture scaled to the panels' height (nearest for label maps), with a caption."""
    h, w = image.shape[:2]
    size = (PANEL, PANEL) if square else (max(16, round(w * PANEL / h)), PANEL)
    picture = Image.fromarray(image).resize(size, Image.NEAREST if square else Image.BILINEAR)
    if label:
        ImageDraw.Draw(picture).text((4, PANEL - 14), label, fill=(0, 0, 0), font=FONT)
    return np.asarray(picture)
