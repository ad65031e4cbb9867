"""benchmark.report on hand-made evaluation frames whose statistics are known in advance."""

from __future__ import annotations

import json
import math
from dataclasses import replace
from pathlib import Path

import pandas as pd
import pytest
from scipy import stats as scipy_stats

from benchmark.report.reference import reference_summary
from benchmark.report.outputs import render_spec
from benchmark.report.stats import summarise
from benchmark.report.tables import best_rows, compare, compare_markdown, escape_latex, latex, markdown
from benchmark.specs.paper_reference import load_reference
from benchmark.specs.schema import validate

T_975_2 = 4.303  # Student t, 95 % two-sided, 2 degrees of freedom, from a printed table


def evaluations(variant: str, scores: list[float], mode: str = "recurrent", ratio: float = 0.0,
                **metrics: list[float]) -> list[dict]:
    """One row per seed: the driving score and any other metrics given per seed."""
    return [{"variant": variant, "label": variant, "seed": seed, "mode": mode, "imagination_ratio": ratio,
             "driving_score": score, **{k: v[seed] for k, v in metrics.items()}}
            for seed, score in enumerate(scores)]


def labelled(frame: pd.DataFrame, metrics: list[str]) -> pd.DataFrame:
    """A by-variant summary with the variant name as its label, as render gives tables."""
    summary = summarise(frame, ["variant"], metrics, {"variant": "mile"})
    summary.insert(1, "label", summary["variant"])
    return summary


def body(tex: str) -> list[str]:
    """The lines of a tabular between the header's rule and \\bottomrule."""
    lines = tex.splitlines()
    return lines[lines.index(r"\midrule") + 1:lines.index(r"\bottomrule")]


# --- stats -------------------------------------------------------------------

def test_mean_std_and_t_interval_by_hand():
    s = summarise(pd.DataFrame(evaluations("mile", [1.0, 2.0, 3.0])), ["variant"], ["driving_score"], None)
    row = s.iloc[0]
    assert row["driving_score_n"] == 3
    assert row["driving_score_mean"] == pytest.approx(2.0)
    assert row["driving_score_std"] == pytest.approx(1.0)  # ddof=1: sqrt((1 + 0 + 1) / 2)
    half = T_975_2 * 1.0 / math.sqrt(3)
    assert row["driving_score_ci_low"] == pytest.approx(2.0 - half, abs=1e-3)
    assert row["driving_score_ci_high"] == pytest.approx(2.0 + half, abs=1e-3)
    assert math.isnan(row["driving_score_p"])  # no baseline, no test


def test_welch_p_against_scipy():
    frame = pd.DataFrame(evaluations("mile", [1.0, 2.0, 3.0]) + evaluations("no_3d", [2.0, 4.0, 7.0]))
    s = summarise(frame, ["variant"], ["driving_score"], {"variant": "mile"})
    welch = scipy_stats.ttest_ind([2.0, 4.0, 7.0], [1.0, 2.0, 3.0], equal_var=False).pvalue
    student = scipy_stats.ttest_ind([2.0, 4.0, 7.0], [1.0, 2.0, 3.0], equal_var=True).pvalue
    assert s.loc[1, "driving_score_p"] == pytest.approx(welch)
    assert abs(welch - student) > 1e-3  # the variances differ, so Student's test would be caught
    assert math.isnan(s.loc[0, "driving_score_p"])  # the baseline is not tested against itself


def test_one_seed_has_no_std_interval_or_test():
    frame = pd.DataFrame(evaluations("mile", [1.0, 2.0, 3.0]) + evaluations("expert", [88.0]))
    row = summarise(frame, ["variant"], ["driving_score"], {"variant": "mile"}).iloc[1]
    assert (row["driving_score_n"], row["driving_score_mean"]) == (1, 88.0)
    for stat in ("std", "ci_low", "ci_high", "p"):
        assert math.isnan(row[f"driving_score_{stat}"])


