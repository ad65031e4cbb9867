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


def test_repeats_and_the_per_km_rule_of_every_route(tmp_path, capsys):
    """Each route driven twice: repeat 0 in the seed's own traffic (the drive of one repeat), repeat
    1 in another's; every per-km rate is count / route progress km (at least 1 m), and the
    aggregate is the routes' mean."""
    once, twice = tmp_path / "once.json", tmp_path / "twice.json"
    common = ["--agent", "lane_keeper", "--town", "Town05", "--routes", "0,1", "--profile", "ci", "--seed", "3"]
    assert drive.main([*common, "--json", str(once)]) == 0
    assert drive.main([*common, "--repeats", "2", "--batch", "3", "--json", str(twice)]) == 0
    assert "r0/1" in capsys.readouterr().out
    first, both = json.loads(once.read_text())["routes"], json.loads(twice.read_text())
    routes = both["routes"]
    assert [(r["route"], r["repeat"]) for r in routes] == [("r0", 0), ("r1", 0), ("r0", 1), ("r1", 1)]
    timing = ("wall_seconds", "steps_per_second")
    strip = lambda r: {k: v for k, v in r.items() if k not in (*timing, "repeat")}  # noqa: E731
    assert [strip(r) for r in routes[:2]] == [strip(r) for r in first]
    assert routes[2]["reward"] != routes[0]["reward"] and routes[2]["seed"] == 3  # other traffic, same seed's record
    counted = 0
    for r in routes:
        completed_km = max(0.001, r["route_progress"] / 1000)
        assert r["route_progress"] <= r["route_length"] * max(r["route_completion"], 1e-9) / 100 + 1e-6
        for kind, n in r["infractions"].items():
            assert r["infractions_per_km"][kind] == pytest.approx(n / completed_km)
            counted += n
    assert counted > 0  # the lane keeper runs lights: the rule was exercised
    agg = both["aggregate"]
    for kind in agg["infractions_per_km"]:
        assert agg["infractions_per_km"][kind] == pytest.approx(sum(r["infractions_per_km"][kind] for r in routes) / 4)
    assert "route progress km" in agg["per_km_convention"]
