"""Drive videos (benchmark/evaluate/video.py): a clip per route, its frames read back."""

import json

import imageio.v3 as iio  # the video extra, which the test extra holds
import numpy as np

from benchmark import drive
from benchmark.evaluate.video import PANEL, RED


def banner(frame: np.ndarray) -> bool:
    """The red strip an infraction flashes across the top of the frame."""
    strip = frame[5:18, 3:200].astype(int)
    return bool((np.abs(strip - RED).sum(-1) < 60).mean() > 0.5)


def test_a_lane_keeper_drive_is_recorded_with_its_red_light_marked(tmp_path):
    out = tmp_path / "run.json"
    assert drive.main(["--agent", "lane_keeper", "--town", "Town05", "--weather", "CloudyNoon", "--routes", "0",
                       "--profile", "ci", "--video", str(tmp_path / "videos"), "--json", str(out)]) == 0
    route = json.loads(out.read_text())["routes"][0]
    clip = tmp_path / "videos" / "Town05_CloudyNoon_seed0_route0.mp4"
    assert route["video"] == str(clip) and clip.stat().st_size < 5e6
    frames = iio.imread(clip, index=None)
    assert frames.shape[0] == (route["steps"] + 2) // 3  # every 3rd tick by default
    assert frames.shape[1] == PANEL + 32 and frames.shape[2] % 16 == 0
    red = [e for e in route["log"] if e["type"] == "red_light"]
    assert red, "the lane keeper ignores lights: this route has one to run"
    tick = round(red[0]["time"] * 5) - 1  # the tick that logged it; it flashes for the next second
    assert any(banner(frames[k // 3]) for k in range(tick, tick + 5))
    assert not banner(frames[0])


def test_failed_routes_only_keeps_no_clip_of_a_clean_drive(tmp_path):
    assert drive.main(["--agent", "expert", "--town", "Town05", "--weather", "CloudyNoon", "--routes", "0",
                       "--profile", "ci", "--video", str(tmp_path / "v"), "--video-routes", "failed"]) == 0
    assert list((tmp_path / "v").iterdir()) == []


def test_a_bad_video_option_exits_2_before_driving(tmp_path, capsys):
    (tmp_path / "file").write_text("x")
    assert drive.main(["--profile", "ci", "--video", str(tmp_path / "file")]) == 2
    assert drive.main(["--profile", "ci", "--video", str(tmp_path / "v"), "--video-routes", "some"]) == 2
    err = capsys.readouterr().err
    assert "a file, not a folder" in err and "unknown --video-routes 'some'" in err
