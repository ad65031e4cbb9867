"""The paper's tables as text, from a summary (benchmark.report.stats) that also has a "label"
column: LaTeX in the paper's layout (booktabs, "mean $\\pm$ std", the best row of each column in
bold, the Expert below a rule and never best, as in the paper), Markdown of the same, and the
paper-vs-ours comparison. Pure functions: frames in, text out; benchmark.report.outputs writes."""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import pandas as pd

from benchmark.report.bootstrap import n_text
from benchmark.report.stats import column, group_key
from benchmark.specs.schema import METRICS

EXPERT = "expert"  # the variant set apart below a rule and left out of "best"
DECIMALS = {  # the paper's precision per metric
    "driving_score": 1, "route_completion": 1, "infraction_penalty": 1, "bev_iou": 1, "inference_hz": 1,
    "reward": 0, "norm_reward": 2,
    "red_light_per_km": 2, "vehicle_collision_per_km": 2, "pedestrian_collision_per_km": 2,
}
RATIO_DECIMALS = 2
_LATEX_SPECIAL = {"\\": r"\textbackslash{}", "&": r"\&", "%": r"\%", "$": r"\$", "#": r"\#", "_": r"\_",
                  "{": r"\{", "}": r"\}", "~": r"\textasciitilde{}", "^": r"\textasciicircum{}"}


def escape_latex(text: str) -> str:
    """Plain text (a row label such as "no_3d & 30 %") as LaTeX that prints it unchanged."""
    return "".join(_LATEX_SPECIAL.get(c, c) for c in text)


@dataclass(frozen=True)
class _Dialect:
    """What differs between the LaTeX and the Markdown of one table."""
    pm: str
    missing: str
    bold: Callable[[str], str]
    escape: Callable[[str], str]


_LATEX = _Dialect(r" $\pm$ ", "--", lambda s: rf"\textbf{{{s}}}", escape_latex)
_MARKDOWN = _Dialect(" ± ", "–", lambda s: f"**{s}**", lambda s: s.replace("|", r"\|"))


def _number(value: float, decimals: int, d: _Dialect) -> str:
    return d.missing if not math.isfinite(value) else f"{value:.{decimals}f}"


def _cell(mean: float, std: float, metric: str, d: _Dialect) -> str:
    """"mean ± std" at the metric's precision; the mean alone where there is no std (one seed)."""
    text = _number(mean, DECIMALS[metric], d)
    return text + d.pm + _number(std, DECIMALS[metric], d) if math.isfinite(mean) and math.isfinite(std) else text


def _is_expert(frame: pd.DataFrame) -> pd.Series:
    return frame["variant"].eq(EXPERT) if "variant" in frame else pd.Series(False, index=frame.index)


def best_rows(summary: pd.DataFrame, metric: str) -> set[int]:
    """Positions of the rows printed in bold for `metric`: the best mean at the printed precision
    (ties all bold), higher or lower as METRICS says; never the Expert, and none unless at least
    two rows compete."""
    summary = summary.reset_index(drop=True)
    means = summary[column(metric, "mean")].where(~_is_expert(summary)).round(DECIMALS[metric]).dropna()
    if len(means) < 2:
        return set()
    best = means.max() if METRICS[metric][1] else means.min()
    return set(means.index[means == best])


def _summary_cells(summary: pd.DataFrame, metrics: Sequence[str], bold: bool,
                   d: _Dialect) -> tuple[list[str], list[list[str]], set[int]]:
    """Header, body and the body rows a rule goes above: learned rows first, then the Expert."""
    summary = summary.reset_index(drop=True)
    best = {m: best_rows(summary, m) if bold else set() for m in metrics}
    expert = _is_expert(summary)
    order = [*summary.index[~expert], *summary.index[expert]]
    body = []
    for i in order:
        cells = [d.escape(str(summary.at[i, "label"]))]
        for m in metrics:
            text = _cell(summary.at[i, column(m, "mean")], summary.at[i, column(m, "std")], m, d)
            cells.append(d.bold(text) if i in best[m] else text)
        body.append(cells)
    rules = {int((~expert).sum())} if expert.any() and not expert.all() else set()
    return ["", *(d.escape(METRICS[m][0]) for m in metrics)], body, rules


