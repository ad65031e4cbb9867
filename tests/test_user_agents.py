"""A user's agent outside the package (examples/red_brake.py): driven by path or module name,
scored like the package's rows, and refused with one line when it breaks the protocol."""

from __future__ import annotations

import re
from pathlib import Path

import pytest
import yaml

from benchmark import drive
from benchmark.run import main as run_main
from benchmark.train import __main__ as train_cli

REPO = Path(__file__).parent.parent
EXAMPLE = str(REPO / "examples" / "red_brake.py") + ":RedBrake"


def test_a_users_agent_file_drives_and_scores(tmp_path):
    out = tmp_path / "r.json"
    assert drive.main(["--agent", EXAMPLE, "--town", "Town05", "--routes", "0", "--profile", "ci",
                       "--json", str(out), "--agent-kwargs", '{"cruise": 4.0}']) == 0
    text = out.read_text()
    assert '"route_completion"' in text and "red_brake.py:RedBrake" in text


def _write(tmp_path: Path, body: str) -> str:
    path = tmp_path / "mine.py"
    path.write_text(body)
    return str(path)


AGENT = "from benchmark.evaluate.agent import Agent\n\nclass A(Agent):\n"
INIT = "    def __init__(self, sensors, hz):\n        pass\n"
RESET = "    def reset(self, slot=0):\n        pass\n"


def _acting(action: str) -> str:
    """An Agent's act that returns `action` for every route it drives."""
    return f"    def act(self, observations, envs):\n        return [None if o is None else {action} for o in observations]\n"


@pytest.mark.parametrize("make, message", [
    (lambda t: "examples/nothing_here.py:X", "no file examples/nothing_here.py"),
    (lambda t: "examples.red_brake:Nope", "has no class Nope; its classes: RedBrake"),
    (lambda t: _write(t, "raise RuntimeError('broken on import')\n") + ":A", "RuntimeError: broken on import"),
    (lambda t: _write(t, "class A:\n" + INIT + "    def __call__(self, obs, env):\n        return [0.0, 0.0]\n") + ":A",
     "A must subclass benchmark.evaluate.agent.Agent (docs/agents.md)"),
    (lambda t: _write(t, AGENT + INIT + RESET) + ":A", "A does not define act, which an Agent must"),
    (lambda t: _write(t, AGENT + "    def __init__(self, sensors):\n        pass\n" + RESET + _acting("[0.0, 0.0]")) + ":A",
     "A(sensors, policy_hz, **kwargs) failed"),
    (lambda t: _write(t, AGENT + INIT + RESET + _acting("[0.5]")) + ":A",
     "returned an action of shape (1,), expected (2,)"),
    (lambda t: _write(t, AGENT + INIT + RESET + _acting("[3.0, 0.0]")) + ":A", "expected finite values in [-1, 1]"),
    (lambda t: _write(t, AGENT + INIT + RESET + "    def act(self, observations, envs):\n        return None\n") + ":A",
     "act returned None, expected a list of one action per slot"),
])
def test_an_agent_that_breaks_the_protocol_exits_2_naming_what(tmp_path, capsys, make, message):
    code = drive.main(["--agent", make(tmp_path), "--town", "Town05", "--routes", "0", "--profile", "ci"])
    err = capsys.readouterr().err.strip()
    assert code == 2 and err.count("\n") == 0 and message in err, err