def test_groups_keep_spec_order_and_baseline_matches_the_other_keys():
    frame = pd.DataFrame(evaluations("no_3d", [5.0, 6.0, 9.0], "reset") + evaluations("mile", [1.0, 2.0, 3.0], "reset")
                         + evaluations("mile", [10.0, 11.0, 13.0]) + evaluations("no_3d", [4.0, 8.0, 9.0]))
    s = summarise(frame, ["variant", "mode"], ["driving_score"], {"variant": "mile"})
    assert list(zip(s["variant"], s["mode"])) == [("no_3d", "reset"), ("mile", "reset"), ("mile", "recurrent"),
                                                  ("no_3d", "recurrent")]
    same_mode = scipy_stats.ttest_ind([4.0, 8.0, 9.0], [10.0, 11.0, 13.0], equal_var=False).pvalue
    assert s.loc[3, "driving_score_p"] == pytest.approx(same_mode)


def test_unmeasured_metric_is_missing_not_zero():
    frame = pd.DataFrame(evaluations("mile", [1.0, 2.0], inference_hz=[40.0, 44.0])
                         + evaluations("expert", [88.0, 89.0]))
    s = summarise(frame, ["variant"], ["inference_hz", "bev_iou"], None)
    assert s.loc[0, "inference_hz_mean"] == pytest.approx(42.0)
    assert s.loc[1, "inference_hz_n"] == 0 and math.isnan(s.loc[1, "inference_hz_mean"])
    assert s.loc[0, "bev_iou_n"] == 0  # no such column at all


def test_pooling_two_modes_into_one_row_is_an_error():
    frame = pd.DataFrame(evaluations("mile", [1.0, 2.0], "reset") + evaluations("mile", [3.0, 4.0]))
    with pytest.raises(ValueError, match="several rows for one seed"):
        summarise(frame, ["variant"], ["driving_score"], None)


# --- tables ------------------------------------------------------------------

def test_best_in_bold_is_never_the_expert_and_the_expert_sits_below_a_rule():
    frame = pd.DataFrame(evaluations("no_3d", [40.0, 41.0, 42.0]) + evaluations("mile", [60.0, 61.0, 62.0])
                         + evaluations("expert", [88.0, 88.0, 91.0]))
    tex = latex(labelled(frame, ["driving_score"]), ["driving_score"])
    rows = body(tex)
    assert rows == [r"no\_3d & 41.0 $\pm$ 1.0 \\", r"mile & \textbf{61.0 $\pm$ 1.0} \\", r"\midrule",
                    r"expert & 89.0 $\pm$ 1.7 \\"]
    assert tex.count(r"\textbf") == 1
    assert "**61.0 ± 1.0**" in markdown(labelled(frame, ["driving_score"]), ["driving_score"])


def test_lower_is_better_bolds_the_minimum_and_precision_follows_the_metric():
    frame = pd.DataFrame(
        evaluations("mile", [60.0, 61.0, 62.0], red_light_per_km=[0.5, 0.6, 0.7], reward=[7000.0, 7600.0, 8200.0])
        + evaluations("no_3d", [40.0, 41.0, 42.0], red_light_per_km=[0.1, 0.2, 0.3], reward=[100.0, 200.0, 300.0])
        + evaluations("expert", [88.0, 88.0, 88.0], red_light_per_km=[0.0, 0.0, 0.0], reward=[9000.0] * 3))
    summary = labelled(frame, ["driving_score", "red_light_per_km", "reward"])
    assert best_rows(summary, "red_light_per_km") == {1}  # no_3d, not the expert's 0.0
    assert best_rows(summary, "driving_score") == {0}
    tex = latex(summary, ["driving_score", "red_light_per_km", "reward"])
    assert r"\textbf{0.20 $\pm$ 0.10}" in tex
    assert r"\textbf{7600 $\pm$ 600}" in tex


def test_latex_escaping_of_labels():
    assert escape_latex("no_3d & 50% #1") == r"no\_3d \& 50\% \#1"
    frame = pd.DataFrame(evaluations("mile", [1.0, 2.0]))
    summary = summarise(frame, ["variant"], ["driving_score"], None)
    summary.insert(1, "label", ["a_b & 30 %"])
    assert body(latex(summary, ["driving_score"]))[0].startswith(r"a\_b \& 30 \% & ")


def write_reference(directory: Path, name: str, rows: list[dict], columns: dict[str, str]) -> None:
    (directory / f"{name}.json").write_text(json.dumps(
        {"id": name, "spec": "t", "title": "", "source": "", "note": "", "columns": columns, "rows": rows}))


