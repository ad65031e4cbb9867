"""The regression check's comparison logic on hand-made snapshots (nothing is trained or driven):
tolerances, missing metrics, units and references, the failure table and `--update`'s report."""

from __future__ import annotations

import copy
import json
import math
from pathlib import Path

import pytest

from benchmark import regression
from benchmark.regression import TOLERANCES, Row, Tolerance, check, compare, snapshot, update, write_reference
from benchmark.config import compose
from benchmark.specs.paths import REPO, SPECS_DIR
from benchmark.specs.plan import expand
from benchmark.specs.schema import load_spec

REFERENCES = REPO / "results" / "reference" / regression.PROFILE


def snap(spec: str = "components", **metrics: float) -> dict:
    train = {"final_loss": 0.5, "val_action_l1": 0.02, "val_kl": 50.0, "val_bev_iou": 0.3, "val_steer_corr": 0.6}
    train.update(metrics)
    return {"spec": spec, "spec_version": 1, "seeds": [0],
            "git": {"commit": "0123456789abcdef", "dirty": False},
            "units": {"collect data 0": {"hash": "c0", "metrics": {"shards": 8, "frames": 320}},
                      "train mile seed 0": {"hash": "t0", "metrics": train},
                      "evaluate mile seed 0 recurrent r=0 WetSunset":
                          {"hash": "e0", "metrics": {"driving_score": 34.7, "red_light_per_km": 0.0}}}}


def failing(rows: list[Row]) -> list[tuple[str, str]]:
    return [(r.unit, r.metric) for r in rows if not r.ok]


def test_tolerance_is_absolute_plus_relative_and_nan_equals_only_nan():
    t = Tolerance(abs=0.1, rel=0.01)
    assert t.allows(10.0, 10.2) and t.allows(10.0, 9.8)  # 0.1 + 0.01 * 10
    assert not t.allows(10.0, 10.21) and not t.allows(0.0, 0.11)
    assert Tolerance(0).allows(8, 8) and not Tolerance(0).allows(8, 9)
    assert t.allows(math.nan, math.nan) and not t.allows(math.nan, 1.0) and not t.allows(1.0, math.nan)
    assert Tolerance(1e-6, 1e-4).text() == "±1e-06 + 1e-04 rel" and Tolerance(0).text() == "±0"


def test_every_compared_metric_has_a_tolerance_and_timing_is_not_compared():
    assert "inference_hz" not in TOLERANCES  # wall-clock: differs run to run
    for key in ("final_loss", "val_action_l1", "val_kl", "val_bev_iou", "driving_score", "route_completion",
                "infraction_penalty", "red_light_per_km", "vehicle_collision_per_km", "shards", "frames"):
        assert key in TOLERANCES and TOLERANCES[key].unit


def test_an_identical_run_matches_and_a_moved_metric_fails():
    assert failing(compare(snap(), snap())) == []
    within = TOLERANCES["val_kl"].rel * 50.0 / 2
    assert failing(compare(snap(), snap(val_kl=50.0 + within))) == []
    assert failing(compare(snap(), snap(val_kl=50.5))) == [("train mile seed 0", "val_kl")]
    now = snap()
    now["units"]["collect data 0"]["metrics"]["frames"] = 319  # counts are exact
    assert failing(compare(snap(), now)) == [("collect data 0", "frames")]
    timing = snap()
    timing["units"]["evaluate mile seed 0 recurrent r=0 WetSunset"]["metrics"]["inference_hz"] = 300.0
    assert len(compare(snap(), timing)) == 9  # a metric without a tolerance is not compared


def test_a_metric_or_unit_missing_on_either_side_fails():
    now = snap()
    del now["units"]["train mile seed 0"]["metrics"]["val_bev_iou"]
    now["units"]["evaluate mile seed 0 recurrent r=0 WetSunset"]["metrics"]["route_completion"] = 80.0
    rows = compare(snap(), now)
    assert failing(rows) == [("train mile seed 0", "val_bev_iou"),
                             ("evaluate mile seed 0 recurrent r=0 WetSunset", "route_completion")]
    bad = {(r.metric): (r.reference, r.now) for r in rows if not r.ok}
    assert bad == {"val_bev_iou": (0.3, None), "route_completion": (None, 80.0)}
    gone = snap()
    del gone["units"]["train mile seed 0"]
    assert len(failing(compare(snap(), gone))) == 5  # each of its metrics, reported missing
    zero = snap()
    del zero["units"]["evaluate mile seed 0 recurrent r=0 WetSunset"]["metrics"]["red_light_per_km"]
    assert failing(compare(snap(), zero)) == [("evaluate mile seed 0 recurrent r=0 WetSunset", "red_light_per_km")]


def test_check_reports_missing_reference_failure_table_and_success_count(tmp_path):
    code, text = check(tmp_path, {"components": snap()})
    assert code == 2 and "no reference for components" in text and "--update" in text
    write_reference(tmp_path, snap())
    code, text = check(tmp_path, {"components": snap()})
    assert code == 0 and "all 9 metrics of 3 units" in text and "components from commit 0123456789" in text
    code, text = check(tmp_path, {"components": snap(val_kl=0.0, final_loss=0.25)})
    assert code == 1 and "2 of 9 metrics out of tolerance" in text
    table = text.splitlines()[2:6]
    assert table[0].split() == ["unit", "metric", "reference", "now", "now", "-", "ref", "tolerance"]
    assert table[2].split() == ["components:", "train", "mile", "seed", "0", "final_loss", "[loss]", "0.5", "0.25",
                                "-0.25", "±1e-06", "+", "1e-04", "rel"]
    assert table[3].split()[5:9] == ["val_kl", "[nats]", "50", "0"]


