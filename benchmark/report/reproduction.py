"""Which of the paper's claims the suite reproduces, per profile, from the committed records:
docs/reproduction.md.

python -m benchmark.report.reproduction [--profiles ci,small] [--results results] [--out docs/reproduction.md]
    [--check]

Each claim is judged on the measure the paper's own evidence uses (Table 2's components differ
little in DS and much in reward, so C2 and C3 rest on reward; Table 3's on DS and Hz), by the
per-route paired difference of benchmark.report.bootstrap (the runs of the same training seed
and traffic paired within each route and weather, 95 % stratified-bootstrap interval): reproduced
where every comparison the claim makes is told apart from 0 on the paper's side, contradicted
where one is told apart on the other side, else not told apart at this n. `--check` exits 1 when
the page differs from what the records give (a test runs it).
"""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import pandas as pd

from benchmark.report.bootstrap import n_text, row_statistics
from benchmark.report.frame import evaluations_from_records, routes_from_records
from benchmark.specs.paper_reference import load_reference
from benchmark.specs.paths import REFERENCE_DIR, SPECS_DIR
from benchmark.specs.plan import expand
from benchmark.specs.schema import load_spec

REPRODUCED, CONTRADICTED, UNTOLD, MISSING = "reproduced", "contradicted", "not told apart at this n", "no records"
ROW = ["variant", "mode", "imagination_ratio"]


def _num(x: float, sign: str = "+") -> str:
    """A difference as a table prints it: whole numbers from 100 on (rewards), else 3 digits."""
    return f"{x:{sign},.0f}" if abs(x) >= 100 else f"{x:{sign}.3g}"


@dataclass
class Comparison:
    """One row against its reference on one metric, with the side the paper puts it on."""
    text: str  # "No 3D − MILE, reward"
    paper: float  # the paper's difference
    diff: float
    low: float
    high: float
    n: str
    expect: int  # -1: the paper has the row below its reference, +1 above, 0: not apart (a match)

    @property
    def verdict(self) -> str:
        if math.isnan(self.diff):
            return MISSING
        apart = self.low > 0 or self.high < 0
        if self.expect == 0:  # a match holds while the interval holds 0
            return UNTOLD if apart else REPRODUCED
        if not apart:
            return UNTOLD
        return REPRODUCED if (self.diff > 0) == (self.expect > 0) else CONTRADICTED

    def cell(self) -> str:
        if math.isnan(self.diff):
            return f"{self.text}: no records"
        return (f"{self.text}: paper {_num(self.paper)}, ours {_num(self.diff)} [{_num(self.low)}, {_num(self.high)}] "
                f"(n = {self.n})")


def _compared(text: str, paper: float, match: pd.DataFrame | None, expect: int) -> Comparison:
    """The comparison of the row_statistics row `match` (its paired difference to its reference);
    one with no records where there is none."""
    if match is None or match.empty or math.isnan(match.iloc[0]["diff"]):
        return Comparison(text, paper, math.nan, math.nan, math.nan, "0", expect)
    s = match.iloc[0]
    c = {k: int(s[k]) for k in ("seeds", "routes", "weathers", "repeats")}
    return Comparison(text, paper, float(s["diff"]), float(s["diff_low"]), float(s["diff_high"]),
                      f"{n_text(c)} = {int(s['n'])}", expect)


@dataclass
class RateRatio:
    """A rate measured once per evaluation (inference Hz): no per-route pairing, so the ratio of the
    means, held to 'several times' as at least twice (reproduced) and at most once (contradicted)."""
    text: str
    paper: float
    ratio: float
    n: str

    @property
    def verdict(self) -> str:
        if math.isnan(self.ratio):
            return MISSING
        return REPRODUCED if self.ratio >= 2 else CONTRADICTED if self.ratio <= 1 else UNTOLD

    def cell(self) -> str:
        if math.isnan(self.ratio):
            return f"{self.text}: no records"
        return f"{self.text}: paper {self.paper:.3g}x, ours {self.ratio:.3g}x (n = {self.n})"


@dataclass(frozen=True)
class Claim:
    id: str
    text: str
    spec: str
    table: str  # the rendered table the verdict links
    compare: Callable[[Evidence], list[Comparison]]


