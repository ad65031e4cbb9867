"""Every agent is an `Agent` (benchmark/evaluate/agent.py), built by the one `agent_factory` (benchmark/evaluate/factory.py) from the
name `--agent` takes: the privileged ones and a user's in the profile asked for, MILE and each
baseline from a checkpoint in its own (ci) profile, and the on-policy student."""

from __future__ import annotations

from pathlib import Path

import pytest
import torch
from omegaconf import OmegaConf

from benchmark.config import compose
from benchmark.evaluate.agent import Agent
from benchmark.evaluate.factory import agent_factory
from benchmark.evaluate.student import student_agent
from benchmark.models.registry import BASELINES, build_model
from benchmark.profiles import profile_from
from benchmark.sim.expert import AGENTS as PRIVILEGED

REPO = Path(__file__).parent.parent


@pytest.mark.parametrize("name", [*PRIVILEGED, "examples.red_brake:RedBrake"])
def test_a_privileged_or_a_users_agent_is_an_agent(monkeypatch, name):
    monkeypatch.syspath_prepend(str(REPO))
    make_agent, profile = agent_factory(name, None, "ci")
    assert isinstance(make_agent(2), Agent) and profile.name == "ci"


def _checkpoint(run: Path, model: str) -> Path:
    """A run folder as benchmark.train leaves it, with the untrained weights of `model` at ci."""
    cfg = compose(["profile=ci", f"model={model}"])
    run.mkdir()
    (run / "config.yaml").write_text(OmegaConf.to_yaml(cfg))
    torch.save({"model": build_model(cfg.model, profile_from(cfg).sensors).state_dict()}, run / "checkpoint.pt")
    return run


@pytest.mark.parametrize("name", ["mile", *BASELINES])
def test_a_trained_model_is_an_agent_in_its_checkpoints_profile(tmp_path, name):
    make_agent, profile = agent_factory(name, _checkpoint(tmp_path / "run", name), "small")
    assert isinstance(make_agent(2), Agent) and profile.name == "ci"


def test_the_on_policy_student_is_an_agent(tmp_path):
    threads = torch.get_num_threads()
    try:
        assert isinstance(student_agent(str(_checkpoint(tmp_path / "run", "mile")), 2), Agent)
    finally:
        torch.set_num_threads(threads)  # the student runs on one thread; the tests after it need not
