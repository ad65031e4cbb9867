"""One function that builds any agent from the name `benchmark.drive --agent` takes: the privileged
agents, a user's `module:Class`, or the model a checkpoint holds. drive, the runner, the on-policy
rounds and the skills suite all build their agents here."""

from __future__ import annotations

from pathlib import Path
from typing import Callable

from benchmark.evaluate.agent import Agent
from benchmark.evaluate.agent_import import is_import_path, load_class
from benchmark.profiles import Profile, get_profile
from benchmark.sim.expert import AGENTS as PRIVILEGED
from benchmark.sim.town import TownError, unknown


def agent_factory(agent: str | None, checkpoint: str | Path | None = None, profile: str | None = None,
                  kwargs: dict | None = None, mode: str = "recurrent", decode: int = 0, noise: float = 0.5,
                  imagination_ratio: float = 0.0, seed: int = 0,
                  bev_iou: bool = False) -> tuple[Callable[[int], Agent], Profile]:
    """(make_agent(slots), the profile it drives in) for `agent` as `benchmark.drive --agent` names
    it: expert or lane_keeper, or a user's module:Class or path/to/file.py:Class built with `kwargs`,
    in the profile named `profile`; or the model trained in `checkpoint` (mile, a baseline or a
    model of the user's; None: whichever it holds) in its checkpoint's profile. MILE deploys in
    `mode` with `noise`, the `seed` of that noise and an `imagination_ratio`; `bev_iou` scores its
    decoded BEV, `decode` decodes it every n-th tick for a video. Raises TownError (a name that
    names no agent), CheckpointError, AgentError."""
    # Imported here: torch and the models load only for the agents that need them.
    from benchmark.evaluate.agents import MileAgent, Privileged, load_checkpoint
    from benchmark.evaluate.baseline_agents import BaselineAgent
    from benchmark.evaluate.user_agents import UserAgent
    from benchmark.models.registry import BASELINES

    learned = ["mile", *BASELINES]
    if agent is not None and is_import_path(agent):
        load_class(agent)  # importable and an Agent: checked before anything drives
        used = get_profile(profile)
        return lambda slots: UserAgent(agent, used.sensors, used.world.policy_hz, kwargs), used
    if agent in PRIVILEGED:
        return lambda slots: Privileged(agent, slots), get_profile(profile)
    if not checkpoint:
        if agent in learned:
            raise TownError(f"--agent {agent} needs --checkpoint RUN_DIR (without one: {', '.join(PRIVILEGED)})")
        raise TownError(unknown("agent", agent, list(PRIVILEGED) + learned) + ", or module:Class, or "
                        "path/to/file.py:Class, or a model of your own with --checkpoint")
    model, used, cfg = load_checkpoint(checkpoint)
    if agent is not None and cfg.model.name != agent:
        raise TownError(f"{checkpoint} holds a {cfg.model.name} model, not {agent}")
    if cfg.model.name != "mile":  # the baselines and a user's models: no deployment modes
        return lambda slots: BaselineAgent(model, used.sensors, used.world.policy_hz, slots=slots), used
    steps = int(cfg.train.sequence_length)
    return lambda slots: MileAgent(model, used.sensors, mode, steps, noise, imagination_ratio, used.world.policy_hz,
                                   seed, bev_iou, slots, decode=decode), used
