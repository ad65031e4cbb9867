"""The runner end to end on the ci profile: a tiny spec is collected, trained, driven and
rendered; a rerun is all cached; changing one variant reruns only it; a run killed during
training resumes to the same results as an uninterrupted one."""

from __future__ import annotations

import json
import os
import re
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import torch
import yaml

from benchmark.run import main
from benchmark.specs.launchers import jobs_at_once
from benchmark.specs.plan import expand
from benchmark.specs.schema import load_spec

STEPS = ["train.steps=12", "train.checkpoint_every=4", "train.log_every=4"]


def tiny_spec(path: Path, kl: float = 0.0, expert: bool = True) -> Path:
    variants = [{"name": "mile", "label": "MILE", "overrides": STEPS},
                {"name": "no_kl", "label": "No prior/post. matching", "overrides": [*STEPS, f"model.losses.kl={kl}"]}]
    if expert:
        variants.append({"name": "expert", "label": "Expert", "agent": "expert"})
    spec = {"spec": "tiny", "version": 1, "reproduces": "Table 2", "variants": variants, "seeds": [0, 1],
            "eval": {"settings": [{"town": "Town05", "routes": [0]}], "weathers": ["CloudyNoon"]},
            "render": [{"kind": "table", "name": "table2", "reference": "table2", "baseline": "mile"}]}
    path.write_text(yaml.safe_dump(spec))
    return path


def records(results: Path) -> dict[str, dict]:
    return {p.stem: json.loads(p.read_text()) for p in sorted(results.glob("*.json"))}


@pytest.fixture(scope="module")
def first_run(tmp_path_factory):
    root = tmp_path_factory.mktemp("runner")
    os.environ["MILE_BENCH_CACHE"] = str(root / "cache")
    args = [str(tiny_spec(root / "tiny.yaml")), "--profile", "ci", "--launcher", "debug",
            "--results", str(root / "results"), "--tables", str(root / "tables")]
    start = time.perf_counter()
    code = main(args)
    return root, args, code, time.perf_counter() - start


def test_a_spec_runs_to_its_table(first_run):
    root, _, code, _ = first_run
    assert code == 0
    recs = records(root / "results" / "tiny" / "ci")
    stages = [r["stage"] for r in recs.values()]
    assert stages.count("collect") == 1 and stages.count("train") == 4 and stages.count("evaluate") == 6
    assert all(r["status"] == "done" for r in recs.values())
    some = next(r for r in recs.values() if r["stage"] == "train")
    assert some["git"]["commit"] and some["versions"]["torch"] and some["payload"]["config"]["seed"] in (0, 1)
    tex = (root / "tables" / "tiny" / "ci" / "table2.tex").read_text()
    assert "\\toprule" in tex and "MILE" in tex and "Expert" in tex and "$\\pm$" in tex
    assert (root / "tables" / "tiny" / "ci" / "table2_paper_vs_ours.md").exists()
    md = (root / "tables" / "tiny" / "ci" / "table2.md").read_text()  # the per-route statistics under it
    assert "Driving Score per route, n = 2 seeds x" in md and "profile ci" in md and "Noise floor (MILE" in md
    assert "| Difference to MILE | P(improvement) |" in md and "IQM" in md
    assert (root / "tables" / "tiny" / "ci" / "table2_stats.csv").exists()


def test_a_rerun_is_all_cached(first_run, capsys):
    root, args, _, _ = first_run
    before = records(root / "results" / "tiny" / "ci")
    start = time.perf_counter()
    assert main(args) == 0
    assert time.perf_counter() - start < 30
    assert records(root / "results" / "tiny" / "ci") == before  # nothing ran again
    out = capsys.readouterr().out  # the summary: units, cached, ran, failed, blocked per stage
    for stage, n in (("collect", 1), ("train", 4), ("evaluate", 6)):
        assert re.search(rf"^\s*{stage}\s+{n}\s+{n}\s+0\s+0\s+0$", out, re.M), out