def _latex(header: list[str], body: list[list[str]], rules: set[int]) -> str:
    lines = [r"\begin{tabular}{l" + "c" * (len(header) - 1) + "}", r"\toprule",
             " & ".join(header) + r" \\", r"\midrule"]
    for i, cells in enumerate(body):
        if i in rules:
            lines.append(r"\midrule")
        lines.append(" & ".join(cells) + r" \\")
    return "\n".join([*lines, r"\bottomrule", r"\end{tabular}"]) + "\n"


def _markdown(header: list[str], body: list[list[str]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" + "---:|" * (len(header) - 1)]
    return "\n".join([*lines, *("| " + " | ".join(cells) + " |" for cells in body)]) + "\n"


def latex(summary: pd.DataFrame, metrics: Sequence[str], bold: bool = True) -> str:
    """The booktabs tabular of a summary: one row per group, the METRICS headers as columns.
    bold=False for the numbers behind a plot, whose rows (e.g. ratio x variant) do not compete."""
    return _latex(*_summary_cells(summary, metrics, bold, _LATEX))


def markdown(summary: pd.DataFrame, metrics: Sequence[str], bold: bool = True) -> str:
    """The same table as a Markdown pipe table (bold as **...**)."""
    return _markdown(*_summary_cells(summary, metrics, bold, _MARKDOWN)[:2])


def _expert_row(frame: pd.DataFrame) -> pd.Series | None:
    rows = frame[_is_expert(frame)]
    return rows.iloc[0] if len(rows) else None


def _ratio(value: float, expert: float) -> float:
    return value / expert if math.isfinite(value) and math.isfinite(expert) and expert != 0 else math.nan


def compare(ours: pd.DataFrame, paper: pd.DataFrame, keys: Sequence[str], metrics: Sequence[str]) -> pd.DataFrame:
    """Paper vs ours, long: one row per (row present in both, metric the paper reports) in our order,
    with columns *keys, label (ours), metric, paper_mean, paper_std, ours_n, ours_mean, ours_std
    and, when both have an Expert row, paper_ratio and ours_ratio: the row's mean over the Expert's,
    the way to compare a CARLA score with a highway-env one."""
    papers = {group_key(row, keys): row for _, row in paper.iterrows()}
    expert_ours, expert_paper = _expert_row(ours), _expert_row(paper)
    ratios = expert_ours is not None and expert_paper is not None
    records = []
    for _, row in ours.iterrows():
        theirs = papers.get(group_key(row, keys))
        if theirs is None:
            continue
        for m in metrics:
            mean = column(m, "mean")
            if mean not in theirs:
                continue
            record = {**{k: row[k] for k in keys}, "label": row["label"], "metric": m,
                      "paper_mean": theirs[mean], "paper_std": theirs[column(m, "std")],
                      "ours_n": row[column(m, "n")], "ours_mean": row[mean], "ours_std": row[column(m, "std")]}
            if ratios:
                record["paper_ratio"] = _ratio(theirs[mean], expert_paper[mean])
                record["ours_ratio"] = _ratio(row[mean], expert_ours[mean])
            records.append(record)
    columns = [*keys, "label", "metric", "paper_mean", "paper_std", "ours_n", "ours_mean", "ours_std"]
    return pd.DataFrame(records, columns=[*columns, *(["paper_ratio", "ours_ratio"] if ratios else [])])


def _compare_cells(comparison: pd.DataFrame, keys: Sequence[str],
                   d: _Dialect) -> tuple[list[str], list[list[str]], set[int]]:
    """A row's label on its first metric only, a rule between rows."""
    ratios = "ours_ratio" in comparison
    header = ["", "Metric", "Paper", "Ours", *(["Paper / Expert", "Ours / Expert"] if ratios else [])]
    body, rules, previous = [], set(), None
    for i, (_, row) in enumerate(comparison.iterrows()):
        key = group_key(row, keys)
        if previous is not None and key != previous:
            rules.add(i)
        m = row["metric"]
        cells = ["" if key == previous else d.escape(str(row["label"])), d.escape(METRICS[m][0]),
                 _cell(row["paper_mean"], row["paper_std"], m, d), _cell(row["ours_mean"], row["ours_std"], m, d)]
        if ratios:
            cells += [_number(row["paper_ratio"], RATIO_DECIMALS, d), _number(row["ours_ratio"], RATIO_DECIMALS, d)]
        body.append(cells)
        previous = key
    return header, body, rules


def compare_latex(comparison: pd.DataFrame, keys: Sequence[str]) -> str:
    """The comparison of `compare` as a booktabs tabular."""
    return _latex(*_compare_cells(comparison, keys, _LATEX))


def compare_markdown(comparison: pd.DataFrame, keys: Sequence[str]) -> str:
    """The comparison of `compare` as a Markdown pipe table."""
    return _markdown(*_compare_cells(comparison, keys, _MARKDOWN)[:2])


def _interval_cell(value: float, low: float, high: float, decimals: int, d: _Dialect) -> str:
    if not math.isfinite(value):
        return d.missing
    return f"{value:.{decimals}f} [{low:.{decimals}f}, {high:.{decimals}f}]"


def _stats_cells(stats: pd.DataFrame, metric: str, reference_label: str,
                 d: _Dialect) -> tuple[list[str], list[list[str]], set[int]]:
    """Per-route statistics (benchmark.report.bootstrap.row_statistics with a "label" column):
    learned rows first, then the Expert."""
    stats = stats.reset_index(drop=True)
    places = DECIMALS[metric]
    expert = _is_expert(stats)
    body = []
    for i in [*stats.index[~expert], *stats.index[expert]]:
        r = stats.loc[i]
        diff = _interval_cell(r["diff"], r["diff_low"], r["diff_high"], places, d)
        if r["told_apart"] is False:
            diff += " (not told apart)"
        p = d.missing if not math.isfinite(r["p_improvement"]) else f"{r['p_improvement']:.2f}"
        body.append([d.escape(str(r["label"])), str(int(r["n"])),
                     _interval_cell(r["mean"], r["mean_low"], r["mean_high"], places, d),
                     _interval_cell(r["iqm"], r["iqm_low"], r["iqm_high"], places, d), diff, p])
    rules = {int((~expert).sum())} if expert.any() and not expert.all() else set()
    header = ["", "n", "Mean", "IQM", f"Difference to {d.escape(reference_label)}", "P(improvement)"]
    return header, body, rules


def stats_caption(metric: str, stats: pd.DataFrame, profile: str | None, noise, reference_label: str) -> str:
    """What the per-route table shows, its n and profile, and the noise floor (bootstrap.NoiseFloor)."""
    name = METRICS[metric][0]
    first = stats.iloc[0]
    n = n_text({k: int(first[k]) for k in ("seeds", "routes", "weathers", "repeats")})
    text = (f"{name} per route, n = {n} = {int(first['n'])} per row" + (f", profile {profile}" if profile else "")
            + "; 95 % stratified-bootstrap intervals (benchmark/report/bootstrap.py).")
    if noise is not None:
        places = DECIMALS[metric]

        def num(x: float, why: str) -> str:
            return f"{x:.{places}f}" if math.isfinite(x) else why

        text += (f" Noise floor ({reference_label}, {noise.n}): spread over training seeds "
                 f"{num(noise.seed_spread, 'not measured (one seed)')}, over evaluation repeats "
                 f"{num(noise.repeat_spread, 'not measured (one repeat)')}; smallest difference this table "
                 f"tells from 0: {num(noise.detectable, 'none')}.")
    return text


def stats_markdown(stats: pd.DataFrame, metric: str, reference_label: str) -> str:
    return _markdown(*_stats_cells(stats, metric, reference_label, _MARKDOWN)[:2])


def stats_latex(stats: pd.DataFrame, metric: str, reference_label: str) -> str:
    return _latex(*_stats_cells(stats, metric, reference_label, _LATEX))
