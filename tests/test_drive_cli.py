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
