"""The checks of the driving commands' shared options (benchmark.drive, benchmark.skills), made before
anything drives, each a one-line TownError that names the option, its value and what is allowed."""

from __future__ import annotations

import importlib.util
import json
import os
from pathlib import Path

from benchmark.evaluate.video import ROUTES as VIDEO_ROUTES, VideoConfig
from benchmark.sim.town import TownError, unknown


def video_config(folder: str, routes: str, every: int) -> VideoConfig:
    """The videos' settings, checked (and their folder made) before anything drives."""
    if routes not in VIDEO_ROUTES:
        raise TownError(unknown("--video-routes", routes, list(VIDEO_ROUTES)))
    if every < 1:
        raise TownError(f"--video-every {every}: record every n-th tick, n at least 1")
    path = Path(folder)
    if path.exists() and not path.is_dir():
        raise TownError(f"--video {folder}: a file, not a folder")
    if importlib.util.find_spec("imageio") is None or importlib.util.find_spec("imageio_ffmpeg") is None:
        raise TownError("--video needs the video extra: pip install -e '.[video]' (imageio, imageio-ffmpeg)")
    path.mkdir(parents=True, exist_ok=True)
    return VideoConfig(path, routes, every)


def agent_kwargs(text: str) -> dict:
    try:
        kwargs = json.loads(text)
    except json.JSONDecodeError as err:
        raise TownError(f"--agent-kwargs {text!r}: not JSON ({err.msg})") from None
    if not isinstance(kwargs, dict):
        raise TownError(f"--agent-kwargs {text!r}: expected a JSON object, such as '{{\"threshold\": 40}}'")
    return kwargs


def check_output(path: str) -> None:
    """Fail before driving when the results could not be written."""
    target = Path(path)
    if target.is_dir():
        raise TownError(f"--json {path}: is a folder; give a file name")
    if not target.parent.is_dir():
        raise TownError(f"--json {path}: the folder {target.parent} does not exist")
    if not os.access(target.parent, os.W_OK):
        raise TownError(f"--json {path}: the folder {target.parent} is not writable")
