"""A spec's `skills` key: one skills unit per trained model (and one per privileged row), keyed like
the other units and after its training; a spec without the key expands to the units its committed
records have; a tiny spec runs at ci to its skills table beside DS, a rerun is all cached, a model
whose checkpoint is gone is retrained for a skills unit that needs it; bad values exit 2."""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from benchmark.files import write_json
from benchmark.run import main, render
from benchmark.skills import __main__ as skills_cli
from benchmark.specs.budget import models
from benchmark.specs.costs import SKILL_INSTANCE_S, CostModel
from benchmark.specs.paths import SPECS_DIR
from benchmark.specs.plan import expand
from benchmark.specs.schema import load_spec

STEPS = ["train.steps=12", "train.checkpoint_every=4", "train.log_every=4"]
RESULTS = Path(__file__).parent.parent / "results"
MINIMAL = {"spec": "t", "version": 1, "reproduces": "Table 2", "variants": [{"name": "mile"}],
           "render": [{"kind": "table", "name": "t"}]}


def tiny(path: Path) -> Path:
    spec = {"spec": "tiny_skills", "version": 1, "reproduces": "Table 1", "seeds": [0],
            "variants": [{"name": "mile", "label": "MILE", "overrides": STEPS},
                         {"name": "expert", "label": "Expert", "agent": "expert"}],
            "eval": {"settings": [{"town": "Town05", "routes": [0]}], "weathers": ["CloudyNoon"]},
            "skills": {"skills": ["stop_red", "lead_brake"], "instances": 2},
            "render": [{"kind": "table", "name": "t", "baseline": "mile"}, {"kind": "skills", "name": "t_skills"}]}
    path.write_text(yaml.safe_dump(spec))
    return path


def records(folder: Path) -> dict[str, dict]:
    return {p.stem: json.loads(p.read_text()) for p in sorted(folder.glob("*.json"))}


def test_a_spec_without_skills_keeps_the_units_of_its_committed_records():
    plan = expand(load_spec(SPECS_DIR / "components.yaml"), "ci")
    assert not plan.units["skills"]
    assert {u.id for u in plan.all()} == {p.stem for p in (RESULTS / "components" / "ci").glob("*.json")}


def test_a_spec_with_skills_gets_a_skills_unit_per_model_after_its_training(tmp_path):
    """Table 1's spec asking for every skill: 6 trained rows x 3 seeds, each skills unit after its
    training; the expert's one unit (its instances fix its worlds: no seed of its own); every other
    unit as committed."""
    data = yaml.safe_load((SPECS_DIR / "baselines.yaml").read_text())
    data["skills"] = {}
    data["render"].append({"kind": "skills", "name": "table1_skills"})
    (tmp_path / "baselines.yaml").write_text(yaml.safe_dump(data))
    plan = expand(load_spec(tmp_path / "baselines.yaml"), "ci")
    skills, train = plan.units["skills"], {u.id: u for u in plan.units["train"]}
    trained = [u for u in skills if "train" in u.payload]
    assert len(trained) == 18 and [u.name for u in skills if "agent" in u.payload] == ["skills expert"]
    assert {(u.payload["variant"], u.payload["seed"]) for u in trained} == \
        {(t.payload["variant"], t.payload["seed"]) for t in train.values()}
    for u in trained:
        assert u.after == (f"train-{u.payload['train']}",) and u.after[0] in train
        assert train[u.after[0]].payload["seed"] == u.payload["seed"]
    assert len({u.key for u in plan.all()}) == len(plan.all())
    others = {u.id for u in plan.all() if u.stage != "skills"}
    assert others == {p.stem for p in (RESULTS / "baselines" / "ci").glob("*.json")}
    # a model's wave under --budget holds its skills unit
    by_name = {m.name: {u.stage for u in m.units} for m in models(plan)}
    assert by_name["mile seed 2"] == {"train", "evaluate", "skills"}
    assert by_name["expert seed 0"] == {"evaluate", "skills"}
    assert by_name["expert seed 1"] == {"evaluate"}


