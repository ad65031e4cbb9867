import json

import gymnasium as gym
import pytest

from benchmark import drive
from benchmark import ENV_ID
from benchmark.sim.weather import TEST_WEATHERS, TRAIN_WEATHERS, WEATHERS


@pytest.mark.parametrize("args, valid", [
    (["--town", "Town07"], "Town05"),
    (["--weather", "Sunny"], "CloudyNoon"),
    (["--agent", "roach"], "lane_keeper"),
    (["--routes", "0,99"], "all or 0-"),
    (["--profile", "huge"], "small"),
])
def test_bad_names_exit_2_listing_valid(args, valid, capsys):
    assert drive.main(args) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and valid in err


def test_an_output_that_cannot_be_written_is_an_error_before_driving(tmp_path, capsys):
    assert drive.main(["--profile", "ci", "--routes", "0", "--json", str(tmp_path / "no" / "x.json")]) == 2
    assert "does not exist" in capsys.readouterr().err
    assert drive.main(["--profile", "ci", "--routes", "0", "--json", str(tmp_path)]) == 2
    assert "is a folder" in capsys.readouterr().err


def test_help_lists_what_is_allowed(capsys):
    with pytest.raises(SystemExit):
        drive.main(["--help"])
    out = capsys.readouterr().out
    assert "lane_keeper" in out and "Town05" in out and "MidRainSunset" in out and "comma-separated" in out


def test_weathers_split_as_in_the_paper():
    assert set(TRAIN_WEATHERS) == {"ClearNoon", "WetNoon", "HardRainNoon", "ClearSunset"}
    assert set(TEST_WEATHERS) == {"SoftRainSunset", "WetSunset", "CloudyNoon", "MidRainSunset"}
    assert len({(w.sun_altitude, w.cloudiness, w.precipitation, w.wetness) for w in WEATHERS.values()}) == 8


def test_gym_make_and_json(tmp_path):
    env = gym.make(ENV_ID, town="Town05", weather="CloudyNoon", route=0, seed=0,
                   world={"radius": 40.0, "traffic_scale": 0.5}, max_route_length=60.0)
    obs, info = env.reset(seed=0)
    assert env.action_space.shape == (2,) and obs["route"].shape == (10, 2)
    out = tmp_path / "e.json"
    assert drive.main(["--town", "Town02", "--routes", "0", "--profile", "ci", "--json", str(out)]) == 0
    result = json.loads(out.read_text())
    assert set(result["aggregate"]) >= {"driving_score", "route_completion", "infraction_penalty", "reward",
                                         "norm_reward", "km", "infractions", "infractions_per_km"}
    assert result["routes"][0]["log"] == [] or "type" in result["routes"][0]["log"][0]