class Evidence:
    """A spec's records at one profile: the per-route frame, the per-evaluation frame and the
    paper's reference values."""

    def __init__(self, spec: str, profile: str, results: Path) -> None:
        self.plan = expand(load_spec(SPECS_DIR / f"{spec}.yaml"), profile)
        folder = results / spec / profile
        self.routes = routes_from_records(self.plan, folder)
        # a rate per evaluation (red lights per km) paired by training seed within each weather
        evaluations = evaluations_from_records(self.plan, folder)
        self.evaluations = evaluations.assign(town="all", route=0, repeat=0) if not evaluations.empty else evaluations

    def paper(self, reference: str, metric: str, **row) -> float:
        for r in load_reference(reference, REFERENCE_DIR)["rows"]:
            if all(r.get(k) == v for k, v in row.items()) and metric in r["metrics"]:
                return float(r["metrics"][metric]["mean"])
        raise KeyError(f"{reference}: no row {row} with {metric}")

    def versus(self, text: str, row: dict, reference: dict, metric: str, paper: float, expect: int) -> Comparison:
        """`row` (variant, mode, imagination_ratio) minus `reference` on `metric`, paired per route."""
        frame = self.routes if metric in self.routes else self.evaluations
        if frame.empty or metric not in frame:
            return _compared(text, paper, None, expect)
        keys = [k for k in ROW if k in row or k in reference]
        want = [tuple(d.get(k, self._default(k)) for k in keys) for d in (row, reference)]
        chosen = frame[frame[keys].apply(tuple, axis=1).isin(want)]
        if chosen.empty:
            return _compared(text, paper, None, expect)
        stats = row_statistics(chosen, keys, metric, {k: reference.get(k, self._default(k)) for k in keys})
        return _compared(text, paper, stats[stats[keys].apply(tuple, axis=1) == want[0]], expect)

    def gap_versus(self, text: str, a: str, b: str, metric: str, paper: float, expect: int) -> Comparison:
        """Variant `a` minus variant `b` when recurrent, against the same gap in the reset state,
        paired per run (training seed and traffic) within each route and weather."""
        if self.routes.empty:
            return _compared(text, paper, None, expect)
        run = ["mode", "seed", "town", "route", "weather", "repeat"]
        wide = self.routes[self.routes["variant"].isin([a, b])].pivot_table(index=run, columns="variant",
                                                                          values=metric)
        if a not in wide or b not in wide:
            return _compared(text, paper, None, expect)
        gaps = (wide[a] - wide[b]).rename("gap").reset_index().rename(columns={"mode": "variant"})
        stats = row_statistics(gaps.dropna(), ["variant"], "gap", {"variant": "reset"})
        return _compared(text, paper, stats[stats["variant"] == "recurrent"], expect)

    @staticmethod
    def _default(key: str):
        return {"mode": "recurrent", "imagination_ratio": 0.0}.get(key)


def _c1(e: Evidence) -> list[Comparison]:
    mile = e.paper("table1", "driving_score", variant="mile")
    return [e.versus(f"{label} − MILE, DS", {"variant": v}, {"variant": "mile"}, "driving_score",
                     e.paper("table1", "driving_score", variant=v) - mile, -1)
            for v, label in (("cilrs", "CILRS"), ("lbc", "LBC"), ("transfuser", "TransFuser"), ("roach", "Roach"),
                             ("lav", "LAV"))]


def _component(variant: str, label: str) -> Callable[[Evidence], list[Comparison]]:
    def compare(e: Evidence) -> list[Comparison]:
        paper = e.paper("table2", "reward", variant=variant) - e.paper("table2", "reward", variant="mile")
        return [e.versus(f"{label} − MILE, reward", {"variant": variant}, {"variant": "mile"}, "reward", paper, -1)]
    return compare


def _c4(e: Evidence) -> list[Comparison]:
    ds = {m: e.paper("table3", "driving_score", mode=m) for m in ("reset", "recurrent", "recurrent_noise")}
    out = [e.versus("recurrent − reset state, DS", {"variant": "mile", "mode": "recurrent"},
                    {"variant": "mile", "mode": "reset"}, "driving_score", ds["recurrent"] - ds["reset"], 0),
           e.versus("recurrent + noise − recurrent, DS", {"variant": "mile", "mode": "recurrent_noise"},
                    {"variant": "mile", "mode": "recurrent"}, "driving_score", ds["recurrent_noise"] - ds["recurrent"],
                    -1)]
    hz, counts = {}, {}
    if "inference_hz" in e.evaluations:
        models = e.evaluations.groupby(["mode", "variant", "seed"])["inference_hz"].mean()  # over its weathers
        hz, counts = models.groupby(level="mode").mean(), models.groupby(level="mode").size()
    paper = e.paper("table3", "inference_hz", mode="recurrent") / e.paper("table3", "inference_hz", mode="reset")
    ratio = hz.get("recurrent", math.nan) / hz.get("reset", math.nan) if len(hz) else math.nan
    n = f"{int(counts.get('recurrent', 0))} + {int(counts.get('reset', 0))} models"
    return [*out, RateRatio("recurrent / reset state, inference Hz", paper, ratio, n)]


def _c5(e: Evidence) -> list[Comparison]:
    gap = {mode: e.paper("figure3", "reward", variant="64x48x48", mode=mode)
           - e.paper("figure3", "reward", variant="512x1x1", mode=mode) for mode in ("reset", "recurrent")}
    return [*(e.versus(f"64x48x48 − 512x1x1, {mode}, reward", {"variant": "64x48x48", "mode": mode},
                       {"variant": "512x1x1", "mode": mode}, "reward", gap[mode], -1) for mode in gap),
            e.gap_versus("that gap recurrent − reset, reward", "64x48x48", "512x1x1", "reward",
                         gap["recurrent"] - gap["reset"], -1)]


