"""Per-route statistics of a table's rows, as rliable does them (Agarwal et al. 2021, "Deep RL at
the edge of the statistical precipice"): the unit is one route's score; a row's scores are grouped
in strata, one per (town, route, weather), each holding the row's runs there (training seeds x
evaluation repeats). Each row gets its mean and interquartile mean (IQM: the mean of the middle
50 % of all its scores) with 95 % stratified-bootstrap percentile intervals (runs resampled within
each stratum, `scipy.stats.bootstrap`); against the reference row (MILE, in the same mode), the
paired difference: per stratum both drove, the runs of the same training seed and repeat (the same
traffic) paired, the mean over strata of their differences and its interval (pairs resampled
within each stratum); and the probability of improvement P(X > Y) (per stratum the chance that a
run of the row beats a run of the reference, ties half, averaged over strata). A row whose
difference interval holds 0 is not told apart from the reference.

The noise floor of a table: the spread of the reference row's mean over training seeds and over
repeats (std, ddof 1, of the per-seed or per-repeat means over strata), and the smallest
difference the table can tell from 0 at its n: 1.96 x sqrt(2) x the standard error of the
reference row's mean (the bootstrap's), the half-width of a difference's interval between two
rows with the reference's spread.

Input: one row per route driven, columns KEYS + STRATUM + seed, repeat + the metric (frame.routes_from_records).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
import pandas as pd
from scipy import stats as scipy_stats

from benchmark.report.stats import group_key

STRATUM = ("town", "route", "weather")
CONFIDENCE = 0.95
RESAMPLES = 2000
SEED = 0  # the bootstrap's own generator: a table renders the same every time


def iqm(values: np.ndarray, axis: int = -1) -> np.ndarray:
    """Interquartile mean: the mean of the middle 50 % (scipy's trim_mean, 25 % off each end)."""
    return scipy_stats.trim_mean(values, 0.25, axis=axis)


RUN = ("seed", "repeat")  # one run of a stratum: a training seed's model in one repeat's traffic


def _runs(group: pd.DataFrame, metric: str) -> dict[tuple, pd.Series]:
    """Stratum -> its runs' scores, indexed by RUN (strata with a missing score left out)."""
    return {key: g.set_index(list(RUN))[metric].astype(float) for key, g in group.groupby(list(STRATUM), sort=True)
            if g[metric].notna().all()}


def _strata(group: pd.DataFrame, metric: str) -> dict[tuple, np.ndarray]:
    return {key: runs.to_numpy() for key, runs in _runs(group, metric).items()}


def _interval(samples: list[np.ndarray], statistic) -> tuple[float, float, float]:
    """(low, high, standard error) of `statistic(*samples)` by stratified percentile bootstrap;
    a statistic that cannot vary (one run per stratum) has a point interval."""
    if all(len(s) < 2 for s in samples):
        value = float(statistic(*samples, axis=-1))
        return value, value, 0.0
    res = scipy_stats.bootstrap(samples, statistic, n_resamples=RESAMPLES, confidence_level=CONFIDENCE,
                                method="percentile", vectorized=True, random_state=np.random.default_rng(SEED))
    return float(res.confidence_interval.low), float(res.confidence_interval.high), float(res.standard_error)


def _mean_of_strata(*samples: np.ndarray, axis: int = -1) -> np.ndarray:
    return np.mean([s.mean(axis=axis) for s in samples], axis=0)


def _pooled_iqm(*samples: np.ndarray, axis: int = -1) -> np.ndarray:
    return iqm(np.concatenate(samples, axis=axis), axis=axis)


def counts(group: pd.DataFrame) -> dict[str, int]:
    """How many training seeds, routes (town and route), weathers and repeats a group of routes holds."""
    return {"seeds": group["seed"].nunique(), "routes": len(group[["town", "route"]].drop_duplicates()),
            "weathers": group["weather"].nunique(), "repeats": group["repeat"].nunique()}


def n_text(c: Mapping[str, int]) -> str:
    """n as the product the tables print: "3 seeds x 2 routes x 2 weathers x 2 repeats"."""
    return " x ".join(f"{c[k]} {k if c[k] != 1 else k[:-1]}" for k in ("seeds", "routes", "weathers", "repeats"))


def _improvement(x: np.ndarray, y: np.ndarray) -> float:
    """P(X > Y) + P(X = Y) / 2 for a run of x against a run of y."""
    d = x[:, None] - y[None, :]
    return float(((d > 0).sum() + 0.5 * (d == 0).sum()) / d.size)


@dataclass(frozen=True)
class NoiseFloor:
    seed_spread: float  # std over training seeds of the reference row's mean (nan: one seed)
    repeat_spread: float  # std over evaluation repeats (nan: one repeat)
    detectable: float  # the smallest difference from the reference the table tells from 0
    n: str  # seeds x strata x repeats of the reference row


def row_statistics(routes: pd.DataFrame, keys: Sequence[str], metric: str,
                   baseline: Mapping[str, object] | None) -> pd.DataFrame:
    """One row per group of `keys` (first-appearance order): n (and its seeds, strata, repeats),
    mean and IQM with intervals, and against the baseline group (`baseline` fixes some keys, the
    others matched, as in stats.summarise): diff, its interval, p_improvement, told_apart."""
    groups = [(dict(zip(keys, values if isinstance(values, tuple) else (values,))), g)
              for values, g in routes.groupby(list(keys), sort=False, dropna=False)]
    index = {group_key(own, keys): g for own, g in groups}
    out = []
    for own, group in groups:
        strata = _strata(group, metric)
        samples = list(strata.values())
        row = {**own, **counts(group), "strata": len(strata)}
        row["n"] = sum(len(s) for s in samples)
        row["mean"] = float(_mean_of_strata(*samples))
        row["mean_low"], row["mean_high"], row["mean_se"] = _interval(samples, _mean_of_strata)
        row["iqm"] = float(_pooled_iqm(*samples))
        row["iqm_low"], row["iqm_high"], _ = _interval(samples, _pooled_iqm)
        row.update(diff=math.nan, diff_low=math.nan, diff_high=math.nan, p_improvement=math.nan, told_apart=None)
        if baseline is not None:
            ref_key = group_key({**own, **baseline}, keys)
            reference = index.get(ref_key)
            if reference is not None and ref_key != group_key(own, keys):
                row.update(_versus(_runs(group, metric), _runs(reference, metric)))
        out.append(row)
    return pd.DataFrame(out)


def _versus(own: dict[tuple, pd.Series], reference: dict[tuple, pd.Series]) -> dict:
    """The paired difference to the reference and the probability of improvement (module doc)."""
    paired = {}
    for s in sorted(set(own) & set(reference)):
        runs = own[s].index.intersection(reference[s].index)
        if len(runs):
            paired[s] = (own[s][runs] - reference[s][runs]).to_numpy()
    if not paired:
        return {}
    samples = list(paired.values())
    value = float(_mean_of_strata(*samples))
    low, high, _ = _interval(samples, _mean_of_strata)
    p = float(np.mean([_improvement(own[s].to_numpy(), reference[s].to_numpy()) for s in paired]))
    return {"diff": value, "diff_low": low, "diff_high": high, "p_improvement": p,
            "told_apart": bool(low > 0 or high < 0)}


def noise_floor(routes: pd.DataFrame, metric: str, reference: Mapping[str, object]) -> NoiseFloor | None:
    """The noise floor of a table, from its reference row's routes (None: no such row)."""
    rows = routes
    for k, v in reference.items():
        rows = rows[rows[k] == v]
    if rows.empty:
        return None
    strata = _strata(rows, metric)

    def spread(by: str) -> float:
        means = rows.groupby(by)[metric].mean()
        return float(means.std(ddof=1)) if len(means) > 1 else math.nan

    _, _, se = _interval(list(strata.values()), _mean_of_strata)
    return NoiseFloor(spread("seed"), spread("repeat"), 1.96 * math.sqrt(2) * se, n_text(counts(rows)))
