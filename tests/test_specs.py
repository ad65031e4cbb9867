"""Specs: validation before anything runs, the plans of the paper's specs, and the records'
atomicity and locking."""

from __future__ import annotations

import json
import multiprocessing as mp
from pathlib import Path

import pytest
import yaml

from benchmark.files import write_json
from benchmark.run import main, some_variants
from benchmark.specs.paths import SPECS_DIR
from benchmark.specs.plan import Unit, config_hash, expand
from benchmark.specs.records import read_json
from benchmark.specs.costs import CostModel, training_steps
from benchmark.specs.schema import load_spec
from benchmark.specs.units import Context, execute

PAPER_SPECS = ("baselines", "components", "deployment", "latent_dim", "imagination", "resolution", "train_town",
               "transfuser_setting", "lav_setting")

MINIMAL = {"spec": "t", "version": 1, "reproduces": "Table 2", "variants": [{"name": "mile"}],
           "render": [{"kind": "table", "name": "t"}]}


def write_spec(tmp_path: Path, data: dict) -> Path:
    path = tmp_path / "spec.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def test_every_paper_spec_is_valid():
    for name in PAPER_SPECS:
        spec = load_spec(SPECS_DIR / f"{name}.yaml")
        assert spec.spec == name and spec.seeds == (0, 1, 2)


@pytest.mark.parametrize("name,train,evaluate,modes", [
    ("latent_dim", 12, 54, ("reset", "recurrent")),  # 4 variants x 3 seeds; x 2 modes x 2 weathers; + the expert
    ("components", 18, 42, ("recurrent",)),  # 6 x 3; + the expert's 3 seeds, x 2 weathers
    ("deployment", 3, 18, ("reset", "recurrent", "recurrent_noise")),
    ("imagination", 6, 84, ("recurrent",)),  # each: 3 seeds x 7 ratios x 2 weathers
    ("resolution", 12, 30, ("recurrent",)),
])
def test_plans_of_the_paper_specs(name, train, evaluate, modes):
    plan = expand(load_spec(SPECS_DIR / f"{name}.yaml"), "ci")
    assert len(plan.units["train"]) == train
    assert len(plan.units["evaluate"]) == evaluate
    assert {u.payload["mode"] for u in plan.units["evaluate"] if "train" in u.payload} == set(modes)
    assert len({u.key for u in plan.all()}) == len(plan.all())  # every unit is distinct


def test_resolutions_collect_their_own_data():
    plan = expand(load_spec(SPECS_DIR / "resolution.yaml"), "ci")
    assert len(plan.units["collect"]) == 4


def test_changing_one_variant_changes_only_its_units():
    spec = load_spec(SPECS_DIR / "components.yaml")
    before = {u.name: u.key for u in expand(spec, "ci").all()}
    data = yaml.safe_load((SPECS_DIR / "components.yaml").read_text())
    data["variants"][3]["overrides"] = ["model.losses.kl=0.5"]  # no_kl
    from benchmark.specs.schema import _normalise, validate

    after = {u.name: u.key for u in expand(validate(_normalise(data)), "ci").all()}
    changed = {name for name in before if before[name] != after[name]}
    assert changed and all("no_kl" in name for name in changed)


def test_a_new_data_version_retrains_every_model(monkeypatch):
    """`DataConfig.version` is a code default, not a config key: a train unit's hash covers its
    data set's key, so a cached checkpoint of the old data never stands in for the new."""
    from dataclasses import replace

    import benchmark.specs.plan as plan

    spec = load_spec(SPECS_DIR / "components.yaml")

    def keys() -> dict[str, str]:  # train units and the evaluations of trained models (the expert's need none)
        units = expand(spec, "ci").units
        return {u.name: u.key for u in units["train"] + units["evaluate"] if u.after}

    before = keys()
    original = plan.profile_from

    def bumped(cfg):
        profile = original(cfg)
        return replace(profile, data=replace(profile.data, version=profile.data.version + 1))

    monkeypatch.setattr(plan, "profile_from", bumped)
    after = keys()
    assert any(name.startswith("train") for name in before)
    assert all(before[name] != after[name] for name in before)