def test_a_users_agent_and_model_are_rows_of_a_table_beside_mile(tmp_path, monkeypatch):
    """A copy of Table 1's spec, cut to MILE, the user's agent by module name, the user's model
    (examples/tiny_cnn.py, its config on MILE_BENCH_CONFIG_PATH), trained and driven by the runner,
    and the expert; its skills table cut to one instance of one skill."""
    monkeypatch.setenv("MILE_BENCH_CACHE", str(tmp_path / "cache"))
    monkeypatch.setenv("MILE_BENCH_CONFIG_PATH", str(REPO / "examples" / "conf"))
    monkeypatch.syspath_prepend(str(REPO))
    spec = yaml.safe_load((REPO / "ablations" / "baselines.yaml").read_text())
    steps = ["train.steps=12", "train.checkpoint_every=6", "train.log_every=6"]
    spec["variants"] = [{"name": "mile", "label": "MILE", "overrides": steps},
                        {"name": "red_brake", "label": "Red brake (user)", "agent": "examples.red_brake:RedBrake",
                         "agent_kwargs": {"cruise": 4.0}},
                        {"name": "tiny_cnn", "label": "Tiny CNN (user)", "overrides": ["model=tiny_cnn", *steps]},
                        {"name": "expert", "label": "Expert", "agent": "expert"}]
    spec["seeds"] = [0]
    spec["eval"]["settings"] = [{"town": "Town05", "routes": [0]}]
    spec["skills"] = {"skills": ["stop_red"], "instances": 1}
    spec["render"].append({"kind": "skills", "name": "table1_skills"})
    path = tmp_path / "mine.yaml"
    path.write_text(yaml.safe_dump(spec))
    assert run_main([str(path), "--profile", "ci", "--launcher", "debug", "--results", str(tmp_path / "results"),
                     "--tables", str(tmp_path / "tables"), "--video", str(tmp_path / "videos")]) == 0
    clips = list((tmp_path / "videos").rglob("*.mp4"))  # the failed routes of the units that ran
    assert clips and all(c.parent.parent == tmp_path / "videos" for c in clips)
    table = (tmp_path / "tables" / "baselines" / "ci" / "table1.md").read_text()
    skills = (tmp_path / "tables" / "baselines" / "ci" / "table1_skills.md").read_text()
    for label in ("Red brake (user)", "Tiny CNN (user)"):
        rows = [line for line in table.splitlines() if line.startswith(f"| {label}")]
        assert len(rows) == 2  # in the table and in its per-route statistics, with its difference to MILE
        assert re.search(rf"^\| {re.escape(label)} \| [\d.]+ \| [01]/1, ", skills, re.M), skills
    assert "MILE" in table and "Expert" in table


def test_an_agent_that_is_not_privileged_sees_its_sensors_only(tmp_path):
    seen = tmp_path / "seen.txt"
    path = _write(tmp_path, AGENT + INIT + RESET + f"""
    def act(self, observations, envs):
        with open({str(seen)!r}, "a") as f:
            for obs, env in zip(observations, envs):
                if obs is not None:
                    f.write(",".join(sorted(obs)) + ";" + str(env is None) + "\\n")
        return [None if obs is None else [0.0, 0.0] for obs in observations]
""")
    assert drive.main(["--agent", path + ":A", "--town", "Town05", "--routes", "0", "--profile", "ci"]) == 0
    keys, no_env = seen.read_text().splitlines()[0].split(";")
    assert "vehicles" not in keys and "light" not in keys and "image" in keys and no_env == "True"


@pytest.mark.parametrize("text, message", [
    ("name: mine\nentry: examples.nothing:Model\n", "model mine: entry 'examples.nothing:Model': ModuleNotFoundError"),
    ("name: mine\nentry: examples.red_brake:RedBrake\n", "must subclass benchmark.models.trainable.Trainable"),
    ("name: mine\n", "unknown model 'mine'"),
])
def test_a_users_model_config_that_names_no_model_exits_2(tmp_path, monkeypatch, capsys, text, message):
    (tmp_path / "conf" / "model").mkdir(parents=True)
    (tmp_path / "conf" / "model" / "mine.yaml").write_text(text)
    monkeypatch.setenv("MILE_BENCH_CONFIG_PATH", str(tmp_path / "conf"))
    monkeypatch.syspath_prepend(str(REPO))
    assert train_cli.main(["model=mine", "profile=ci", f"out={tmp_path / 'run'}"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and message in err, err
    assert not (tmp_path / "run").exists()