def test_changing_one_variant_reruns_only_that_variant(first_run):
    root, args, _, _ = first_run
    results = root / "results" / "tiny" / "ci"
    before = records(results)
    tiny_spec(root / "tiny.yaml", kl=0.5)
    assert main(args) == 0
    after = records(results)
    new = sorted(after[k]["name"] for k in after.keys() - before.keys())
    assert new == ["evaluate no_kl seed 0 recurrent r=0 CloudyNoon", "evaluate no_kl seed 1 recurrent r=0 CloudyNoon",
                   "train no_kl seed 0", "train no_kl seed 1"]
    assert all(after[k] == before[k] for k in before)  # earlier results intact


def run_cli(args: list[str], cache: Path) -> subprocess.Popen:
    env = {**os.environ, "MILE_BENCH_CACHE": str(cache), "OMP_WAIT_POLICY": "PASSIVE"}
    return subprocess.Popen([sys.executable, "-m", "benchmark.run", *args], env=env,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)


def test_a_killed_run_resumes_to_identical_results(first_run, tmp_path):
    """SIGKILL the runner once training has written a checkpoint, rerun: the evaluation records
    equal those of the uninterrupted first run (same data, same checkpoints, same driving;
    only the measured inference frequency differs)."""
    root, _, _, _ = first_run
    cache = tmp_path / "cache"
    spec = tiny_spec(tmp_path / "tiny.yaml", expert=False)
    args = [str(spec), "--profile", "ci", "--launcher", "debug", "--results", str(tmp_path / "results"),
            "--tables", str(tmp_path / "tables"), "--seeds", "0"]
    # share the collected data with the first run, so this test trains and drives only
    (cache / "data").parent.mkdir(parents=True, exist_ok=True)
    os.symlink(root / "cache" / "data", cache / "data")
    proc = run_cli(args, cache)
    deadline = time.time() + 300
    while not list((cache / "runs").glob("*/checkpoint.pt")) and time.time() < deadline:
        time.sleep(0.2)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    assert not (tmp_path / "tables" / "tiny" / "ci" / "table2.tex").exists()  # it died mid-training
    assert run_cli(args, cache).wait() == 0
    resumed = records(tmp_path / "results" / "tiny" / "ci")
    first = records(root / "results" / "tiny" / "ci")
    mile = [k for k, r in resumed.items() if r["stage"] == "evaluate" and r["payload"]["variant"] == "mile"]
    assert mile
    for key in mile:
        timing = ("inference_hz",)  # wall-clock, the one figure a rerun cannot repeat
        same = {k: v for k, v in resumed[key]["metrics"].items() if k not in timing}
        assert same == {k: v for k, v in first[key]["metrics"].items() if k not in timing}
    # the same weights (torch.save's bytes may differ for equal contents, so compare tensors)
    train_key = resumed[mile[0]]["payload"]["train"]
    a, b = (torch.load(c / "runs" / train_key / "checkpoint.pt", weights_only=False)["model"]
            for c in (root / "cache", cache))
    assert all(torch.equal(a[k], b[k]) for k in a)


def test_the_local_launcher_gives_the_debug_launchers_results(tmp_path):
    """The same expert-only spec through submitit local jobs (2 at once) and in-process."""
    spec = {"spec": "expert_only", "version": 1, "reproduces": "Table 2",
            "variants": [{"name": "expert", "label": "Expert", "agent": "expert"}], "seeds": [0, 1],
            "eval": {"settings": [{"town": "Town05", "routes": [0]}], "weathers": ["CloudyNoon"]},
            "render": [{"kind": "table", "name": "t", "baseline": None}]}
    path = tmp_path / "e.yaml"
    path.write_text(yaml.safe_dump(spec))
    metrics = {}
    for launcher in ("local", "debug"):
        args = [str(path), "--profile", "ci", "--launcher", launcher, "--max-parallel", "2", "--cache",
                str(tmp_path / "cache"), "--results", str(tmp_path / launcher), "--tables", str(tmp_path / "tables")]
        assert main(args) == 0
        recs = records(tmp_path / launcher / "expert_only" / "ci")
        metrics[launcher] = {k: r["metrics"] for k, r in recs.items()}
    assert len(metrics["local"]) == 2 and metrics["local"] == metrics["debug"]