PAPER_ROWS = [
    {"variant": "cilrs", "label": "CILRS", "metrics": {"driving_score": {"mean": 7.8, "std": 0.3}}},
    {"variant": "mile", "label": "MILE", "metrics": {"driving_score": {"mean": 61.1, "std": 3.2},
                                                     "reward": {"mean": 7621, "std": 460}}},
    {"variant": "expert", "label": "Expert", "metrics": {"driving_score": {"mean": 88.4, "std": None},
                                                         "reward": {"mean": 8694}}},
]


def test_paper_vs_ours_matches_rows_and_gives_ratios_to_the_expert(tmp_path):
    write_reference(tmp_path, "paper", PAPER_ROWS, {"driving_score": "Driving Score", "reward": "Reward"})
    paper = reference_summary(load_reference("paper", tmp_path), ["variant"])
    assert math.isnan(paper.loc[2, "driving_score_std"]) and math.isnan(paper.loc[2, "reward_std"])
    frame = pd.DataFrame(evaluations("mile", [59.0, 60.0, 61.0]) + evaluations("no_3d", [1.0, 2.0, 3.0])
                         + evaluations("expert", [79.0, 80.0, 81.0]))
    comparison = compare(labelled(frame, ["driving_score"]), paper, ["variant"], ["driving_score"])
    assert list(comparison["variant"]) == ["mile", "expert"]  # cilrs is only the paper's, no_3d only ours
    mile = comparison.iloc[0]
    assert mile["paper_mean"] == 61.1 and mile["ours_mean"] == pytest.approx(60.0)
    assert mile["paper_ratio"] == pytest.approx(61.1 / 88.4)
    assert mile["ours_ratio"] == pytest.approx(0.75)
    assert comparison.iloc[1]["ours_ratio"] == pytest.approx(1.0)
    row = "| mile | Driving Score | 61.1 ± 3.2 | 60.0 ± 1.0 | 0.69 | 0.75 |"
    assert row in compare_markdown(comparison, ["variant"])


# --- render ------------------------------------------------------------------

def make_spec(render: list[dict], modes: list[str] = ("recurrent",), ratios: list[float] = (0.0,)):
    return validate({
        "spec": "t", "version": 1, "reproduces": "Table 2",
        "variants": [{"name": "mile", "label": "MILE"}, {"name": "no_3d", "label": "No 3D"},
                     {"name": "expert", "agent": "expert", "label": "Expert"}],
        "eval": {"modes": list(modes), "imagination_ratios": list(ratios)},
        "render": render,
    })


def with_reference(spec, name: str):
    """The first render compared with reference `name`: validate checks a reference against the
    repo's paper_tables/reference, and the tests use their own."""
    return replace(spec, render=(replace(spec.render[0], reference=name), *spec.render[1:]))


def written_names(paths: list[Path], out: Path) -> set[str]:
    assert all(p.parent == out and p.stat().st_size > 0 for p in paths)
    assert {p.name for p in out.iterdir()} == {p.name for p in paths}  # no temp file left behind
    return {p.name for p in paths}


def test_render_spec_writes_the_table_its_comparison_and_the_breakdown(tmp_path):
    write_reference(tmp_path, "paper", PAPER_ROWS, {"driving_score": "Driving Score", "reward": "Reward"})
    spec = with_reference(make_spec([{"kind": "table", "name": "table2"},
                                     {"kind": "breakdown", "name": "table5", "metrics": ["red_light_per_km"]}]),
                          "paper")
    per_km = {"red_light_per_km": [0.1, 0.2, 0.3]}
    frame = pd.DataFrame(evaluations("mile", [59.0, 60.0, 61.0], **per_km)
                         + evaluations("no_3d", [1.0, 2.0, 3.0], **per_km)
                         + evaluations("expert", [79.0, 80.0, 81.0], **per_km))
    for row in frame.index:
        frame.loc[row, ["route_completion", "infraction_penalty", "reward", "norm_reward"]] = [90.0, 60.0, 7000.0, 0.6]
    out = tmp_path / "out"
    paths = render_spec(spec, frame, out, tmp_path)
    expected = {f"table2{s}" for s in (".tex", ".md", ".csv", "_paper_vs_ours.tex", "_paper_vs_ours.md",
                                       "_paper_vs_ours.csv")}
    expected |= {f"table5{s}" for s in (".tex", ".md", ".csv", ".png", ".pdf", "_plotted.csv")}
    assert written_names(paths, out) == expected
    tex = (out / "table2.tex").read_text()
    assert all(rule in tex for rule in (r"\toprule", r"\midrule", r"\bottomrule"))
    rows = body(tex)
    assert [line.split(" & ")[0] for line in rows] == ["MILE", "No 3D", r"\midrule", "Expert"]
    assert (out / "table5.png").read_bytes().startswith(b"\x89PNG")
    assert (out / "table5.pdf").read_bytes().startswith(b"%PDF")
    csv = pd.read_csv(out / "table2.csv")
    assert list(csv["label"]) == ["MILE", "No 3D", "Expert"] and "driving_score_ci_high" in csv
    assert "0.75" in (out / "table2_paper_vs_ours.md").read_text()