@pytest.mark.parametrize("change,message", [
    ({"variantz": []}, "unknown key 'variantz'; allowed: spec, version"),
    ({"seeds": None}, "seeds: needs a non-empty list"),
    ({"seeds": []}, "seeds: needs a non-empty list"),
    ({"version": "one"}, "spec.version: expected an integer"),
    ({"eval": {"modes": ["resett"]}}, "did you mean 'reset'"),
    ({"eval": {"weathers": ["Sunny"]}}, "unknown weather 'Sunny'"),
    ({"eval": {"settings": [{"town": "Town05", "routes": [99]}]}}, "Town05 has routes 0-9"),
    ({"variants": [{"name": "mile", "overrides": ["model.losses.kll=0"]}]}, "model.losses has: action"),
    ({"variants": [{"name": "mile", "overrides": ["model.losses.kl=abc"]}]}, "model.losses.kl: expected a number"),
    ({"variants": [{"name": "mile", "agent": "robot"}]}, "unknown agent 'robot'"),
    ({"render": [{"kind": "pie", "name": "t"}]}, "unknown render kind 'pie'"),
    ({"render": [{"kind": "table", "name": "t", "metrics": ["score"]}]}, "unknown metric 'score'"),
])
def test_bad_specs_fail_before_running_with_exit_code_2(tmp_path, capsys, change, message):
    results = tmp_path / "results"
    code = main([str(write_spec(tmp_path, {**MINIMAL, **change})), "--profile", "ci", "--results", str(results)])
    assert code == 2
    assert message in capsys.readouterr().err
    assert not results.exists()  # nothing ran


def test_dry_run_prints_the_plan(capsys):
    assert main([str(SPECS_DIR / "latent_dim.yaml"), "--profile", "ci", "--dry-run"]) == 0
    out = capsys.readouterr().out
    assert "4 trained variant(s) x 3 seed(s), 2 deployment mode(s) (reset, recurrent)" in out
    assert "train     12" in out and "evaluate     54" in out


def test_some_variants_of_a_spec_keep_their_units_and_render_nothing(tmp_path, capsys):
    """--variants runs some rows of a spec with the keys the whole spec gives them, and renders no
    table of the rows it left out; another spec with the same units copies their records instead of
    running them again."""
    spec = load_spec(SPECS_DIR / "components.yaml")
    whole = expand(spec, "ci")
    part = expand(some_variants(spec, ("mile", "expert"), "components.yaml"), "ci")
    assert {u.id for u in part.all()} == {u.id for u in whole.all() if u.stage == "collect"
                                          or u.payload.get("variant") in ("mile", "expert")}
    assert len(part.units["train"]) == 3
    tables, results = tmp_path / "tables", tmp_path / "results"

    def run(name: str) -> str:
        assert main([str(SPECS_DIR / f"{name}.yaml"), "--profile", "ci", "--variants", "expert", "--seeds", "0",
                     "--results", str(results), "--tables", str(tables), "--cache", str(tmp_path / "cache")]) == 0
        return capsys.readouterr().out

    out = run("components")
    assert "0 trained variant(s)" in out and "not rendering components: --variants ran expert only" in out
    made = {p.name: read_json(p) for p in (results / "components" / "ci").glob("evaluate-*.json")}
    assert len(made) == len([u for u in expand(spec, "ci", (0,)).units["evaluate"]
                             if u.payload.get("variant") == "expert"]) == 2
    assert all(r["status"] == "done" for r in made.values()) and not tables.exists()
    out = run("baselines")  # Table 1's expert row is Table 2's
    assert "evaluate      2       2       0" in out and "evaluate      2       2     0" in out
    copied = {p.name: read_json(p) for p in (results / "baselines" / "ci").glob("evaluate-*.json")}
    assert copied == made