def test_a_changed_config_hash_is_noted_but_only_metrics_decide(tmp_path):
    write_reference(tmp_path, snap())
    now = snap()
    now["units"]["train mile seed 0"]["hash"] = "t1"
    code, text = check(tmp_path, {"components": now})
    assert code == 0 and "the config of 1 unit(s) changed since the reference (commit 0123456789)" in text


def test_the_reference_file_round_trips_one_line_per_unit(tmp_path):
    data = snap()
    write_reference(tmp_path, data)
    path = tmp_path / "components.json"
    assert json.loads(path.read_text()) == data
    assert sum('"hash"' in line for line in path.read_text().splitlines()) == 3
    assert not list(tmp_path.glob(".*.tmp"))


def test_update_writes_the_fresh_run_and_says_what_changed(tmp_path):
    assert update(tmp_path, {"components": snap()}) == "components: new reference, 3 units, 9 metrics"
    text = update(tmp_path, {"components": snap(val_kl=0.0)})
    assert "components: 1 of 9 metrics changed, 1 beyond tolerance" in text
    assert "val_kl [nats]" in text and "50" in text and "-50" in text
    assert json.loads((tmp_path / "components.json").read_text())["units"]["train mile seed 0"]["metrics"]["val_kl"] == 0.0
    assert update(tmp_path, {"components": snap(val_kl=0.0)}) == "components: 0 of 9 metrics changed"


def test_main_fails_then_updates_then_passes(tmp_path, monkeypatch, capsys):
    fresh = {"components": snap(), "deployment": snap("deployment")}
    monkeypatch.setattr(regression, "run_fresh", lambda work, max_parallel, specs: copy.deepcopy(fresh))
    args = ["--reference", str(tmp_path / "ref")]
    assert regression.main(args) == 2
    assert regression.main([*args, "--update"]) == 0
    assert sorted(p.name for p in (tmp_path / "ref").iterdir()) == ["components.json", "deployment.json"]
    assert regression.main(args) == 0
    assert "OK: all 18 metrics of 6 units (components, deployment)" in capsys.readouterr().out
    fresh["deployment"]["units"]["evaluate mile seed 0 recurrent r=0 WetSunset"]["metrics"]["driving_score"] = 30.0
    assert regression.main(args) == 1
    out = capsys.readouterr().out
    assert "REGRESSION: 1 of 18 metrics out of tolerance" in out
    assert "deployment: evaluate mile seed 0 recurrent r=0 WetSunset  driving_score [%]" in out


def test_bad_arguments_exit_2_before_running(tmp_path, monkeypatch):
    monkeypatch.setattr(regression, "run_fresh", lambda work, max_parallel, specs: pytest.fail("must not run"))
    (tmp_path / "old.json").write_text("{}")
    assert regression.main(["--keep", str(tmp_path), "--reference", str(tmp_path / "ref")]) == 2  # not fresh
    assert regression.main(["--max-parallel", "0", "--reference", str(tmp_path / "ref")]) == 2


def test_snapshot_keeps_compared_metrics_and_names_collections_by_position(tmp_path):
    plan = expand(load_spec(SPECS_DIR / "deployment.yaml"), "ci", (0,))
    for unit in plan.all():
        metrics = {"frames": 320, "shards": 8} if unit.stage == "collect" else {"val_kl": 1.0, "steps": 150} \
            if unit.stage == "train" else {"driving_score": 50.0, "inference_hz": 300.0}
        (tmp_path / f"{unit.id}.json").write_text(json.dumps({"status": "done", "metrics": metrics}))
    data = snapshot(plan, tmp_path)
    assert data["spec"] == "deployment" and data["seeds"] == list(regression.SEEDS) and "commit" in data["git"]
    assert list(data["units"])[:2] == ["collect data 0", "train mile seed 0"]
    assert data["units"]["train mile seed 0"] == {"hash": plan.units["train"][0].key, "metrics": {"val_kl": 1.0}}
    assert all(u["metrics"] == {"driving_score": 50.0} for n, u in data["units"].items() if n.startswith("evaluate"))


@pytest.mark.parametrize("spec", regression.SPECS)
def test_the_committed_reference_covers_every_unit_of_the_check(spec):
    """The committed reference was made from this spec and seeds: the same units, every metric with
    a tolerance (a spec edit that adds or drops units needs `--update`)."""
    ref = json.loads((REFERENCES / f"{spec}.json").read_text())
    plan = expand(load_spec(SPECS_DIR / f"{spec}.yaml"), regression.PROFILE, regression.SEEDS)
    assert ref["spec"] == spec and ref["seeds"] == list(regression.SEEDS) and ref["git"]["commit"]
    assert list(ref["units"]) == [regression.label(plan, u) for u in plan.all()]
    assert all(set(u["metrics"]) <= set(TOLERANCES) and u["metrics"] for u in ref["units"].values())


def test_one_reference_folder_serves_every_cpu():
    assert REFERENCES == Path(regression.parser().get_default("reference"))
    assert sorted(p.name for p in REFERENCES.iterdir()) == [f"{spec}.json" for spec in sorted(regression.SPECS)]
    assert compose(["profile=ci"]).kernels == "portable"