def test_rows_by_mode_get_paper_labels_and_the_first_group_as_baseline(tmp_path):
    spec = make_spec([{"kind": "table", "name": "table3", "rows": ["mode"], "metrics": ["driving_score"]}],
                     modes=["reset", "recurrent", "recurrent_noise"])
    frame = pd.DataFrame(evaluations("mile", [60.0, 61.0, 63.0], "reset") + evaluations("mile", [62.0, 62.5, 61.0])
                         + evaluations("mile", [48.0, 49.0, 50.0], "recurrent_noise"))
    render_spec(spec, frame, tmp_path, tmp_path)
    csv = pd.read_csv(tmp_path / "table3.csv")
    assert list(csv["label"]) == ["Reset state", "Fully recurrent", "Recurrent+noise"]
    assert math.isnan(csv.loc[0, "driving_score_p"])
    reset_vs_recurrent = scipy_stats.ttest_ind([62.0, 62.5, 61.0], [60.0, 61.0, 63.0], equal_var=False).pvalue
    assert csv.loc[1, "driving_score_p"] == pytest.approx(reset_vs_recurrent)


@pytest.mark.parametrize("render, modes, ratios, labels", [
    ({"kind": "bars", "name": "figure3", "x": "variant", "hue": "mode", "metrics": ["reward"]},
     ["reset", "recurrent"], [0.0], ["MILE, Reset state", "MILE, Fully recurrent"]),
    ({"kind": "lines", "name": "figure4", "x": "imagination_ratio", "hue": "variant",
      "metrics": ["driving_score", "bev_iou"]}, ["recurrent"], [0.0, 0.3], ["0 %, MILE", "30 %, MILE"]),
])
def test_render_spec_plots_with_the_paper_overlaid(tmp_path, render, modes, ratios, labels):
    paper = [{"variant": "mile", "label": "MILE", "mode": m, "imagination_ratio": q,
              "metrics": {"reward": {"mean": 7600}, "driving_score": {"mean": 65.8}, "bev_iou": {"mean": 43.8}}}
             for m in modes for q in [*ratios, 0.6]]
    write_reference(tmp_path, "paper", paper, {"reward": "Reward", "driving_score": "DS", "bev_iou": "IoU"})
    spec = with_reference(make_spec([render], modes=modes, ratios=ratios), "paper")
    frame = pd.DataFrame([row | {"reward": 7000.0 + row["seed"], "bev_iou": 40.0}
                          for m in modes for q in ratios for row in evaluations("mile", [60.0, 61.0, 62.0], m, q)])
    out = tmp_path / "out"
    names = written_names(render_spec(spec, frame, out, tmp_path), out)
    stem = render["name"]
    assert names == {f"{stem}{s}" for s in (".tex", ".md", ".csv", ".png", ".pdf", "_plotted.csv",
                                             "_paper_vs_ours.tex", "_paper_vs_ours.md", "_paper_vs_ours.csv")}
    assert list(pd.read_csv(out / f"{stem}.csv")["label"]) == labels
    assert (out / f"{stem}.png").read_bytes().startswith(b"\x89PNG")
    assert "**" not in (out / f"{stem}.md").read_text()  # a plot's rows do not compete for bold


