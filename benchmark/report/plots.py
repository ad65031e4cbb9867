"""Figure 3 (bars), Figure 4 (lines) and the Table 5 breakdown, drawn from summaries
(benchmark.report.stats) on matplotlib's Agg canvas: no pyplot, so no display and no global
figure state. Where the paper's summary (benchmark.report.reference) is given, its values are
overlaid as hollow markers labelled "paper", on the same axis: both in the paper's units, and
rewards, whose scales differ (route lengths, tick rates), as a ratio to each one's expert
(`relative`). Error bars and bands are 95 % intervals (the summary's `ci_low`, `ci_high`).
`encode` gives PNG and PDF bytes; render writes them."""

from __future__ import annotations

import io
import math
from collections.abc import Callable, Sequence

import numpy as np
import pandas as pd
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from benchmark.report.stats import column, group_key
from benchmark.specs.schema import METRICS

RELATIVE = ("reward", "norm_reward")  # the metrics `relative` divides
Label = Callable[[str, object], str]  # (key, value) -> the text a reader sees, e.g. ("mode", "reset") -> "Reset state"
AXIS_TITLES = {"variant": "", "mode": "Deployment", "imagination_ratio": "Imagining proportion"}


def _plain(key: str, value: object) -> str:
    return str(value)


def _levels(summary: pd.DataFrame, key: str | None) -> list:
    """The values of one key in first-appearance order; [None] for no key (a single series)."""
    return list(dict.fromkeys(summary[key])) if key else [None]


def _union_levels(key: str, *frames: pd.DataFrame | None) -> list:
    """The values of one key over several summaries, each once, missing ones left out."""
    seen: dict = {}
    for frame in frames:
        for value in [] if frame is None else frame[key]:
            normal = group_key({key: value}, [key])[0]
            if normal is not None:
                seen.setdefault(normal, value)
    return list(seen.values())


class _Lookup:
    """Mean and std of a summary's rows by key values; NaN for a row or metric it lacks."""

    def __init__(self, summary: pd.DataFrame | None, keys: Sequence[str]):
        self.keys = list(keys)
        self.rows = {} if summary is None else {group_key(row, keys): row for _, row in summary.iterrows()}

    def __call__(self, values: Sequence[object], metric: str, stat: str) -> float:
        row = self.rows.get(group_key(dict(zip(self.keys, values)), self.keys))
        name = column(metric, stat)
        return float(row[name]) if row is not None and name in row else math.nan


def relative(summary: pd.DataFrame | None, metrics: Sequence[str], variant: str) -> pd.DataFrame | None:
    """The summary without `variant`'s rows, its RELATIVE metrics (mean, std, interval) divided by
    that variant's mean (over its rows, e.g. the expert's two weathers' mean)."""
    if summary is None:
        return None
    own = summary["variant"] == variant
    if not own.any():
        raise ValueError(f"no {variant} row to draw rewards relative to")
    out = summary[~own].reset_index(drop=True)
    for metric in metrics:
        if metric not in RELATIVE or column(metric, "mean") not in summary:
            continue
        scale = float(summary.loc[own, column(metric, "mean")].mean())
        if not scale > 0:
            raise ValueError(f"{variant}'s mean {metric} is {scale:g}: a ratio to it needs a positive one")
        for stat in ("mean", "std", "ci_low", "ci_high"):
            if column(metric, stat) in out:
                out[column(metric, stat)] = out[column(metric, stat)] / scale
    return out


def axis_title(metric: str, relative_to: str | None = None) -> str:
    name = METRICS[metric][0]
    return f"{name} / {relative_to}'s" if relative_to and metric in RELATIVE else name


def _panels(count: int) -> tuple[Figure, list[Axes]]:
    fig = Figure(figsize=(4.5 * count + 1.0, 3.6), layout="constrained")
    FigureCanvasAgg(fig)
    return fig, list(fig.subplots(1, count, squeeze=False)[0])


def _grouped_bars(ax: Axes, groups: list[str], series: list[str | None], means: np.ndarray, lows: np.ndarray,
                  highs: np.ndarray, paper: np.ndarray | None) -> None:
    """Bars of means (G, S) with interval error bars [lows, highs] (G, S), groups along x; paper
    means (G, S) as hollow markers."""
    width = 0.8 / len(series)
    centres = np.arange(len(groups))
    for j, name in enumerate(series):
        positions = centres - 0.4 + width * (j + 0.5)  # (G,)
        error = np.nan_to_num(np.stack([means[:, j] - lows[:, j], highs[:, j] - means[:, j]]))  # (2, G)
        ax.bar(positions, means[:, j], width, yerr=error, capsize=3, color=f"C{j}", label=name)
        if paper is not None and np.isfinite(paper).any():
            ax.scatter(positions, paper[:, j], marker="o", s=40, facecolors="none", edgecolors="black", zorder=3,
                       label="paper" if j == 0 else None)
    ax.set_xticks(centres, groups, rotation=20, ha="right")
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize="small")


