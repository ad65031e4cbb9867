"""Faults injected for real, on the tiny ci profile: a NaN loss, a full disk under a checkpoint,
corrupt shards, a half-written record, two runners on one results folder, and bad command
lines and spec values. Each test asserts that nothing already finished is lost and that the
error names what went wrong. docs/reliability.md maps every fault to its tests, including
those in other files (a SIGKILLed training run is tests/test_train.py's)."""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
import threading
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np
import pytest
import torch
import yaml

from benchmark import drive, run
from benchmark.config import compose
from benchmark.data.collection import collect
from benchmark.data.dataset import SequenceDataset, ShardError
from benchmark.evaluate.agents import load_checkpoint
from benchmark.models import mile
from benchmark.profiles import profile_from
from benchmark.specs import units
from benchmark.specs.paths import SPECS_DIR
from benchmark.specs.plan import run_dir
from benchmark.specs.units import weights_sha256
from benchmark.train import __main__ as train_cli
from benchmark.train.loop import CHECKPOINT, TrainingError, train

STEPS = 8
STEPS_LOGGED = [2, 4, 6, 8]  # log every 2 steps, checkpoint every 4
DATA = ["data.episodes=4", "data.frames=30"]
TRAIN = [f"train.steps={STEPS}", "train.checkpoint_every=4", "train.log_every=2"]
ARGS = ["profile=ci", *TRAIN, *DATA]


