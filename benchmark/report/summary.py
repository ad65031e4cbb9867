"""The paper's driving scores beside ours, one Markdown table per rendered table of a profile: the
README's results section, generated from paper_tables/ rather than copied by hand.

python -m benchmark.report.summary [--profile ci] [--tables paper_tables]

Each table reads its <name>_paper_vs_ours.csv (the paper's mean and std, ours over training
seeds) and <name>_stats.csv (per route: the IQM with its interval, the difference to the table's
baseline row paired by traffic, and n), both written by benchmark.report.outputs."""

from __future__ import annotations

import argparse
import math
import re
from pathlib import Path

import pandas as pd

from benchmark.report.bootstrap import n_text

TITLE = re.compile(r"<!-- (.+?): spec (\w+) v\d+, render (\w+);")


def _order(render: str) -> tuple[int, int, str]:
    """Tables before figures, each by its number (table4 -> (0, 4))."""
    number = re.search(r"\d+$", render)
    return (0 if render.startswith("table") else 1, int(number.group()) if number else 0, render)


def _interval(value: float, low: float, high: float, sign: str = "") -> str:
    return f"{value:{sign}.1f} [{low:{sign}.1f}, {high:{sign}.1f}]"


def table(paper_vs_ours: Path) -> tuple[str, str, str] | None:
    """(render name, title, Markdown) of one rendered table's driving scores; None where it has no
    stats file (a figure) or no driving score."""
    stats_path = paper_vs_ours.with_name(paper_vs_ours.name.replace("_paper_vs_ours.csv", "_stats.csv"))
    header = paper_vs_ours.with_suffix(".md").read_text().splitlines()[0]
    match = TITLE.match(header)
    if not stats_path.exists() or match is None:
        return None
    scores = pd.read_csv(paper_vs_ours)
    scores = scores[scores["metric"] == "driving_score"]
    if scores.empty:
        return None
    key = scores.columns[0]  # the rows' key: variant, or mode (Table 3)
    stats = pd.read_csv(stats_path).set_index(key)
    largest = stats.iloc[int(stats["n"].to_numpy().argmax())]
    counts = {k: int(largest[k]) for k in ("seeds", "routes", "weathers", "repeats")}
    n = f"{n_text(counts)} = {int(largest['n'])} per row"
    unpaired = stats[stats["diff"].isna()]["label"]
    baseline = unpaired.iloc[0] if len(unpaired) else "baseline"
    lines = [f"| | Paper DS | Ours DS (mean ± std over seeds) | Ours, IQM [95 % CI] "
             f"| Ours − {baseline}, paired [95 % CI] |", "|---|---:|---:|---:|---:|"]
    for row in scores.itertuples():
        name = getattr(row, key)
        s = stats.loc[name] if name in stats.index and stats.index.is_unique else None
        iqm = _interval(s["iqm"], s["iqm_low"], s["iqm_high"]) if s is not None else ""
        if s is None or math.isnan(s["diff"]):
            diff = "—"
        else:
            diff = _interval(s["diff"], s["diff_low"], s["diff_high"], "+")
            diff += "" if s["told_apart"] else " (not told apart)"
        lines.append(f"| {row.label} | {row.paper_mean:.1f} ± {row.paper_std:.1f} "
                     f"| {row.ours_mean:.1f} ± {row.ours_std:.1f} ({row.ours_n}) | {iqm} | {diff} |")
    md = paper_vs_ours.with_name(paper_vs_ours.name.replace("_paper_vs_ours.csv", ".md"))
    title = f"{match.group(1)} (`{match.group(2)}`): [{md.as_posix()}]({md.as_posix()}), n = {n}"
    return match.group(3), title, "\n".join(lines)


def summary(tables: Path, profile: str) -> str:
    """Every table of `profile` under `tables`, in the paper's order."""
    found = [t for path in sorted(Path(tables).glob(f"*/{profile}/*_paper_vs_ours.csv")) if (t := table(path))]
    found.sort(key=lambda t: _order(t[0]))
    return "\n\n".join(f"{title}\n\n{body}" for _, title, body in found)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m benchmark.report.summary", description=__doc__.splitlines()[0])
    ap.add_argument("--profile", default="ci")
    ap.add_argument("--tables", default="paper_tables", help="the rendered tables' folder")
    args = ap.parse_args(argv)
    print(summary(Path(args.tables), args.profile))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