def bars(summary: pd.DataFrame, x: str, hue: str | None, metrics: Sequence[str], label: Label = _plain,
         reference: pd.DataFrame | None = None, relative_to: str | None = None) -> Figure:
    """Figure 3: one panel per metric, x groups, one bar per hue value (e.g. reset vs recurrent);
    `relative_to` names the rewards' denominator (already divided: `relative`) on the axis."""
    keys = [x, *([hue] if hue else [])]
    ours, paper = _Lookup(summary, keys), _Lookup(reference, keys)
    xs, hues = _levels(summary, x), _levels(summary, hue)
    fig, axes = _panels(len(metrics))
    for ax, metric in zip(axes, metrics):
        def grid(lookup: _Lookup, stat: str) -> np.ndarray:
            return np.array([[lookup((xv, hv)[:len(keys)], metric, stat) for hv in hues] for xv in xs])  # (G, S)

        _grouped_bars(ax, [label(x, v) for v in xs], [label(hue, v) if hue else None for v in hues],
                      grid(ours, "mean"), grid(ours, "ci_low"), grid(ours, "ci_high"),
                      grid(paper, "mean") if reference is not None else None)
        ax.set_xlabel(AXIS_TITLES[x])
        ax.set_ylabel(axis_title(metric, relative_to))
    return fig


def lines(summary: pd.DataFrame, x: str, hue: str | None, metrics: Sequence[str], label: Label = _plain,
          reference: pd.DataFrame | None = None, relative_to: str | None = None) -> Figure:
    """Figure 4: one panel per metric, x along the axis (every x the paper or we have), one line per
    hue value with its 95 % interval shaded; the paper's points as hollow markers of the line's colour."""
    keys = [x, *([hue] if hue else [])]
    ours, paper = _Lookup(summary, keys), _Lookup(reference, keys)
    xs = _union_levels(x, summary, reference)
    numeric = all(isinstance(v, (int, float, np.number)) for v in xs)
    if numeric:
        xs = sorted(xs)
    positions = np.array([float(v) for v in xs] if numeric else range(len(xs)), dtype=float)
    fig, axes = _panels(len(metrics))
    for ax, metric in zip(axes, metrics):
        for j, hv in enumerate(_levels(summary, hue)):
            name = label(hue, hv) if hue else "ours"
            at = [(xv, hv)[:len(keys)] for xv in xs]
            mean = np.array([ours(v, metric, "mean") for v in at])  # (X,)
            low = np.array([ours(v, metric, "ci_low") for v in at])
            high = np.array([ours(v, metric, "ci_high") for v in at])
            valid = np.isfinite(mean)
            ax.plot(positions[valid], mean[valid], marker=".", color=f"C{j}", label=name)
            ax.fill_between(positions[valid], low[valid], high[valid], color=f"C{j}", alpha=0.2)
            theirs = np.array([paper(v, metric, "mean") for v in at])
            if np.isfinite(theirs).any():
                ax.plot(positions, theirs, linestyle="none", marker="o", markerfacecolor="none", color=f"C{j}",
                        label=f"{name}, paper")
        ax.set_xticks(positions, [label(x, v) for v in xs])
        ax.set_xlabel(AXIS_TITLES[x])
        ax.set_ylabel(axis_title(metric, relative_to))
        ax.legend(fontsize="small")
    return fig


def breakdown(summary: pd.DataFrame, keys: Sequence[str], metrics: Sequence[str],
              reference: pd.DataFrame | None = None) -> Figure:
    """Table 5: the per-km infraction metrics as grouped bars, one group per row (its "label")."""
    ours, paper = _Lookup(summary, keys), _Lookup(reference, keys)
    rows = [tuple(row[k] for k in keys) for _, row in summary.iterrows()]

    def grid(lookup: _Lookup, stat: str) -> np.ndarray:
        return np.array([[lookup(r, m, stat) for m in metrics] for r in rows])  # (G, S)

    fig, axes = _panels(1)
    _grouped_bars(axes[0], list(summary["label"]), [METRICS[m][0] for m in metrics], grid(ours, "mean"),
                  grid(ours, "ci_low"), grid(ours, "ci_high"), grid(paper, "mean") if reference is not None else None)
    axes[0].set_ylabel("per km")
    return fig


def encode(fig: Figure) -> dict[str, bytes]:
    """The figure as {"png": ..., "pdf": ...}; the PDF has no creation date, so a rerun on the same
    records gives the same bytes and git sees no change."""
    out = {}
    for fmt, metadata in (("png", {}), ("pdf", {"CreationDate": None})):
        buffer = io.BytesIO()
        fig.savefig(buffer, format=fmt, dpi=150, metadata=metadata)
        out[fmt] = buffer.getvalue()
    return out