def test_a_skills_unit_is_priced_per_instance(tmp_path):
    """By the seconds per instance of its agent's skills records; without one, SKILL_INSTANCE_S each."""
    plan = expand(load_spec(tiny(tmp_path / "tiny.yaml")), "ci")
    mile, expert = plan.units["skills"]
    costs = CostModel.from_records(tmp_path, "ci", {"collect": 1, "train": 1, "route": 1}, 1)
    costs.know(plan.units["train"])
    assert costs.seconds(mile) == (SKILL_INSTANCE_S * 4, "profile")  # 2 skills x 2 instances
    train = plan.units["train"][0]  # a MILE's training, and a skills record of it in another spec
    write_json(tmp_path / "other" / "ci" / f"train-{train.key}.json",
               {"stage": "train", "status": "done", "hash": train.key, "wall_seconds": 1.0, "payload": train.payload})
    write_json(tmp_path / "other" / "ci" / "skills-x.json",
               {"stage": "skills", "status": "done", "hash": "x", "wall_seconds": 30.0,
                "payload": {"train": train.key, "skills": [], "instances": None}, "metrics": {"instances": 10}})
    costs = CostModel.from_records(tmp_path, "ci", {"collect": 1, "train": 1, "route": 1}, 1)
    costs.know(plan.units["train"])
    assert costs.seconds(mile) == (12.0, "similar") and costs.seconds(expert)[1] == "profile"


@pytest.fixture(scope="module")
def first_run(tmp_path_factory):
    root = tmp_path_factory.mktemp("skills")
    args = [str(tiny(root / "tiny.yaml")), "--profile", "ci", "--launcher", "debug", "--results",
            str(root / "results"), "--tables", str(root / "tables"), "--cache", str(root / "cache")]
    return root, args, main(args)


def test_a_spec_with_skills_runs_to_its_skills_table(first_run):
    root, _, code = first_run
    assert code == 0
    recs = records(root / "results" / "tiny_skills" / "ci")
    skills = {r["name"]: r for r in recs.values() if r["stage"] == "skills"}
    assert sorted(skills) == ["skills expert", "skills mile seed 0"]
    train = next(r for r in recs.values() if r["stage"] == "train")
    assert skills["skills mile seed 0"]["weights_sha256"] == train["weights_sha256"]
    for r in skills.values():
        assert [(row["name"], row["n"]) for row in r["skills"]] == [("stop_red", 2), ("lead_brake", 2)]
        assert r["threads"] == 1 and len(r["instances"]) == 4
    out = root / "tables" / "tiny_skills" / "ci"
    md = (out / "t_skills.md").read_text()
    assert "|  | DS | stop_red | lead_brake |" in md
    assert re.search(r"^\| MILE \| \d+\.\d \| \d/2, \d+ % \[[\d.]+, [\d.]+\] \| \d/2, ", md, re.M), md
    assert re.search(r"^\| Expert \| 100\.0 \| 2/2, 100 % \[34\.2, 100\.0\] \| 2/2, 100 % ", md, re.M), md
    assert "stop\\_red" in (out / "t_skills.tex").read_text()
    csv = (out / "t_skills.csv").read_text()
    assert csv.startswith("variant,label,skill,seeds,passes,n,rate,low,high,driving_score")


def test_a_rerun_with_skills_is_all_cached(first_run, capsys):
    root, args, _ = first_run
    before = records(root / "results" / "tiny_skills" / "ci")
    assert main(args) == 0
    assert records(root / "results" / "tiny_skills" / "ci") == before
    out = capsys.readouterr().out
    for stage, n in (("train", 1), ("evaluate", 2), ("skills", 2)):
        assert re.search(rf"^\s*{stage}\s+{n}\s+{n}\s+0\s+0\s+0$", out, re.M), out


