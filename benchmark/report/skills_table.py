"""A spec's skills table (render kind `skills`): one row per variant, its driving score first, then
per skill the passes / n pooled over its seeds (each seed a model of its own driving the same
instances) with the pass rate and its Wilson 95 % interval, so a score that moved can be read as
the behaviours that moved. Pure: frames in, {file suffix: text} out; benchmark.report.outputs
writes them."""

from __future__ import annotations

import math
from collections.abc import Sequence

import pandas as pd

from benchmark.report.tables import _LATEX, _MARKDOWN, _Dialect, _is_expert, _latex, _markdown
from benchmark.specs.schema import Variant

DS_MODES = ("recurrent", "privileged")  # the evaluations a row's DS comes from: the mode skills drive in


def pooled(skills: pd.DataFrame, frame: pd.DataFrame, variants: Sequence[Variant]) -> pd.DataFrame:
    """One row per variant (the spec's order) and skill (the records' order): variant, label, skill,
    seeds, passes, n, rate, low, high, and the variant's driving score (`driving_score`)."""
    from benchmark.skills.rules import wilson  # here: the skills package imports torch

    names = list(dict.fromkeys(skills["skill"]))
    rows = []
    for v in variants:
        mine = skills[skills["variant"] == v.name]
        if mine.empty:
            continue
        for name in names:
            these = mine[mine["skill"] == name]
            passes, n = int(these["passes"].sum()), int(these["n"].sum())
            low, high = wilson(passes, n)
            rows.append({"variant": v.name, "label": v.label, "skill": name, "seeds": these["seed"].nunique(),
                         "passes": passes, "n": n, "rate": passes / n if n else math.nan, "low": low, "high": high,
                         "driving_score": driving_score(frame, v.name)})
    return pd.DataFrame(rows)


def driving_score(frame: pd.DataFrame, variant: str) -> float:
    """The variant's DS, mean over its seeds, from its evaluations in the mode the skills drive in
    (recurrent, or a privileged row's) without imagining; from all its evaluations where it has none
    of those; NaN without any."""
    if "driving_score" not in frame:
        return math.nan
    rows = frame[frame["variant"] == variant]
    chosen = rows[rows["mode"].isin(DS_MODES) & (rows["imagination_ratio"] == 0)]
    return float((chosen if len(chosen) else rows)["driving_score"].mean())


def _cells(summary: pd.DataFrame, d: _Dialect) -> tuple[list[str], list[list[str]], set[int]]:
    """Header, body and the body rows a rule goes above: learned rows first, then the Expert."""
    names = list(dict.fromkeys(summary["skill"]))
    firsts = summary.drop_duplicates("variant").reset_index(drop=True)
    expert = _is_expert(firsts)
    body = []
    for i in [*firsts.index[~expert], *firsts.index[expert]]:
        row = firsts.loc[i]
        ds = row["driving_score"]
        cells = [d.escape(str(row["label"])), f"{ds:.1f}" if math.isfinite(ds) else d.missing]
        by_skill = {r["skill"]: r for _, r in summary[summary["variant"] == row["variant"]].iterrows()}
        for name in names:
            r = by_skill[name]
            cells.append(d.missing if not r["n"] else
                         f"{r['passes']}/{r['n']}, {100 * r['rate']:.0f}{d.escape(' %')} "
                         f"[{100 * r['low']:.1f}, {100 * r['high']:.1f}]")
        body.append(cells)
    rules = {int((~expert).sum())} if expert.any() and not expert.all() else set()
    return ["", "DS", *(d.escape(n) for n in names)], body, rules


def caption(profile: str | None) -> str:
    """What the table shows and what its n counts."""
    return ("Skills: passes / n pooled over a row's models (one per training seed; a privileged row drives once, "
            "its instances fix their worlds), the pass rate and its Wilson 95 % interval"
            + (f", profile {profile}" if profile else "") + "; DS: the row's driving score, mean over its seeds "
            "(docs/skills.md).")


def skills_files(summary: pd.DataFrame, note: str, profile: str | None) -> dict[str, str]:
    """<name>.md, .tex and .csv of a pooled summary (`pooled`)."""
    text = caption(profile)
    return {".md": f"<!-- {note} -->\n" + _markdown(*_cells(summary, _MARKDOWN)[:2]) + f"\n{text}\n",
            ".tex": f"% {note}\n% {text}\n" + _latex(*_cells(summary, _LATEX)),
            ".csv": summary.to_csv(index=False)}
