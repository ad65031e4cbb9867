"""PPO fine-tuning of Roach's coach in the simulator (Zhang et al. 2021 train their coach with PPO
alone; ours starts from the coach trained on the expert data, roach.py): the reinforcement phase
that Roach declares between its coach's and its agent's (`Roach.phases`), run by the training loop.

The coach drives train-town episodes on its privileged input (BEV labels, route map, speed, its
previous action: no camera is rendered), sampling its Beta actions; Roach's reward comes from
the env (benchmark/metrics.py `step_reward`), and an infraction (a collision, a red light) ends
the episode with Roach's terminal reward of -1. Advantages by GAE; the clipped surrogate with
entropy bonus and value loss, Roach's settings (`PpoConfig`). Values stay in the coach's units,
returns x (1 - gamma), as its offline TD training keeps them.

The state after each iteration (coach, optimizer, random generators, next episode) is written to
`ppo.pt` in the run folder, so a kill resumes at the last whole iteration.
"""

from __future__ import annotations

import json
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import torch
from torch.distributions import Beta

from benchmark.checkpoint import save_atomic
from benchmark.data.collection import DataConfig, episode_settings
from benchmark.models.baselines.roach import EPS, Roach
from benchmark.sensors.suite import make_urban_env

STATE = "ppo.pt"
PPO_SEED = 104729  # the coach's episodes: data seed + this, routes the expert data has not
INFRACTIONS = ("collision", "red_light")  # event types that end a PPO episode (prefixes)
TERMINAL_REWARD = -1.0


def coach_input(obs: dict, previous_action: np.ndarray) -> tuple[torch.Tensor, ...]:
    """One observation as the coach's batch of one: bev, route_map, speed, previous action."""
    return (torch.tensor(obs["bev"])[None], torch.tensor(obs["route_map"])[None],
            torch.tensor(obs["speed"], dtype=torch.float32)[None], torch.tensor(previous_action, dtype=torch.float32)[None])


def policy(coach, inputs: tuple[torch.Tensor, ...]) -> tuple[Beta, torch.Tensor]:
    """The coach's Beta over [acceleration, steering] mapped to (0, 1), and its value (N,)."""
    _, concentration, value = coach(*inputs)
    return Beta(concentration[..., 0], concentration[..., 1]), value


def gae(rewards: torch.Tensor, values: torch.Tensor, next_values: torch.Tensor, ends: torch.Tensor,
        gamma: float, lam: float) -> tuple[torch.Tensor, torch.Tensor]:
    """Advantages and returns (N,) of transitions in order; `ends` marks an episode's last one,
    whose `next_values` is 0 if it ended in an infraction and the value of its last state if cut."""
    advantages = torch.zeros_like(rewards)
    running = torch.zeros(())
    for t in range(len(rewards) - 1, -1, -1):
        delta = rewards[t] + gamma * next_values[t] - values[t]
        running = delta + gamma * lam * (1.0 - ends[t]) * running
        advantages[t] = running
    return advantages, advantages + values


@torch.no_grad()
def rollout(coach, data: DataConfig, steps: int, first_episode: int, gamma: float) -> tuple[dict[str, torch.Tensor], int, dict]:
    """Whole episodes driven by the coach until `steps` transitions: (transitions, next episode
    index, stats). Rewards are scaled by (1 - gamma), the coach's value units."""
    sensors = replace(data.sensors, camera=None, lidar=None)
    keys = ("bev", "route_map", "speed", "previous_action", "x", "log_prob", "value", "reward", "next_value", "end")
    out: dict[str, list] = {k: [] for k in keys}
    episode, returns, infractions = first_episode, [], 0
    while len(out["reward"]) < steps:
        town, weather, seed = episode_settings(data, episode)
        env = make_urban_env(town=town, weather=weather, route="random", seed=seed, world=data.world,
                             sensors=sensors, route_length=data.route_length)
        obs, _ = env.reset(seed=seed)
        previous, total = np.zeros(2, np.float32), 0.0
        for frame in range(data.frames):
            inputs = coach_input(obs, previous)
            dist, value = policy(coach, inputs)
            x = dist.sample().clamp(EPS, 1 - EPS)  # torch's generator: its state travels in ppo.pt
            action = (2 * x[0] - 1).numpy().astype(np.float32)
            obs, reward, term, trunc, info = env.step(action)
            infraction = any(e["type"].startswith(INFRACTIONS) for e in info["events"])
            reward = TERMINAL_REWARD if infraction else reward
            end = infraction or term or trunc or frame == data.frames - 1
            if infraction or term:
                next_value = 0.0
            elif end:  # cut short: bootstrap from the last state
                next_value = float(policy(coach, coach_input(obs, action))[1])
            else:
                next_value = float("nan")  # the next transition's value, filled in below
            recorded = (*inputs, x, dist.log_prob(x).sum(-1), value,
                        torch.tensor([(1 - gamma) * reward]), torch.tensor([next_value]), torch.tensor([float(end)]))
            for k, v in zip(keys, recorded, strict=True):
                out[k].append(v)
            total += reward
            infractions += infraction
            previous = action
            if end:
                break
        returns.append(total)
        episode += 1
    batch = {k: torch.cat(v) for k, v in out.items()}
    following = torch.cat([batch["value"][1:], batch["value"][-1:]])  # the value of the next state
    batch["next_value"] = torch.where(batch["next_value"].isnan(), following, batch["next_value"])
    stats = {"episodes": episode - first_episode, "mean_return": float(np.mean(returns)),
             "infractions": infractions}
    return batch, episode, stats


