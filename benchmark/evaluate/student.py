"""The student at the wheel for on-policy data (DAgger): the training loop collects each round's
episodes with the agent built here from the run's checkpoint, the expert labelling. It lives on
the evaluation side because driving a trained model is what evaluation does; the loop receives it
from its caller (benchmark.train's command line, the runner), never importing it."""

from __future__ import annotations

from functools import partial
from pathlib import Path

import torch

from benchmark.evaluate.agent import Agent
from benchmark.evaluate.factory import agent_factory


def student_agent(run: str, slots: int) -> Agent:
    """The run's current checkpoint as a closed-loop agent driving `slots` episodes at once, on one
    thread (collection runs one worker per core); MILE in its evaluation's default mode, recurrent."""
    torch.set_num_threads(1)
    make_agent, _ = agent_factory(None, run, mode="recurrent")
    return make_agent(slots)


def student_driver(run: Path) -> partial:
    """A picklable factory of the agent, for the collection's worker processes."""
    return partial(student_agent, str(run))