def test_the_training_estimate_counts_on_policy_rounds(tmp_path):
    """Small's LBC and Roach train 1,000 student steps more in their round, MILE 4,000 in its four
    (sizes/small): with no records, each costs the profile's figure scaled by its steps."""
    plan = expand(load_spec(SPECS_DIR / "baselines.yaml"), "small", (0,))
    costs = CostModel.from_records(tmp_path, "small", {"collect": 100, "train": 1000, "route": 20}, 4000)
    priced = {u.name.split()[1]: costs.seconds(u) for u in plan.units["train"]}
    assert priced == {"cilrs": (1000, "profile"), "lbc": (1250, "profile"), "transfuser": (1000, "profile"),
                      "roach": (1250, "profile"), "lav": (1000, "profile"), "mile": (2000, "profile")}


def test_costs_come_from_the_records_made(tmp_path):
    """A unit's own record prices it (a training by all the seconds it trained, a killed process's
    too); a training of the same model config is priced per step, an evaluation per route of the
    same agent; a collection that found its data cached is no figure."""
    plan = expand(load_spec(SPECS_DIR / "baselines.yaml"), "ci", (0, 1))
    train = {u.name: u for u in plan.units["train"]}
    seed0, seed1 = train["train mile seed 0"], train["train mile seed 1"]
    ev = next(u for u in plan.units["evaluate"] if u.payload.get("train") == seed0.key)
    collect = plan.units["collect"][0]
    folder = tmp_path / "other_spec" / "ci"
    lbc = train["train lbc seed 0"]
    records = [(seed0, 300.0, {}), (ev, 40.0, {}), (collect, 0.01, {}), (lbc, 20.0, {"train_seconds": 400.0})]
    for unit, seconds, metrics in records:
        write_json(folder / f"{unit.id}.json", {"hash": unit.key, "stage": unit.stage, "status": "done",
                                                "payload": unit.payload, "wall_seconds": seconds, "metrics": metrics})
    costs = CostModel.from_records(tmp_path, "ci", {"collect": 7, "train": 100, "route": 3}, 150)
    costs.know(plan.units["train"])
    assert costs.seconds(seed0) == (300.0, "record")
    assert costs.seconds(lbc) == (400.0, "record")  # resumed after a kill: its log's seconds, not its last process's
    assert costs.seconds(seed1) == (300.0, "similar")  # same model config, same steps
    routes = sum(len(s["routes"]) for s in ev.payload["settings"])
    other_ev = next(u for u in plan.units["evaluate"] if u.payload.get("train") == seed1.key)
    assert costs.seconds(other_ev) == (40.0, "similar") and routes == 2
    cilrs = train["train cilrs seed 0"]
    assert costs.seconds(cilrs) == (100 * training_steps(cilrs.payload["config"]) / 150, "profile")
    assert costs.seconds(collect) == (7, "profile")


def test_records_made_on_this_cpu_price_first(tmp_path):
    """The same training took 100 s on CPU A and 300 s on CPU B: a machine with either CPU prices
    the next seed by its own; one with another CPU, or records without a CPU, by the median of all."""
    plan = expand(load_spec(SPECS_DIR / "baselines.yaml"), "ci", (0, 1, 2))
    train = {u.name: u for u in plan.units["train"]}
    for unit, seconds, cpu in ((train["train mile seed 0"], 100.0, "A"), (train["train mile seed 1"], 300.0, "B")):
        write_json(tmp_path / "spec" / "ci" / f"{unit.id}.json",
                   {"hash": unit.key, "stage": unit.stage, "status": "done", "payload": unit.payload,
                    "wall_seconds": seconds, "metrics": {}, "kernels": {"cpu": cpu}})
    seed2 = train["train mile seed 2"]
    priced = {cpu: CostModel.from_records(tmp_path, "ci", {"collect": 1, "train": 1, "route": 1}, 1, cpu).seconds(seed2)
              for cpu in ("A", "B", "C", None)}
    assert priced == {"A": (100.0, "similar"), "B": (300.0, "similar"), "C": (200.0, "similar"),
                      None: (200.0, "similar")}
    b = CostModel.from_records(tmp_path, "ci", {"collect": 1, "train": 1, "route": 1}, 1, "B")
    assert b.seconds(train["train mile seed 0"]) == (300.0, "similar")  # this CPU's kind before A's own record