def test_the_local_launcher_runs_no_more_trainings_than_the_cores_hold():
    """The runner's 1-thread trainings at small run two at a time on 2 cores; 2-thread ones one at a
    time on 2 cores, two at a time on 4; 1-thread evaluations two at a time on 2 cores; never more
    than --max-parallel."""
    from dataclasses import replace

    plan = expand(load_spec(Path(__file__).parent.parent / "ablations" / "baselines.yaml"), "small", (0,))
    train, evaluate = plan.units["train"], plan.units["evaluate"]
    assert {u.payload["config"]["train"]["threads"] for u in train} == {1}
    assert [jobs_at_once(train, 2, cores) for cores in (1, 2, 3, 4)] == [1, 2, 2, 2]
    two = [replace(u, payload={**u.payload, "config": {**u.payload["config"],
                                                       "train": {**u.payload["config"]["train"], "threads": 2}}})
           for u in train]
    assert [jobs_at_once(two, 2, cores) for cores in (1, 2, 3, 4)] == [1, 1, 1, 2]
    assert [jobs_at_once(evaluate, p, 2) for p in (1, 2, 8)] == [1, 2, 2]


def test_committed_records_are_a_cache_without_their_checkpoints(first_run, tmp_path, capsys):
    """A fresh clone has the records but no checkpoints: everything is cached and rendered, nothing
    is rewritten; an evaluation whose record is gone retrains its model (same weights, by the
    portable kernels of ci) and reruns alone, and the records it reproduces keep their bytes."""
    root, args, _, _ = first_run
    results = tmp_path / "results"
    shutil.copytree(root / "results", results)
    folder = results / "tiny" / "ci"
    before = {p.name: p.read_bytes() for p in folder.glob("*.json")}
    clone = [args[0], "--profile", "ci", "--launcher", "debug", "--results", str(results),
             "--tables", str(tmp_path / "tables"), "--cache", str(tmp_path / "empty-cache")]
    assert main(clone) == 0
    out = capsys.readouterr().out
    assert re.search(r"^\s*train\s+4\s+4\s+0\s+0\s+0$", out, re.M), out
    assert re.search(r"^\s*evaluate\s+6\s+6\s+0\s+0\s+0$", out, re.M), out
    assert (tmp_path / "tables" / "tiny" / "ci" / "table2.md").exists()
    assert {p.name: p.read_bytes() for p in folder.glob("*.json")} == before

    lost = next(p for p in folder.glob("evaluate-*.json")
                if json.loads(p.read_text())["payload"].get("variant") == "mile")
    lost.unlink()
    assert main(clone) == 0
    out = capsys.readouterr().out
    assert re.search(r"^\s*train\s+4\s+3\s+1\s+0\s+0$", out, re.M), out  # the lost evaluation's model
    assert re.search(r"^\s*evaluate\s+6\s+5\s+1\s+0\s+0$", out, re.M), out
    after = {p.name: p.read_bytes() for p in folder.glob("*.json")}
    assert {k: v for k, v in after.items() if k != lost.name} == {k: v for k, v in before.items() if k != lost.name}
    timing = ("inference_hz",)
    redone, first = json.loads(after[lost.name]), json.loads(before[lost.name])
    assert redone["weights_sha256"] == first["weights_sha256"]
    assert {k: v for k, v in redone["metrics"].items() if k not in timing} == \
        {k: v for k, v in first["metrics"].items() if k not in timing}