def test_a_plot_draws_rewards_as_a_ratio_to_each_ones_expert_with_route_intervals(tmp_path):
    """Figure 3's bars: our rewards over our expert's, the paper's over the paper's (different
    scales), the expert not drawn; error bars are the per-route bootstrap's intervals."""
    from benchmark.report import bootstrap
    from benchmark.report.plots import relative

    paper = [{"variant": "mile", "label": "MILE", "mode": "recurrent", "metrics": {"reward": {"mean": 7532}}},
             {"variant": "expert", "label": "Expert", "mode": "privileged", "metrics": {"reward": {"mean": 8694}}}]
    write_reference(tmp_path, "paper", paper, {"reward": "Reward"})
    spec = with_reference(make_spec([{"kind": "bars", "name": "figure3", "x": "variant", "hue": "mode",
                                      "metrics": ["reward"], "relative_to": "expert"}]), "paper")
    frame = pd.DataFrame([row | {"reward": -100.0 - 10 * row["seed"]} for row in evaluations("mile", [60.0, 61.0, 62.0])]
                         + [row | {"reward": 250.0} for row in evaluations("expert", [100.0] * 3, "privileged")])
    routes = pd.DataFrame([{"variant": v, "seed": seed, "mode": m, "imagination_ratio": 0.0, "town": "Town05",
                            "route": f"r{r}", "weather": "WetSunset", "repeat": 0,
                            "reward": base - 10 * seed + (5.0 if r else -5.0)}
                           for v, m, base in (("mile", "recurrent", -100.0), ("expert", "privileged", 250.0))
                           for seed in range(3) for r in range(2)])
    out = tmp_path / "out"
    render_spec(spec, frame, out, tmp_path, routes, "ci")
    drawn = pd.read_csv(out / "figure3_plotted.csv")
    assert list(drawn["variant"]) == ["mile"]  # the expert is the denominator, not a bar
    assert drawn.loc[0, "reward_mean"] == pytest.approx(-110.0 / 250.0)
    interval = bootstrap.row_statistics(routes[routes["variant"] == "mile"], ["variant", "mode"], "reward", None)
    assert drawn.loc[0, "reward_ci_low"] == pytest.approx(interval.loc[0, "mean_low"] / 250.0)
    assert drawn.loc[0, "reward_ci_high"] == pytest.approx(interval.loc[0, "mean_high"] / 250.0)
    theirs = relative(reference_summary(load_reference("paper", tmp_path), ["variant", "mode"]), ["reward"], "expert")
    assert list(theirs["variant"]) == ["mile"] and theirs.loc[0, "reward_mean"] == pytest.approx(7532 / 8694)
    with pytest.raises(ValueError, match="positive"):
        relative(frame.assign(reward_mean=-1.0), ["reward"], "expert")


def test_relative_to_must_name_a_variant_and_a_plot():
    from benchmark.specs.schema import SpecError

    with pytest.raises(SpecError, match="relative_to"):
        make_spec([{"kind": "bars", "name": "f", "metrics": ["reward"], "relative_to": "nobody"}])
    with pytest.raises(SpecError, match="relative_to: only a plot"):
        make_spec([{"kind": "table", "name": "t", "relative_to": "expert"}])


def test_the_summary_puts_the_papers_scores_beside_ours_for_each_rendered_table():
    """benchmark.report.summary on the committed ci tables: every table with per-route statistics,
    in the paper's order, each row's figures as its CSVs hold them."""
    from benchmark.report.summary import summary

    tables = Path(__file__).parent.parent / "paper_tables"
    text = summary(tables, "ci")
    titles = [line.split(" (")[0] for line in text.splitlines() if line.startswith(("Table", "Figure"))]
    assert titles[:2] == ["Table 1", "Table 2"] and titles == sorted(titles, key=lambda t: int(t.split()[1]))
    scores = pd.read_csv(tables / "components/ci/table2_paper_vs_ours.csv").query("metric == 'driving_score'")
    stats = pd.read_csv(tables / "components/ci/table2_stats.csv").set_index("variant")
    block = text.split("Table 2 (")[1].split("\n\n")[1].splitlines()[2:]
    assert len(block) == len(scores)
    for line, row in zip(block, scores.itertuples()):
        cells = [c.strip() for c in line.strip("|").split("|")]
        assert cells[0] == row.label and cells[1] == f"{row.paper_mean:.1f} ± {row.paper_std:.1f}"
        assert cells[2].startswith(f"{row.ours_mean:.1f} ± {row.ours_std:.1f}")
        s = stats.loc[row.variant]
        assert cells[3].startswith(f"{s['iqm']:.1f} [")
        assert ("not told apart" in cells[4]) == (not math.isnan(s["diff"]) and not s["told_apart"])