def test_records_are_written_whole(tmp_path):
    path = tmp_path / "r.json"
    write_json(path, {"a": 1})
    assert read_json(path) == {"a": 1} and [p.name for p in tmp_path.iterdir()] == ["r.json"]
    path.write_text('{"a": 1, "b"')  # a half-written record (e.g. a full disk)
    assert read_json(path) is None  # counts as missing, so the unit runs again


def _execute(args: tuple[dict, dict]) -> dict:
    unit, ctx = args
    return execute(Unit(**unit), Context(**ctx))


def test_two_runners_on_one_results_folder_run_a_unit_once(tmp_path):
    """Both processes execute the same expert evaluation; the lock makes the second find the
    first one's record, so there is one run and one whole record."""
    plan = expand(load_spec(SPECS_DIR / "components.yaml"), "ci", seeds=(0,))
    unit = next(u for u in plan.units["evaluate"] if u.payload.get("agent") == "expert")
    unit = Unit(unit.stage, unit.key, unit.name, {**unit.payload, "settings": [{"town": "Town05", "routes": [0]}]})
    ctx = Context(str(tmp_path / "results"), str(tmp_path / "cache"), "components", 1, "ci")
    args = ({"stage": unit.stage, "key": unit.key, "name": unit.name, "payload": unit.payload}, ctx.__dict__)
    with mp.get_context("spawn").Pool(2) as pool:
        a, b = pool.map(_execute, [args, args])
    assert a["status"] == "done" and a == b  # the same record: the second runner did not run it again
    record = json.loads(ctx.record_path(unit).read_text())
    assert record["finished_at"] == a["finished_at"] and record["metrics"]["driving_score"] > 0


def test_loading_a_spec_and_rendering_tables_import_no_torch():
    """A spec is checked, and a table rendered, on a machine without torch's start-up cost."""
    import subprocess
    import sys

    code = ("import sys, benchmark.specs.schema, benchmark.specs.plan, benchmark.report.outputs, "
            "benchmark.report.frame; assert 'torch' not in sys.modules, 'torch was imported'")
    assert subprocess.run([sys.executable, "-c", code], capture_output=True, text=True).returncode == 0


def test_an_evaluation_key_holds_its_repeats_batch_and_scoring_rules_and_a_training_key_none_of_them():
    from benchmark.metrics import SCORING_VERSION

    plan = expand(load_spec(SPECS_DIR / "components.yaml"), "ci")
    ev = plan.units["evaluate"][0].payload
    assert ev["repeats"] == 2 and ev["batch"] == 4 and ev["scoring"] == SCORING_VERSION
    config = plan.units["train"][0].payload["config"]
    assert {"repeats", "batch"} <= set(config["eval"])
    data_key = plan.units["collect"][0].key
    trimmed = {**config, "eval": {k: v for k, v in config["eval"].items() if k not in ("repeats", "batch")}}
    assert config_hash(config, data_key) == config_hash(trimmed, data_key) == plan.units["train"][0].key