def test_a_skills_unit_to_run_retrains_a_model_whose_checkpoint_is_gone(first_run, tmp_path, capsys):
    """Records without checkpoints (a fresh clone): a lost skills record retrains its model, with the
    same weights (portable kernels) and the same skills, and the evaluations stay as they were."""
    root, args, _ = first_run
    shutil.copytree(root / "results", tmp_path / "results")
    folder = tmp_path / "results" / "tiny_skills" / "ci"
    (tmp_path / "cache").mkdir()
    os.symlink(root / "cache" / "data", tmp_path / "cache" / "data")  # the same shards: no collection
    before = records(folder)
    lost = next(k for k, r in before.items() if r["name"] == "skills mile seed 0")
    (folder / f"{lost}.json").unlink()
    clone = [args[0], "--profile", "ci", "--launcher", "debug", "--results", str(tmp_path / "results"),
             "--tables", str(tmp_path / "tables"), "--cache", str(tmp_path / "cache")]
    assert main(clone) == 0
    out = capsys.readouterr().out
    assert re.search(r"^\s*train\s+1\s+0\s+1\s+0\s+0$", out, re.M), out
    assert re.search(r"^\s*skills\s+2\s+1\s+1\s+0\s+0$", out, re.M), out
    after = records(folder)
    assert after[lost]["weights_sha256"] == before[lost]["weights_sha256"]
    assert after[lost]["skills"] == before[lost]["skills"]
    assert all(after[k] == r for k, r in before.items() if r["stage"] == "evaluate")


def test_a_missing_skills_record_stops_the_render_unless_partial(first_run, tmp_path, capsys):
    root, args, _ = first_run
    shutil.copytree(root / "results" / "tiny_skills" / "ci", tmp_path / "results")
    plan = expand(load_spec(args[0]), "ci")
    expert = next(u for u in plan.units["skills"] if u.name == "skills expert")
    (tmp_path / "results" / f"{expert.id}.json").unlink()
    assert render(plan, tmp_path / "results", tmp_path / "tables", partial=False) == 1
    assert "skills expert" in capsys.readouterr().err and not (tmp_path / "tables").exists()
    assert render(plan, tmp_path / "results", tmp_path / "tables", partial=True) == 0
    md = (tmp_path / "tables" / "t_skills.md").read_text()
    assert "| MILE |" in md and "| Expert |" not in md


@pytest.mark.parametrize("change,message", [
    ({"skills": {"skills": ["stop_redd"]}}, "skills.skills: unknown skill 'stop_redd' (did you mean 'stop_red'?)"),
    ({"skills": {"skills": ["stop_red", "stop_red"]}}, "skills.skills: each skill once, got ['stop_red', 'stop_red']"),
    ({"skills": {"instances": 0}}, "skills.instances: 0 is not allowed; the instances of each skill to drive, 1 or more"),
    ({"skills": {"instances": "five"}}, "spec.skills.instances: expected an integer"),
    ({"skills": ["stop_red"]}, "spec.skills: expected a mapping"),
    ({"skills": {"skill": ["stop_red"]}}, "unknown key 'skill'; allowed: skills, instances"),
    ({"render": [{"kind": "skills", "name": "s"}]}, "render.s.kind: a skills table needs the spec's skills key"),
    ({"skills": {}, "render": [{"kind": "skills", "name": "s", "reference": "table1"}]},
     "render.s.reference: the paper has no skills table to compare with"),
])
def test_bad_skills_values_exit_2_naming_the_key_and_what_is_allowed(tmp_path, capsys, change, message):
    path = tmp_path / "spec.yaml"
    path.write_text(yaml.safe_dump({**MINIMAL, **change}))
    assert main([str(path), "--profile", "ci", "--dry-run", "--cache", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"error: {path}: ") and message in err and len(err.strip().splitlines()) == 1, err


def test_loading_a_spec_with_skills_and_its_skills_table_import_no_torch():
    code = ("import sys, benchmark.specs.plan, benchmark.specs.costs, benchmark.report.outputs; "
            "from benchmark.specs.schema import load_spec; load_spec('ablations/baselines.yaml');"
            "assert 'torch' not in sys.modules and 'benchmark.skills' not in sys.modules")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=RESULTS.parent)
    assert done.returncode == 0, done.stderr


def test_the_cli_drives_the_trained_mile_in_the_mode_it_is_given(first_run, tmp_path, capsys):
    root, _, _ = first_run
    run = next((root / "cache").rglob("checkpoint.pt")).parent
    out = tmp_path / "skills.json"
    assert skills_cli.main(["--agent", "mile", "--checkpoint", str(run), "--mode", "reset", "--skills", "go_green",
                            "--instances", "1", "--json", str(out)]) == 0
    assert json.loads(out.read_text())["mode"] == "reset"
    assert "mile, profile ci, reset: skills suite" in capsys.readouterr().out
