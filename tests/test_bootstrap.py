"""Per-route statistics (benchmark/report/bootstrap.py) on hand-made routes."""

import math

import numpy as np
import pandas as pd
import pytest

from benchmark.report import bootstrap

KEYS = ["variant", "mode"]


def routes(scores: dict[str, np.ndarray]) -> pd.DataFrame:
    """scores[variant]: (seeds, routes) driving scores, one weather, one repeat."""
    rows = []
    for variant, table in scores.items():
        for seed, per_route in enumerate(table):
            for route, score in enumerate(per_route):
                rows.append({"variant": variant, "mode": "recurrent", "seed": seed, "repeat": 0, "town": "Town05",
                             "route": f"r{route}", "weather": "WetSunset", "driving_score": float(score)})
    return pd.DataFrame(rows)


def stats_of(frame: pd.DataFrame) -> dict[str, dict]:
    out = bootstrap.row_statistics(frame, KEYS, "driving_score", {"variant": "mile"})
    return {r["variant"]: r for _, r in out.iterrows()}


def test_a_row_equal_to_the_reference_is_not_told_apart():
    rng = np.random.default_rng(0)
    mile = rng.uniform(20, 80, (3, 10))
    s = stats_of(routes({"mile": mile, "copy": mile.copy()}))["copy"]
    assert s["diff"] == 0 and s["diff_low"] <= 0 <= s["diff_high"] and s["told_apart"] is False
    assert s["p_improvement"] == pytest.approx(0.5)
    assert s["n"] == 30 and s["seeds"] == 3 and s["strata"] == 10 and s["routes"] == 10 and s["repeats"] == 1
    assert s["mean"] == pytest.approx(mile.mean()) and s["mean_low"] < s["mean"] < s["mean_high"]


def test_a_row_better_in_every_run_is_told_apart_with_probability_one():
    rng = np.random.default_rng(1)
    mile = rng.uniform(20, 60, (1, 10)) + rng.uniform(0, 2, (3, 10))  # routes differ, seeds barely
    better = mile + 15 + rng.uniform(0, 1, mile.shape)
    s = stats_of(routes({"mile": mile, "better": better}))
    assert s["better"]["diff"] == pytest.approx((better - mile).mean())
    assert s["better"]["diff_low"] > 0 and s["better"]["told_apart"] is True
    assert s["better"]["p_improvement"] == 1.0  # every run beats every run of MILE on the same route
    assert math.isnan(s["mile"]["diff"])  # the reference has no difference to itself


def test_the_iqm_drops_the_outer_quartiles():
    scores = np.array([[0.0, 10, 20, 30], [40, 50, 60, 100]])  # 8 scores: the middle four are 20-50
    s = stats_of(routes({"mile": scores}))["mile"]
    assert s["iqm"] == pytest.approx(np.mean([20, 30, 40, 50]))


def test_one_run_per_stratum_has_a_point_interval():
    s = stats_of(routes({"mile": np.array([[10.0, 30.0]])}))["mile"]
    assert s["mean_low"] == s["mean_high"] == s["mean"] == 20


def test_the_noise_floor_states_the_seed_spread_and_what_the_table_can_detect():
    rng = np.random.default_rng(2)
    mile = rng.uniform(20, 80, (3, 10))
    floor = bootstrap.noise_floor(routes({"mile": mile}), "driving_score", {"variant": "mile"})
    assert floor.seed_spread == pytest.approx(np.std(mile.mean(axis=1), ddof=1))
    assert math.isnan(floor.repeat_spread)  # one repeat
    # about 1.96 sqrt(2) times the standard error of a mean of 3 runs per route
    se = np.sqrt(np.mean(mile.var(axis=0, ddof=0)) / 3 / 10)
    assert 0.5 * 1.96 * np.sqrt(2) * se < floor.detectable < 2 * 1.96 * np.sqrt(2) * se
    assert floor.n == "3 seeds x 10 routes x 1 weather x 1 repeat"


def test_the_difference_pairs_runs_of_the_same_traffic():
    """Runs vary by +-20 with their traffic (seed and repeat) while a row is 2 better than MILE in
    each: paired by traffic the difference is told apart; the runs' spread alone would hide it."""
    rng = np.random.default_rng(3)
    traffic = rng.uniform(-20, 20, (3, 2, 4))  # seeds x repeats x routes
    rows = []
    for variant, shift in (("mile", 0.0), ("better", 2.0)):
        for seed in range(3):
            for repeat in range(2):
                for route in range(4):
                    rows.append({"variant": variant, "mode": "recurrent", "seed": seed, "repeat": repeat,
                                 "town": "Town05", "route": f"r{route}", "weather": "WetSunset",
                                 "driving_score": 50.0 + traffic[seed, repeat, route] + shift})
    s = stats_of(pd.DataFrame(rows))["better"]
    assert s["diff"] == pytest.approx(2.0) and s["diff_low"] == pytest.approx(2.0) and s["told_apart"] is True
    assert s["mean_low"] < 52.0 + traffic.mean() < s["mean_high"]  # the row's own interval is wide
    assert s["mean_high"] - s["mean_low"] > 4.0