def test_a_small_training_key_leaves_out_its_threads_and_cost_figures_and_the_runner_trains_at_one(tmp_path):
    """At small (native kernels) the thread count is how a training runs: its key is the same at
    any count, and the runner gives each training one thread unless the variant sets them. At ci
    (portable kernels) the threads stay in the key, so the regression reference's keys hold."""
    spec = load_spec(SPECS_DIR / "components.yaml")
    small = expand(spec, "small", (0,)).units["train"][0]
    assert small.payload["config"]["train"]["threads"] == 1
    config, data_key = small.payload["config"], small.after[0].removeprefix("collect-")
    two = {**config, "train": {**config["train"], "threads": 2}, "cost": {"collect": 1, "train": 1, "route": 1}}
    assert config_hash(config, data_key) == config_hash(two, data_key) == small.key
    ci = expand(spec, "ci", (0,)).units["train"][0]
    config, data_key = ci.payload["config"], ci.after[0].removeprefix("collect-")
    assert config_hash({**config, "train": {**config["train"], "threads": 2}}, data_key) != ci.key
    threaded = load_spec(write_spec(tmp_path, {**MINIMAL, "variants": [{"name": "mile", "overrides": ["train.threads=2"]}]}))
    assert expand(threaded, "small", (0,)).units["train"][0].payload["config"]["train"]["threads"] == 2


def test_an_evaluation_is_priced_per_route_and_repeat(tmp_path):
    """A record of one repeat prices a drive; an evaluation of three repeats costs three times it."""
    from benchmark.specs.costs import CostModel

    settings = [{"town": "Town05", "routes": [0, 1]}]
    record = {"stage": "evaluate", "status": "done", "hash": "a", "wall_seconds": 40.0,
              "payload": {"agent": "expert", "settings": settings}}
    write_json(tmp_path / "spec" / "ci" / "evaluate-a.json", record)
    costs = CostModel.from_records(tmp_path, "ci", {"collect": 1, "train": 1, "route": 1}, 1)
    for repeats, seconds in ((1, 40.0), (3, 120.0)):
        unit = Unit("evaluate", f"b{repeats}", "e", {"agent": "expert", "settings": settings, "repeats": repeats})
        assert costs.seconds(unit) == (seconds, "similar")


def test_a_camera_size_without_a_record_is_priced_by_its_pixels(tmp_path):
    """Records of one model at two camera sizes price a third by the line through them, not by
    their median; a size of its own record by that record."""
    plan = expand(load_spec(SPECS_DIR / "resolution.yaml"), "ci", (0,))
    by_width = {u.payload["config"]["sensors"]["camera"]["width"]: u for u in plan.units["train"]}
    steps = training_steps(by_width[120].payload["config"])
    for width, seconds_per_step in ((120, 1.0), (240, 2.5)):  # 9,000 and 36,000 pixels
        unit = by_width[width]
        write_json(tmp_path / "resolution" / "ci" / f"train-{unit.key}.json",
                   {"stage": "train", "status": "done", "hash": unit.key, "payload": unit.payload,
                    "wall_seconds": seconds_per_step * steps})
    costs = CostModel.from_records(tmp_path, "ci", {"collect": 1, "train": 1, "route": 1}, 1)
    seconds, source = costs.seconds(by_width[480])  # 144,000 pixels: 0.5 s + 5.56e-5 s a pixel
    assert source == "similar" and seconds == pytest.approx((0.5 + 144_000 * 1.5 / 27_000) * steps)
    assert costs.seconds(by_width[240]) == (2.5 * steps, "record")


def test_status_lists_missing_and_stale_units_and_exits_1_until_there_are_none(tmp_path, capsys):
    import shutil

    results = tmp_path / "results"
    shutil.copytree(Path("results/components/ci"), results / "components" / "ci")
    args = ["ablations/components.yaml", "--profile", "ci", "--status", "--results", str(results),
            "--cache", str(tmp_path / "cache")]
    assert main(args) == 0
    assert "0 missing, 0 failed, 0 stale" in capsys.readouterr().out
    evaluation = sorted((results / "components" / "ci").glob("evaluate-*.json"))[0]
    evaluation.rename(evaluation.with_name("evaluate-000000000000.json"))  # its unit is missing, it is stale
    assert main(args) == 1
    out = capsys.readouterr().out
    assert "1 missing" in out and "1 stale" in out and "stale    evaluate-000000000000.json" in out
