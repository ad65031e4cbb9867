"""Seed statistics for the paper's tables: mean +- std (ddof=1), a 95 % Student t-interval and a
two-sided Welch t-test against a baseline group. A bootstrap of the mean of 3 seeds takes at most
10 distinct values, all within [min, max], so every seed interval here is parametric; the
per-route statistics (benchmark.report.bootstrap) resample routes' runs instead.

Layout of a summary (what `summarise` returns and every other module of benchmark.report reads):
one row per group in first-appearance order, a RangeIndex, and flat columns
    <key> ...                      the group's key values, e.g. variant, mode
    <metric>_<stat> ...            for each metric, for stat in STATS: n, mean, std, ci_low, ci_high, p
so `summary["driving_score_mean"]`; `column(metric, stat)` spells the name. A flat layout is one
CSV header row, which is what a script reading results/ wants.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Mapping, Sequence

import numpy as np
import pandas as pd
from scipy import stats as scipy_stats

STATS = ("n", "mean", "std", "ci_low", "ci_high", "p")
CONFIDENCE = 0.95


def column(metric: str, stat: str) -> str:
    """The summary's column for one statistic of one metric: "driving_score_mean"."""
    return f"{metric}_{stat}"


def group_key(row: Mapping, keys: Sequence[str]) -> tuple:
    """A row's key values made comparable across frames and JSON: NaN and None are both None,
    numbers are rounded floats (0 and 0.0, or 0.30000000000000004 and 0.3, are one ratio)."""
    return tuple(_normalise(row.get(k)) for k in keys)


def _normalise(value: object) -> object:
    if pd.api.types.is_scalar(value) and pd.isna(value):
        return None
    if isinstance(value, (int, float, np.number)) and not isinstance(value, bool):
        return round(float(value), 9)
    return value


def summarise(frame: pd.DataFrame, keys: Sequence[str], metrics: Sequence[str],
              baseline: Mapping[str, object] | None = None) -> pd.DataFrame:
    """Per group of `keys` and per metric: n, mean, std, 95 % t-interval and Welch p (layout above).

    `frame` has one row per evaluation (variant, seed, mode, imagination_ratio) and one column per
    metric; NaN or an absent column counts as "not measured", not as zero. Each group must hold
    each seed at most once: a repeated seed means the rows pool evaluations that differ in a key
    outside `keys` (say two modes), and that is an error rather than a silently wrong mean.

    `baseline` fixes some of the keys, e.g. {"variant": "mile"}; each group is tested against the
    group with those values and its own values on the other keys, so with keys (variant, mode)
    every variant is compared with MILE in the same mode. None: no tests (p is NaN).
    """
    keys = list(keys)
    if baseline is not None and not set(baseline) <= set(keys):
        raise ValueError(f"baseline keys {sorted(baseline)} are not all among the row keys {keys}")
    groups = [(dict(zip(keys, values)), group)
              for values, group in frame.groupby(keys, sort=False, dropna=False)]
    for own, group in groups:
        if group["seed"].duplicated().any():
            raise ValueError(f"group {own} has several rows for one seed: it pools evaluations that "
                             f"differ in a key other than {keys}; group by that key too")
    position = {group_key(own, keys): i for i, (own, _) in enumerate(groups)}

    rows = []
    for i, (own, group) in enumerate(groups):
        base = None
        if baseline is not None:
            j = position.get(group_key({**own, **baseline}, keys))
            base = groups[j][1] if j is not None and j != i else None
        row = dict(own)
        for metric in metrics:
            reference = _values(base, metric) if base is not None else None
            row.update(_describe(metric, _values(group, metric), reference))
        rows.append(row)
    return pd.DataFrame(rows, columns=[*keys, *(column(m, s) for m in metrics for s in STATS)])


def _values(group: pd.DataFrame, metric: str) -> np.ndarray:
    if metric not in group:
        return np.empty(0)
    return group[metric].dropna().to_numpy(dtype=float)


def _describe(metric: str, values: np.ndarray, baseline: np.ndarray | None) -> dict[str, float]:
    """The STATS of one metric of one group; the interval and the test need two seeds a side."""
    n = len(values)
    mean = float(values.mean()) if n else math.nan
    std = float(values.std(ddof=1)) if n > 1 else math.nan
    half = float(scipy_stats.t.ppf(0.5 + CONFIDENCE / 2, n - 1)) * std / math.sqrt(n) if n > 1 else math.nan
    p = math.nan
    if baseline is not None and n > 1 and len(baseline) > 1:
        with warnings.catch_warnings():  # identical seeds: scipy warns and answers NaN or 0, both fine
            warnings.simplefilter("ignore", RuntimeWarning)
            p = float(scipy_stats.ttest_ind(values, baseline, equal_var=False).pvalue)
    stats = {"n": n, "mean": mean, "std": std, "ci_low": mean - half, "ci_high": mean + half, "p": p}
    return {column(metric, s): stats[s] for s in STATS}