def update(coach, optimizer: torch.optim.Optimizer, batch: dict[str, torch.Tensor], cfg, gamma: float) -> dict:
    """Roach's PPO update of one rollout: `epochs` passes of minibatches, stopped early once the
    approximate KL to the rollout's policy passes 1.5 x target_kl (as stable-baselines3)."""
    advantages, returns = gae(batch["reward"], batch["value"], batch["next_value"], batch["end"], gamma,
                              cfg.gae_lambda)
    inputs = [batch[k] for k in ("bev", "route_map", "speed", "previous_action")]
    n, stats = len(returns), {}
    for epoch in range(cfg.epochs):
        kls = []
        for idx in torch.randperm(n).split(cfg.batch_size):
            dist, value = policy(coach, tuple(x[idx] for x in inputs))
            log_prob = dist.log_prob(batch["x"][idx]).sum(-1)
            ratio = torch.exp(log_prob - batch["log_prob"][idx])
            adv = advantages[idx]
            adv = (adv - adv.mean()) / (adv.std() + 1e-8) if len(idx) > 1 else adv
            surrogate = -torch.min(ratio * adv, ratio.clamp(1 - cfg.clip, 1 + cfg.clip) * adv).mean()
            value_loss = (value - returns[idx]).pow(2).mean()
            entropy = dist.entropy().sum(-1).mean()
            loss = surrogate + cfg.value_coef * value_loss - cfg.entropy * entropy
            optimizer.zero_grad(set_to_none=True)
            loss.backward()
            torch.nn.utils.clip_grad_norm_(coach.parameters(), cfg.max_grad_norm)
            optimizer.step()
            kls.append(float((batch["log_prob"][idx] - log_prob.detach()).mean()))
            stats = {"surrogate": surrogate.item(), "value_loss": value_loss.item(), "entropy": entropy.item()}
        stats.update(epochs=epoch + 1, approx_kl=float(np.mean(kls)))
        if np.mean(kls) > 1.5 * cfg.target_kl:
            break
    return stats


def ppo_episodes(data: DataConfig) -> DataConfig:
    """The coach's PPO episodes: the profile's data settings on seeds the expert data has not."""
    return replace(data, seed=data.seed + PPO_SEED)


def fine_tune(model: Roach, data: DataConfig, out: Path, quiet: bool = False) -> None:
    """Run the coach's PPO iterations not done yet (resuming from out/ppo.pt) and leave the coach's
    weights in `model`; every iteration's log line goes to out/ppo.jsonl (and ppo.pt)."""
    cfg, gamma, coach = model.ppo, model.cfg.gamma, model.coach
    optimizer = torch.optim.Adam(coach.parameters(), lr=cfg.lr)
    data = ppo_episodes(data)
    path = out / STATE
    state = torch.load(path, weights_only=False) if path.exists() else {"iteration": 0, "episode": 0, "log": []}
    if path.exists():
        coach.load_state_dict(state["coach"])
        optimizer.load_state_dict(state["optimizer"])
        torch.set_rng_state(state["rng"])
    coach.train()
    while state["iteration"] < cfg.iterations:
        start = time.perf_counter()
        batch, episode, stats = rollout(coach, data, cfg.rollout_steps, state["episode"], gamma)
        stats.update(update(coach, optimizer, batch, cfg, gamma), iteration=state["iteration"] + 1,
                     transitions=len(batch["reward"]), seconds=round(time.perf_counter() - start, 2))
        state = {"iteration": state["iteration"] + 1, "episode": episode, "log": [*state["log"], stats],
                 "coach": coach.state_dict(), "optimizer": optimizer.state_dict(), "rng": torch.get_rng_state()}
        save_atomic(state, path)
        (out / "ppo.jsonl").write_text("".join(json.dumps(line) + "\n" for line in state["log"]))
        if not quiet:
            print(f"coach PPO {stats['iteration']}/{cfg.iterations}: mean return {stats['mean_return']:.1f} "
                  f"over {stats['episodes']} episodes, {stats['infractions']} infractions, {stats['seconds']} s")


def coach_summary(out: Path) -> dict[str, list]:
    """Per iteration: the coach's mean episode return (Roach's reward, unscaled) and infractions."""
    log = torch.load(out / STATE, weights_only=False)["log"]
    return {"mean_return": [line["mean_return"] for line in log], "infractions": [line["infractions"] for line in log]}
