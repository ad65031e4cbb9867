"""The skills suite on the real simulator: the expert passes every skill, the lane keeper fails the
ones it cannot do, the red-light example agent beats it at red lights, an instance's result does not
depend on the instances driven beside it, and a bad skill file is one line and exit 2."""

from __future__ import annotations

import json

import numpy as np
import pytest
import yaml

from benchmark.evaluate.factory import agent_factory
from benchmark.profiles import get_profile
from benchmark.skills import __main__ as cli
from benchmark.skills import run_skills
from benchmark.skills.rules import wilson
from benchmark.skills.scenario import SCENARIO_DIR, load_skill
from benchmark.skills.stage import Stage
from benchmark.skills.trials import drive_instances
from benchmark.sim.expert import Expert

RED_BRAKE = "examples/red_brake.py:RedBrake"


def rates(out: dict) -> dict[str, float]:
    return {s["name"]: s["rate"] for s in out["skills"]}


def test_the_expert_passes_every_skill_and_the_lane_keeper_fails_lights_leads_and_pedestrians():
    expert = run_skills("expert", profile="ci", instances=3)
    assert len(expert["skills"]) == 10 and all(s["n"] == 3 for s in expert["skills"])
    assert all(rate >= 0.95 for rate in rates(expert).values()), rates(expert)
    keeper = run_skills("lane_keeper", profile="ci", skills=["stop_red", "lead_brake", "pedestrian"], instances=3)
    assert all(rate <= 0.2 for rate in rates(keeper).values()), rates(keeper)
    seen = {s["name"]: s["infractions"] for s in keeper["skills"]}
    assert seen["stop_red"]["red_light"] == 3 and seen["lead_brake"]["collision_vehicle"] == 3
    assert seen["pedestrian"].get("collision_pedestrian", 0) >= 2


def test_an_instance_does_not_depend_on_its_batch_and_red_brake_beats_the_lane_keeper():
    """The camera agent drives three red lights alone and three at once in reverse order: the same
    results, instance for instance; and it stops where the lane keeper runs every light."""
    instances = list(load_skill("stop_red").instances[:3])
    make, profile = agent_factory(RED_BRAKE, None, "ci")
    alone = drive_instances(make, instances, profile, batch=1)
    together = drive_instances(make, instances[::-1], profile, batch=3)[::-1]
    strip = lambda r: {k: v for k, v in r.items() if k != "wall_seconds"}  # noqa: E731
    assert [strip(r) for r in alone] == [strip(r) for r in together]
    assert sum(r["passed"] for r in alone) >= 2
    make, profile = agent_factory("lane_keeper", None, "ci")
    assert not any(r["passed"] for r in drive_instances(make, instances, profile))


def test_the_stage_sets_a_lights_phase_and_a_cars_script():
    profile = get_profile("ci")
    waiting = load_skill("go_green").instances[0]
    stage, expert = Stage(waiting, profile, None), Expert()
    while not stage.done:
        stage.step(expert(stage.world))
    green = next(k.t for k in stage.ticks if k.light == "green")
    assert stage.ticks[0].light == "red" and abs(green - waiting.lights[0].remaining) <= 0.2
    lead = load_skill("lead_brake").instances[0]
    stage = Stage(lead, profile, None)
    car = stage.world.cars[-1]
    speeds = []
    while not stage.done:
        stage.step(np.zeros(2, np.float32))  # the ego coasts; the lead follows its script
        speeds.append((stage.world.time, car.speed))
    brake, go = (step.at.time for step in lead.cars[0].script)
    assert [(kind, t) for _, kind, t in stage.trace().fired] == [("brake", pytest.approx(brake, abs=0.1)),
                                                                 ("accelerate", pytest.approx(go, abs=0.1))]
    before = [v for t, v in speeds if t <= brake]
    assert before[-1] == pytest.approx(lead.cars[0].speed, abs=0.05)
    assert min(v for t, v in speeds if brake < t < go) == 0.0 and speeds[-1][1] > 2.0


def test_wilson_interval():
    assert wilson(0, 20) == pytest.approx((0.0, 0.1611), abs=1e-4)
    assert wilson(20, 20) == pytest.approx((0.8389, 1.0), abs=1e-4)
    low, high = wilson(10, 20)
    assert low == pytest.approx(1 - high) and 0.29 < low < 0.3


def test_the_json_holds_a_row_per_skill(tmp_path, capsys):
    out = tmp_path / "skills.json"
    assert cli.main(["--agent", "expert", "--profile", "ci", "--skills", "go_green,yellow", "--instances", "2",
                     "--json", str(out)]) == 0
    rows = json.loads(out.read_text())["skills"]
    assert [r["name"] for r in rows] == ["go_green", "yellow"]
    assert all({"name", "passes", "n", "low", "high", "act_median", "infractions"} <= set(r) for r in rows)
    assert "go_green   2/2 " in capsys.readouterr().out


@pytest.mark.parametrize("change, message", [
    (lambda d: d["groups"][0]["base"]["ego"].update(speed="fast"), "groups[0].base.ego.speed: 'fast' is not allowed"),
    (lambda d: d["groups"][0]["base"]["ego"].update(route=["W1", "G2"]), "from W1 you can drive to H1"),
    (lambda d: d["groups"][0]["base"]["lights"][0].update(state="blue"), "valid: green, yellow, red"),
    (lambda d: d["groups"][0]["base"]["lights"][0].update(remaining=99), "at most 27"),
    (lambda d: d["groups"][0]["vary"].update({"ego.to_line": {"uniform": [20, 400]}}), "instance[0].ego.to_line"),
    (lambda d: d["groups"][0]["vary"].update({"cars[0].gap": [3]}), "the base's cars has 0 entries"),
    (lambda d: d.update(rule="stop_redd"), "did you mean 'stop_red'"),
    (lambda d: d["groups"][0]["base"].update(pedestrians=[{"ahead": 10}]), "missing key 'at'"),
])
def test_a_bad_skill_file_exits_2_on_one_line(tmp_path, capsys, change, message):
    data = yaml.safe_load((SCENARIO_DIR / "stop_red.yaml").read_text())
    change(data)
    path = tmp_path / "mine.yaml"
    path.write_text(yaml.safe_dump(data))
    assert cli.main(["--skills", str(path), "--profile", "ci", "--instances", "1"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and err.startswith(f"error: {path}: ") and message in err, err


def test_a_bad_deployment_mode_exits_2_on_one_line(capsys):
    assert cli.main(["--mode", "resett", "--profile", "ci", "--instances", "1"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "unknown deployment mode 'resett'" in err and "reset, recurrent" in err, err