def _c6(e: Evidence) -> list[Comparison]:
    paper = e.paper("table5", "red_light_per_km", variant="res_75x120") \
        - e.paper("table5", "red_light_per_km", variant="res_600x960")
    return [e.versus("75x120 − 600x960, red lights per km", {"variant": "res_75x120", "mode": "recurrent"},
                     {"variant": "res_600x960", "mode": "recurrent"}, "red_light_per_km", paper, +1)]


def _c7(e: Evidence) -> list[Comparison]:
    def paper(v: str) -> float:
        return e.paper("figure4", "driving_score", variant=v, imagination_ratio=0.3) \
            - e.paper("figure4", "driving_score", variant=v, imagination_ratio=0.0)
    return [e.versus("MILE at 30 % imagined − at 0 %, DS", {"variant": "mile", "imagination_ratio": 0.3},
                     {"variant": "mile", "imagination_ratio": 0.0}, "driving_score", paper("mile"), 0),
            e.versus("one-frame model at 30 % − at 0 %, DS", {"variant": "one_frame", "imagination_ratio": 0.3},
                     {"variant": "one_frame", "imagination_ratio": 0.0}, "driving_score", paper("one_frame"), -1)]


CLAIMS = (
    Claim("C1", "MILE beats every baseline", "baselines", "table1", _c1),
    Claim("C2", "3D lifting matters", "components", "table2", _component("no_3d", "No 3D")),
    Claim("C3", "prior/posterior matching matters", "components", "table2", _component("no_kl", "No prior/post.")),
    Claim("C4", "recurrent deployment matches the reset state at several times its rate, and noise hurts",
          "deployment", "table3", _c4),
    Claim("C5", "larger spatial latent states hurt, more when recurrent", "latent_dim", "figure3", _c5),
    Claim("C6", "lower resolution brings more infractions, red lights first", "resolution", "table5", _c6),
    Claim("C7", "imagining up to 30 % of the frames keeps the score while the one-frame model collapses",
          "imagination", "figure4", _c7),
)


def judge(comparisons: list[Comparison]) -> str:
    verdicts = [c.verdict for c in comparisons]
    if all(v == MISSING for v in verdicts):
        return MISSING
    if CONTRADICTED in verdicts:
        return CONTRADICTED
    return REPRODUCED if all(v == REPRODUCED for v in verdicts) else UNTOLD


def page(profiles: list[str], results: Path) -> str:
    lines = ["# Which of the paper's claims reproduce", "",
             "Generated from the committed records by `python -m benchmark.report.reproduction` (do not edit).",
             "Each claim is judged on the measure the paper's evidence uses, by the per-route paired difference",
             "(the runs of the same training seed and traffic paired within each route and weather; 95 %",
             "stratified-bootstrap interval, n routes driven per row): *reproduced* where every comparison is told",
             "apart from 0 on the paper's side (a match: its interval holds 0), *contradicted* where one is told",
             "apart on the other side, else *not told apart at this n*. The ci profile's tiny models check the",
             "pipeline, not the claims.", ""]
    for profile in profiles:
        lines += [f"## Profile {profile}", "", "| claim | comparisons: the paper's difference, ours [95 % CI] | verdict |",
                  "|---|---|---|"]
        cache: dict[str, Evidence] = {}
        for claim in CLAIMS:
            evidence = cache.setdefault(claim.spec, Evidence(claim.spec, profile, results))
            comparisons = claim.compare(evidence)
            link = f"[{claim.table}](../paper_tables/{claim.spec}/{profile}/{claim.table}.md)"
            verdict = judge(comparisons)
            if verdict != MISSING:
                verdict = f"{verdict} ({link})"
            lines.append(f"| {claim.id}: {claim.text} | " + "<br>".join(c.cell() for c in comparisons)
                         + f" | {verdict} |")
        lines.append("")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m benchmark.report.reproduction", description=__doc__.splitlines()[0])
    ap.add_argument("--profiles", default="ci,small", help="comma-separated profiles (default ci,small)")
    ap.add_argument("--results", default="results", help="records folder (default results/)")
    ap.add_argument("--out", default="docs/reproduction.md", help="the page (default docs/reproduction.md)")
    ap.add_argument("--check", action="store_true", help="exit 1 if the page differs from what the records give")
    args = ap.parse_args(argv)
    text = page([p for p in args.profiles.split(",") if p], Path(args.results))
    out = Path(args.out)
    if args.check:
        same = out.exists() and out.read_text() == text
        print(f"{out}: {'matches' if same else 'differs from'} the records")
        return 0 if same else 1
    out.write_text(text)
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