@pytest.fixture(scope="module")
def data_root(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The tiny data set, collected once with one worker (no process pool to start)."""
    root = tmp_path_factory.mktemp("data")
    collect(profile_from(compose(ARGS)).data, root, workers=1, quiet=True)
    return root


@pytest.fixture(scope="module")
def uninterrupted(tmp_path_factory: pytest.TempPathFactory, data_root: Path) -> Path:
    """A run without faults: what every resumed run must end equal to."""
    out = tmp_path_factory.mktemp("uninterrupted")
    train(compose(ARGS), out, data_root, quiet=True)
    return out


def log_of(out: Path) -> list[dict]:
    return [json.loads(line) for line in (out / "metrics.jsonl").read_text().splitlines()]


def final_loss(out: Path) -> float:
    return json.loads((out / "result.json").read_text())["final_loss"]


def hook_losses(monkeypatch: pytest.MonkeyPatch, hooks: dict[int, Callable[[dict], dict]]) -> list[int]:
    """Wrap MILE's real losses; hooks[i] sees (and may change) the losses of training step i.
    Returns the steps run, one entry per call, so a test sees where a run resumed."""
    real, calls = mile.Mile.losses, []

    def losses(self, batch: dict) -> dict:
        out = real(self, batch)
        out = hooks.get(len(calls), lambda o: o)(out)
        calls.append(len(calls))
        return out

    monkeypatch.setattr(mile.Mile, "losses", losses)
    return calls


def assert_resumes_to_the_uninterrupted_run(out: Path, data_root: Path, uninterrupted: Path, first: int,
                                            monkeypatch: pytest.MonkeyPatch) -> None:
    """A rerun starts at step `first` (not from scratch), ends with the uninterrupted run's loss,
    and leaves a log with each step once, equal to the uninterrupted log, whose seconds count on
    from the checkpoint's (a resumed run's result counts the killed process's time too); each line
    names the step its process began at."""
    calls = hook_losses(monkeypatch, {})
    result = train(compose(ARGS), out, data_root, quiet=True)
    assert len(calls) == STEPS - first and result["steps"] == STEPS
    assert result["final_loss"] == pytest.approx(final_loss(uninterrupted), abs=1e-5)
    log, good = log_of(out), log_of(uninterrupted)
    assert [e["step"] for e in log] == STEPS_LOGGED
    assert [e["total"] for e in log] == pytest.approx([e["total"] for e in good], abs=1e-5)
    seconds = [e["seconds"] for e in log]
    assert seconds == sorted(seconds) and result["train_seconds"] >= seconds[-1]
    assert [e["began_at"] for e in log] == [0 if e["step"] <= first else first for e in log]


# ---------------------------------------------------------------- 1: a NaN loss
def test_a_nan_loss_keeps_the_last_good_checkpoint_and_a_rerun_resumes(tmp_path, data_root, uninterrupted,
                                                                        monkeypatch):
    """The loss turns NaN at step 6 (checkpoints every 4): the error names the step and the
    checkpoint; the checkpoint on disk is step 4's, loadable, with the uninterrupted run's step-4
    loss; a rerun resumes from it to the uninterrupted result."""
    named = re.escape(str(tmp_path / CHECKPOINT))
    with monkeypatch.context() as m:
        hook_losses(m, {6: lambda o: {**o, "total": o["total"] * float("nan")}})
        with pytest.raises(TrainingError, match=rf"non-finite loss at step 6: .*the last good checkpoint is {named}"):
            train(compose(ARGS), tmp_path, data_root, quiet=True)
    ckpt = torch.load(tmp_path / CHECKPOINT, weights_only=False)
    good = {e["step"]: e["total"] for e in log_of(uninterrupted)}
    assert ckpt["step"] == 4 and ckpt["loss"]["total"] == pytest.approx(good[4], abs=1e-5)
    model, _, _ = load_checkpoint(tmp_path)
    assert all(torch.isfinite(p).all() for p in model.parameters())
    assert [e["step"] for e in log_of(tmp_path)] == [2, 4, 6]  # the failed run's log, up to the failure
    assert_resumes_to_the_uninterrupted_run(tmp_path, data_root, uninterrupted, 4, monkeypatch)


# ---------------------------------------------------------------- 6: a full disk under a checkpoint
@pytest.mark.skipif(not os.path.exists("/dev/full"), reason="needs /dev/full (Linux)")
def test_a_full_disk_keeps_the_previous_checkpoint_whole(tmp_path, data_root, uninterrupted, monkeypatch):
    """Once step 4's checkpoint exists, the checkpoint's temporary file is pointed at /dev/full,
    whose every write fails with ENOSPC as a full disk's does. The save at step 8 fails with an
    error naming the checkpoint and the cause, the step-4 checkpoint stays byte for byte, the
    partial file is gone, and a rerun resumes from step 4 to the uninterrupted result."""
    tmp, kept = tmp_path / (CHECKPOINT + ".tmp"), {}

    def fill_disk(losses: dict) -> dict:
        kept["bytes"] = (tmp_path / CHECKPOINT).read_bytes()
        tmp.symlink_to("/dev/full")
        return losses

    named = re.escape(str(tmp_path / CHECKPOINT))
    with monkeypatch.context() as m:
        hook_losses(m, {4: fill_disk})
        with pytest.raises(TrainingError, match=rf"cannot write checkpoint {named}: No space left on device; "
                                                r"the previous checkpoint, if any, is kept whole"):
            train(compose(ARGS), tmp_path, data_root, quiet=True)
    assert (tmp_path / CHECKPOINT).read_bytes() == kept["bytes"]
    assert not tmp.exists() and not tmp.is_symlink()
    assert torch.load(tmp_path / CHECKPOINT, weights_only=False)["step"] == 4
    assert_resumes_to_the_uninterrupted_run(tmp_path, data_root, uninterrupted, 4, monkeypatch)


# ---------------------------------------------------------------- 3: corrupt or truncated shards
def cut(path: Path, keep: int) -> None:
    path.write_bytes(path.read_bytes()[:keep])


# what is done to one file of a shard -> what the error must say (besides the shard's name)
CORRUPTIONS = {
    "empty array (a full disk)": ("speed.npy", lambda p: cut(p, 0), "is corrupt or truncated: No data left"),
    "cut header": ("image.npy", lambda p: cut(p, 40), "is corrupt or truncated: EOF: reading array header"),
    "overwritten bytes": ("bev.npy", lambda p: p.write_bytes(b"\xff" * p.stat().st_size), "is corrupt or truncated"),
    "cut episode.json": ("episode.json", lambda p: cut(p, 10), "is corrupt or truncated: "),
    "a frame short": ("action.npy", lambda p: np.save(p, np.load(p)[:-1]), r"action\.npy has \d+ frames, episode"),
    "missing array": ("route_map.npy", lambda p: p.unlink(), "lacks route_map; delete it and rerun the collection"),
}


def corrupt_copy(data_root: Path, dest: Path, kind: str) -> tuple[Path, str]:
    """A copy of the data set with one file of its second shard damaged; (its root, the shard)."""
    shutil.copytree(data_root, dest)
    root = next(p.parent for p in dest.glob("*/manifest.json"))
    shard = json.loads((root / "manifest.json").read_text())["shards"][1]
    name, damage, _ = CORRUPTIONS[kind]
    damage(root / shard / name)
    return root, shard


@pytest.mark.parametrize("kind", CORRUPTIONS)
def test_a_damaged_shard_is_named(tmp_path, data_root, kind):
    """Each way a shard's files can be damaged (tests/test_collect.py has a half-cut array) stops
    the data set with a ShardError naming the shard, never a skipped shard or a bare numpy error."""
    root, shard = corrupt_copy(data_root, tmp_path / "data", kind)
    with pytest.raises(ShardError, match=rf"{re.escape(str(root / shard))}:? .*{CORRUPTIONS[kind][2]}"):
        SequenceDataset(root, sequence_length=4)


@pytest.mark.parametrize("kind", [
    "empty array (a full disk)",
    "cut episode.json",
])
def test_training_on_a_damaged_shard_names_it_before_any_step(tmp_path, data_root, kind):
    """From the training entry point (which first checks the collection is complete), the same
    error stops the run before its first step: no checkpoint, nothing logged."""
    root, shard = corrupt_copy(data_root, tmp_path / "data", kind)
    out = tmp_path / "run"
    with pytest.raises(ShardError, match=re.escape(shard)):
        train(compose(ARGS), out, tmp_path / "data", quiet=True)
    assert not (out / CHECKPOINT).exists() and not (out / "metrics.jsonl").exists()


# ---------------------------------------------------------------- 5 and 4: the runner's records
def write_spec(path: Path) -> Path:
    """One trained variant, one seed, one short route: a collect, a train and an evaluate unit."""
    spec = {"spec": "faults", "version": 1, "reproduces": "Table 2", "seeds": [0],
            "variants": [{"name": "mile", "label": "MILE", "overrides": [*TRAIN, *DATA, "eval.max_route_length=2"]}],
            "eval": {"settings": [{"town": "Town05", "routes": [0]}], "weathers": ["CloudyNoon"]},
            "render": [{"kind": "table", "name": "t", "baseline": None}]}
    path.write_text(yaml.safe_dump(spec))
    return path


def runner_args(root: Path) -> list[str]:
    return [str(root / "faults.yaml"), "--profile", "ci", "--launcher", "debug", "--results", str(root / "results"),
            "--tables", str(root / "tables"), "--cache", str(root / "cache")]


def records(root: Path) -> dict[str, dict]:
    return {p.stem: json.loads(p.read_text()) for p in sorted((root / "results" / "faults" / "ci").glob("*.json"))}


@dataclass
class TwoRunners:
    root: Path
    codes: list[int]
    output_b: str
    written_by_a: dict[str, dict]  # record stem -> the record runner A wrote
    steps_by_a: list[int]


@pytest.fixture(scope="module")
def two_runners(tmp_path_factory: pytest.TempPathFactory, data_root: Path) -> TwoRunners:
    """Runner A (this process) takes the train unit's lock; at its first training step it starts
    runner B (`python -m benchmark.run`, same results folder and cache), and before its last step
    it waits until B has printed a plan in which the model is still to train, so B must queue
    behind A's lock."""
    root = tmp_path_factory.mktemp("runners")
    write_spec(root / "faults.yaml")
    (root / "cache").mkdir()
    os.symlink(data_root, root / "cache" / "data")
    env = {**os.environ, "OMP_WAIT_POLICY": "PASSIVE", "PYTHONUNBUFFERED": "1"}
    b: dict[str, subprocess.Popen] = {}
    seen: list[str] = []
    written: dict[str, dict] = {}

    def start_b(losses: dict) -> dict:
        b["proc"] = subprocess.Popen([sys.executable, "-m", "benchmark.run", *runner_args(root)], env=env,
                                     stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        return losses

    def wait_for_b(losses: dict) -> dict:
        watchdog = threading.Timer(300, b["proc"].kill)  # a hung B ends this wait (and fails the test)
        watchdog.start()
        for line in b["proc"].stdout:
            seen.append(line)
            if re.match(r"^\s*train\s+1\s+0\s+1\s", line):  # B's plan row: 1 unit, 0 cached, 1 to run
                break
        watchdog.cancel()
        return losses

    def write_json(path: Path, data: dict) -> None:
        written[path.stem] = data
        real_write_json(path, data)

    real_write_json = units.write_json
    try:
        with pytest.MonkeyPatch.context() as m:
            steps = hook_losses(m, {0: start_b, STEPS - 1: wait_for_b})
            m.setattr(units, "write_json", write_json)
            code_a = run.main(runner_args(root))
        rest, _ = b["proc"].communicate(timeout=300)
    finally:
        if "proc" in b and b["proc"].poll() is None:
            b["proc"].kill()
    return TwoRunners(root, [code_a, b["proc"].returncode], "".join(seen) + rest, written, steps)


def test_two_runners_on_one_results_folder_train_once_and_agree(two_runners):
    """Beyond tests/test_specs.py's two processes on one unit: two whole runners through collect,
    train and evaluate. B planned the model as still to train and ran it through its lock (its
    summary says ran, not cached), yet the train record on disk is the one A wrote and A ran each
    step once: B found A's finished model and did not train again. Every record is whole and
    done, the evaluation is of the checkpoint as finally saved, and both runners rendered."""
    r = two_runners
    assert r.codes == [0, 0], r.output_b
    assert re.search(r"^\s*train\s+1\s+0\s+1\s+0\s+0$", r.output_b, re.M), r.output_b
    recs = records(r.root)
    assert sorted(rec["stage"] for rec in recs.values()) == ["collect", "evaluate", "train"]
    assert all(rec["status"] == "done" for rec in recs.values())
    key, trained = next((k, rec) for k, rec in recs.items() if rec["stage"] == "train")
    assert trained["finished_at"] == r.written_by_a[key]["finished_at"]
    assert r.steps_by_a == list(range(STEPS))
    assert [e["step"] for e in log_of(run_dir(r.root / "cache", trained["hash"]))] == STEPS_LOGGED
    evaluation = next(rec for rec in recs.values() if rec["stage"] == "evaluate")
    assert evaluation["weights_sha256"] == trained["weights_sha256"] \
        == weights_sha256(r.root / "cache", trained["hash"])
    assert "MILE" in (r.root / "tables" / "faults" / "ci" / "t.md").read_text()


def test_a_half_written_record_reruns_only_its_unit(two_runners, tmp_path, capsys):
    """The train record is cut in half (as a crash of a non-atomic writer or a full disk leaves
    it). A rerun counts it as missing and reruns that unit alone: the checkpoint is not retrained
    (same bytes), the new record equals the lost one, and the other records stay byte for byte."""
    root = two_runners.root
    for name in ("results", "cache"):
        shutil.copytree(root / name, tmp_path / name, symlinks=True)
    write_spec(tmp_path / "faults.yaml")
    folder = tmp_path / "results" / "faults" / "ci"
    before = {p.name: p.read_bytes() for p in folder.glob("*.json")}
    train_record = next(p for p in folder.glob("train-*.json"))
    cut(train_record, len(before[train_record.name]) // 2)
    ckpt = run_dir(tmp_path / "cache", train_record.stem.removeprefix("train-")) / CHECKPOINT
    weights = ckpt.read_bytes()

    assert run.main(runner_args(tmp_path)) == 0
    out = capsys.readouterr().out
    for stage, cached, ran in (("collect", 1, 0), ("train", 0, 1), ("evaluate", 1, 0)):
        assert re.search(rf"^\s*{stage}\s+1\s+{cached}\s+{ran}\s+0\s+0$", out, re.M), out
    assert ckpt.read_bytes() == weights
    after = {p.name: p.read_bytes() for p in folder.glob("*.json")}
    assert after.keys() == before.keys()
    assert all(after[k] == before[k] for k in before if k != train_record.name)
    lost, redone = json.loads(before[train_record.name]), json.loads(after[train_record.name])
    assert redone["status"] == "done" and redone["weights_sha256"] == lost["weights_sha256"]
    by_class = "val_bev_iou_by_class"  # approx compares flat mappings only
    assert redone["metrics"].pop(by_class) == pytest.approx(lost["metrics"].pop(by_class), rel=1e-6)
    assert redone["metrics"] == pytest.approx(lost["metrics"], rel=1e-6)  # final_loss too, not NaN


# ---------------------------------------------------------------- 7: bad command lines and spec values
def exit_code(main: Callable[[list[str]], int], argv: list[str]) -> int:
    """A command's exit status: what its main returns, or argparse's SystemExit."""
    try:
        return main(argv)
    except SystemExit as err:
        return err.code


@pytest.mark.parametrize("argv,message", [
    (["--profile", "huge"], "unknown profile 'huge'; valid: ci, paper, small"),
    (["--launcher", "slurmm"], "unknown launcher 'slurmm' (did you mean 'slurm'?); valid: debug, local, slurm"),
    (["--seeds", "a,b"], "--seeds: expected comma-separated integers such as 0,1,2, got 'a,b'"),
    (["--seeds", "0,0"], "--seeds: expected distinct non-negative integers, got '0,0'"),
    (["--max-parallel", "0"], "--max-parallel: must be at least 1, got 0"),
    (["--max-parallel", "two"], "argument --max-parallel: invalid int value: 'two'"),
    (["--frobnicate"], "unrecognized arguments: --frobnicate"),
])
def test_bad_runner_arguments_exit_2_naming_what_is_allowed(tmp_path, capsys, argv, message):
    """--dry-run and a private cache: had a bad argument passed, nothing would run or touch .cache/."""
    spec = str(SPECS_DIR / "latent_dim.yaml")
    assert exit_code(run.main, [spec, "--dry-run", "--cache", str(tmp_path), *argv]) == 2
    assert message in capsys.readouterr().err


@pytest.mark.parametrize("make, message", [
    (lambda p: p.mkdir(), "a folder, not a spec file"),
    (lambda p: p.write_bytes(b"\x89PNG\x00\xff\xfe"), "not a YAML text file"),
    (lambda p: p.write_text("spec: t\nvariants: [\n"), "line 3, column 1: not valid YAML"),
])
def test_a_spec_that_is_no_yaml_text_exits_2_naming_it(tmp_path, capsys, make, message):
    path = tmp_path / "spec.yaml"
    make(path)
    assert run.main([str(path), "--profile", "ci", "--dry-run"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and str(path) in err and message in err


def test_a_missing_spec_file_exits_2_naming_it(tmp_path, capsys):
    assert run.main([str(tmp_path / "nope.yaml"), "--profile", "ci", "--dry-run"]) == 2
    assert f"{tmp_path / 'nope.yaml'}: no such spec file" in capsys.readouterr().err


MINIMAL = {"spec": "t", "version": 1, "reproduces": "Table 2", "variants": [{"name": "mile"}],
           "render": [{"kind": "table", "name": "t"}]}


@pytest.mark.parametrize("change,message", [  # those tests/test_specs.py does not already try
    ({"seeds": [0, -1]}, "seeds: must be distinct non-negative integers, got [0, -1]"),
    ({"variants": [{"name": "mile"}, {"name": "mile"}]}, "variants: names must be unique, got ['mile', 'mile']"),
    ({"variants": [{"name": "mile", "overrides": ["model.losses.kl"]}]},
     "variants.mile.overrides: 'model.losses.kl' is not a hydra override (key=value)"),
    ({"variants": [{"name": "mile", "overrides": ["train.steps=many"]}]},
     "variants.mile.overrides: train.steps: expected an integer, got 'many'"),
    ({"variants": [{"name": "mile", "profiles": {"tiny": ["train.steps=1"]}}]},
     "variants.mile.profiles: unknown profile 'tiny'"),
    ({"variants": [{"name": "mile"}, {"name": "expert", "agent": "expert", "overrides": ["seed=1"]}]},
     "variants.expert: a privileged agent (expert) takes no overrides"),
    ({"eval": {"imagination_ratios": [0.0, 1.5]}}, "eval.imagination_ratios: each must be in [0, 1), got 1.5"),
    ({"eval": {"weathers": "tests"}}, "eval.weathers: 'tests' is neither a list of weathers nor one of test, train"),
    ({"eval": {"settings": [{"town": "Town99"}]}}, "eval.settings.town: unknown town 'Town99'"),
    ({"render": [{"kind": "table", "name": "t", "baseline": "milee"}]}, "render.t.baseline: unknown variant 'milee'"),
    ({"render": [{"kind": "table", "name": "t", "reference": "table99"}]},
     "render.t.reference: unknown paper reference 'table99'"),
    ({"render": [{"kind": "bars", "name": "t", "x": "weather"}]}, "render.t: unknown row key 'weather'"),
])
def test_more_bad_spec_values_exit_2_naming_the_key_and_what_is_allowed(tmp_path, capsys, change, message):
    path = tmp_path / "spec.yaml"
    path.write_text(yaml.safe_dump({**MINIMAL, **change}))
    assert run.main([str(path), "--profile", "ci", "--dry-run", "--cache", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"error: {path}: ") and message in err


@pytest.mark.parametrize("text,message", [
    ("spec: [unclosed", "not valid YAML"),
    ("- a list\n- not a spec\n", "expected a mapping at the top, got list"),
])
def test_a_spec_file_that_is_not_a_spec_exits_2(tmp_path, capsys, text, message):
    path = tmp_path / "spec.yaml"
    path.write_text(text)
    assert run.main([str(path), "--profile", "ci", "--dry-run", "--cache", str(tmp_path)]) == 2
    assert message in capsys.readouterr().err


@pytest.mark.parametrize("argv,message", [
    (["--mode", "resett"], "unknown deployment mode 'resett' (did you mean 'reset'?); valid: reset, recurrent"),
    (["--agent", "mile"], "--agent mile needs --checkpoint RUN_DIR"),
    (["--seed", "one"], "argument --seed: invalid int value: 'one'"),
    (["--imagination-ratio", "half"], "argument --imagination-ratio: invalid float value: 'half'"),
    (["--agent", "mile", "--checkpoint", "no-such-run"], "no checkpoint at no-such-run"),
    (["--imagination-ratio", "1.5"], "--imagination-ratio 1.5: expected a share in [0, 1)"),
])
def test_bad_drive_arguments_exit_2_naming_what_is_allowed(tmp_path, monkeypatch, capsys, argv, message):
    """Beyond tests/test_drive_cli.py's bad town, weather, agent, routes and profile names."""
    monkeypatch.chdir(tmp_path)  # a relative --checkpoint resolves here
    assert exit_code(drive.main, ["--profile", "ci", *argv]) == 2
    assert message in capsys.readouterr().err


@pytest.mark.parametrize("argv,message", [
    (["model=mlie"], "mile"),
    (["train.stepz=3"], "steps"),
    (["train.steps=many"], "train.steps: expected an integer, got 'many'"),
    (["seed=x"], "seed"),
    (["trian.steps=5"], "config has: model, train"),
    (["train.steps=-5"], "train.steps must be at least 1, got -5"),
    (["train.steps=5"], "train.steps=5: training phase 1 of 1 would have 5 steps"),
    (["model=lbc", "train.steps=10"], "training phase 1 of 2 would have 5 steps, whose warm-up"),
    (["train.pct_start=1"], "train.pct_start"),
    (["sensors.camera.height=40", "sensors.camera.crop=[8,17,112,57]"],
     "sensors.camera.crop: [8, 17, 112, 57] (left, top, right, bottom) does not lie in the 40 x 120 image"),
])
def test_bad_train_arguments_exit_2_naming_the_key_and_what_is_allowed(tmp_path, data_root, capsys, argv, message):
    """The train CLI should answer as the runner does: exit 2, naming the key and what it allows,
    and leave no run folder behind."""
    args = ["profile=ci", *DATA, f"out={tmp_path / 'run'}", f"data_root={data_root}", *argv]
    assert exit_code(train_cli.main, args) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and message in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "run").exists()


def test_train_help_lists_groups_and_keys(capsys):
    assert train_cli.main(["--help"]) == 0
    out = capsys.readouterr().out
    assert "model: cilrs, lav, lbc, mile, roach, transfuser" in out and "train keys: batch_size" in out