def test_verify_reruns_a_spec_and_names_what_did_not_reproduce(tmp_path, capsys):
    """One model and one route: --verify reruns collection, training and driving from scratch; of
    the records, one moved by hand, it names that metric alone (every other one reproduced)."""
    spec = {"spec": "one", "version": 1, "reproduces": "Table 2", "seeds": [0],
            "variants": [{"name": "mile", "label": "MILE", "overrides": STEPS}],
            "eval": {"settings": [{"town": "Town05", "routes": [0]}], "weathers": ["CloudyNoon"]},
            "render": [{"kind": "table", "name": "t", "baseline": None}]}
    path = tmp_path / "one.yaml"
    path.write_text(yaml.safe_dump(spec))
    run = [str(path), "--profile", "ci", "--launcher", "debug", "--results", str(tmp_path / "results"),
           "--tables", str(tmp_path / "tables"), "--cache", str(tmp_path / "cache")]
    assert main(run) == 0
    capsys.readouterr()
    path = next((tmp_path / "results" / "one" / "ci").glob("train-*.json"))
    record = json.loads(path.read_text())
    record["metrics"]["final_loss"] += 1e-3
    path.write_text(json.dumps(record))
    assert main([*run, "--verify"]) == 1
    out = capsys.readouterr().out
    assert re.search(r"NOT REPRODUCED: 1 of \d\d metrics differ", out) and "train mile seed 0" in out, out
    assert "final_loss" in out and "driving_score" not in out


def test_a_record_reproduced_but_for_timing_and_provenance_is_the_same_outcome():
    from benchmark.specs.units import _outcome

    first = {"hash": "e0", "status": "done", "metrics": {"driving_score": 40.0, "inference_hz": 51.2},
             "routes": [{"route": 0, "driving_score": 40.0, "wall_seconds": 3.1}], "wall_seconds": 9.0,
             "host": "a", "kernels": {"cpu": "AMD EPYC"}, "git": {"commit": "0123"}}
    again = {**first, "metrics": {"driving_score": 40.0, "inference_hz": 48.7},
             "routes": [{"route": 0, "driving_score": 40.0, "wall_seconds": 3.4}], "wall_seconds": 9.6,
             "host": "b", "kernels": {"cpu": "Intel Xeon"}, "git": {"commit": "4567"}}
    assert _outcome(again) == _outcome(first)
    moved = {**again, "metrics": {"driving_score": 40.5, "inference_hz": 48.7}}
    assert _outcome(moved) != _outcome(first)


def test_a_budget_too_small_for_one_model_runs_nothing_and_says_so(tmp_path, capsys):
    args = [str(tiny_spec(tmp_path / "tiny.yaml")), "--profile", "ci", "--launcher", "debug", "--budget", "1s",
            "--results", str(tmp_path / "results"), "--tables", str(tmp_path / "tables"),
            "--cache", str(tmp_path / "cache")]
    assert main(args) == 0  # nothing cached: the profile's figures price a model at minutes
    out = capsys.readouterr().out
    assert "budget: stopping before mile seed 0" in out and "the budget left" in out
    assert not list((tmp_path / "results").glob("*/*/*.json"))


def test_a_killed_budgeted_run_continues_depth_first_without_redoing_a_model(first_run, tmp_path):
    """--budget runs each model through its evaluations before the next (mile seed 0's evaluation
    is written before mile seed 1 trains); killed after the first model, a rerun keeps its records
    as they were and finishes the rest."""
    root, _, _, _ = first_run
    cache = tmp_path / "cache"
    cache.mkdir()
    os.symlink(root / "cache" / "data", cache / "data")
    results = tmp_path / "results" / "tiny" / "ci"
    args = [str(tiny_spec(tmp_path / "tiny.yaml", expert=False)), "--profile", "ci", "--launcher", "debug",
            "--budget", "3h", "--max-parallel", "1", "--results", str(tmp_path / "results"),
            "--tables", str(tmp_path / "tables")]
    proc = run_cli(args, cache)
    deadline = time.time() + 300
    while time.time() < deadline and not any(r["stage"] == "evaluate" for r in records(results).values()):
        time.sleep(0.2)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    first = records(results)
    names = sorted(r["name"] for r in first.values() if r["stage"] != "collect")
    assert names == ["evaluate mile seed 0 recurrent r=0 CloudyNoon", "train mile seed 0"], names
    assert run_cli(args, cache).wait() == 0
    after = records(results)
    assert all(after[k] == first[k] for k in first)  # the finished model was not redone
    assert len([r for r in after.values() if r["stage"] == "train"]) == 4
    assert (tmp_path / "tables" / "tiny" / "ci" / "table2.tex").exists()
