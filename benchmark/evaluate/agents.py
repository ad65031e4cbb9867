"""The privileged agents and MILE's for closed-loop driving, once per 5 Hz tick: each an `Agent`
(benchmark/evaluate/agent.py) driving `slots` routes at once.

`MileAgent` deploys a trained world model in one of the paper's modes:
  reset            re-run the last T frames from a zero state every tick (the paper's 6.2 Hz)
  recurrent        keep (h, s) and do one observe step per new frame (43 Hz in the paper)
  recurrent_noise  the same with Gaussian noise on the carried state (does the model use its past?)
and, with an imagination ratio R, within every 2 s window imagines the last R of it from the
prior (mean, with the policy's own action) instead of observing (paper, appendix).
"""

from __future__ import annotations

import time
from collections import deque
from dataclasses import replace
from pathlib import Path

import numpy as np
import torch
from omegaconf import OmegaConf

from benchmark import kernels
from benchmark.evaluate.agent import Agent
from benchmark.evaluate.modes import MODES
from benchmark.models.registry import build_model
from benchmark.profiles import profile_from
from benchmark.sensors.suite import SensorConfig
from benchmark.sim.expert import AGENTS as PRIVILEGED

IMAGINATION_WINDOW = 2.0  # seconds


class Privileged(Agent):
    """The expert or the lane keeper: they read the world, not the sensors; one per slot."""

    sensors = None  # no sensor rendered: the world is what they read
    privileged = True

    def __init__(self, name: str, slots: int = 1) -> None:
        self.name = name
        self.policies = [PRIVILEGED[name]() for _ in range(slots)]

    def reset(self, slot: int = 0) -> None:
        self.policies[slot] = PRIVILEGED[self.name]()

    def act(self, observations: list[dict | None], envs: list) -> list[np.ndarray | None]:
        return [None if obs is None else self.policies[k](env.world)
                for k, (obs, env) in enumerate(zip(observations, envs))]


class CheckpointError(FileNotFoundError):
    """A --checkpoint that names no trained run."""


def load_checkpoint(path: str | Path) -> tuple[torch.nn.Module, object, dict]:
    """(model in eval mode, its profile, its composed config) from a run folder or checkpoint file."""
    path = Path(path)
    run = path if path.is_dir() else path.parent
    weights = run / "checkpoint.pt" if path.is_dir() else path
    for needed in (run / "config.yaml", weights):
        if not needed.is_file():
            raise CheckpointError(f"no checkpoint at {path}: {needed} is missing "
                                  "(give a run folder of benchmark.train, or its checkpoint.pt)")
    cfg = OmegaConf.load(run / "config.yaml")
    profile = profile_from(cfg)
    kernels.use(profile.kernels)  # before the model's first tensor operation
    model = build_model(cfg.model, profile.sensors)
    ckpt = torch.load(weights, map_location="cpu", weights_only=False)
    model.load_state_dict(ckpt["model"])
    return model.eval(), profile, cfg


def stack_frames(frames: list[dict[str, torch.Tensor]]) -> dict[str, torch.Tensor]:
    """Frames of batch 1 -> one batch. Images stay in the memory layout of one frame's view of the
    camera's (H, W, 3) array, channels last, so that a convolution sees the same layout at every
    batch size (oneDNN picks its algorithm by layout)."""
    if len(frames) == 1:
        return frames[0]
    out = {k: torch.cat([f[k] for f in frames]) for k in frames[0] if k != "image"}
    if "image" in frames[0]:
        out["image"] = torch.cat([f["image"].permute(0, 2, 3, 1) for f in frames]).permute(0, 3, 1, 2)
    return out


class MileAgent(Agent):
    """MILE driving `slots` routes at once: one forward pass per tick for all of them, each slot
    with its own state. The model always runs at batch `slots` (idle slots get zero inputs), so a
    route's actions do not depend on the routes beside it (benchmark/evaluate/closed_loop.py)."""

    def __init__(self, model, sensors: SensorConfig, mode: str = "recurrent", sequence_length: int = 12,
                 noise: float = 0.5, imagination_ratio: float = 0.0, policy_hz: int = 5, seed: int = 0,
                 bev_iou: bool = False, slots: int = 1, decode: int = 0) -> None:
        """`bev_iou` also decodes the BEV every tick and scores it against the labels (slower);
        `decode` n > 0 decodes it every n-th tick of a route only, keeping each slot's last one in
        `decoded` (for a video that records every n-th tick)."""
        if mode not in MODES:
            raise ValueError(f"unknown deployment mode {mode!r}; valid: {', '.join(MODES)}")
        self.model, self.mode, self.slots = model, mode, slots
        # The sensors MILE reads; the BEV labels (1 ms a frame) only to score its decoded BEV.
        self.sensors = replace(sensors, lidar=None, bev=sensors.bev if bev_iou else None)
        self.T = sequence_length if model.rssm is not None else 1
        self.noise, self.seed = noise, seed
        window = int(round(IMAGINATION_WINDOW * policy_hz))
        self.imagine_steps = int(round(imagination_ratio * window))
        self.window = window
        self.bev_iou, self.decode_every = bev_iou, 1 if bev_iou else int(decode)
        self.decode = False  # this tick's: decode_every divides a live slot's tick
        self.decoded: list[np.ndarray | None] = [None] * slots  # (S, S) class map of the last tick
        self.imagining = [False] * slots  # the last tick imagined
        shape = sensors.camera.shape
        r = sensors.route.size
        self.blank = {"image": torch.zeros(1, *shape, 3, dtype=torch.uint8).permute(0, 3, 1, 2),
                      "route": torch.zeros(1, r, r, dtype=torch.uint8), "speed": torch.zeros(1, 1)}
        self.h = self.s = None  # (slots, ...) recurrent state, made at the first tick
        self.x = self.r = None  # (slots, ...) last observed embedding and route feature (a one-frame model)
        self.previous = torch.zeros(slots, 2)
        self.observed = [False] * slots  # the slot has observed a frame since its reset
        self.tick = [0] * slots
        self.frames = [deque(maxlen=self.T) for _ in range(slots)]  # reset mode's buffers
        self.generators = [torch.Generator() for _ in range(slots)]
        self.seconds: list[list[float]] = [[] for _ in range(slots)]
        self.iou = np.zeros((slots, 2, 8))  # per slot: intersections, unions of the decoded BEV and the labels
        for k in range(slots):
            self.reset(k)

    def reset(self, slot: int = 0) -> None:
        """A new route in `slot`: a zero state, no frames, the noise generator seeded anew."""
        self.frames[slot].clear()
        self.previous[slot] = 0
        self.observed[slot] = False
        self.tick[slot] = 0
        self.generators[slot].manual_seed(self.seed)
        self.seconds[slot] = []
        self.iou[slot] = 0
        if self.h is not None:
            self.h[slot] = 0
            self.s[slot] = 0

    @torch.no_grad()
    def act(self, observations: list[dict | None], envs: list) -> list[np.ndarray | None]:
        """One tick of every slot; None marks an idle slot (its action is None)."""
        start = time.perf_counter()
        live = [k for k, o in enumerate(observations) if o is not None]
        self.decode = self.decode_every > 0 and any(self.tick[k] % self.decode_every == 0 for k in live)
        frames = [self._frame(o) for o in observations]
        imagine = [o is not None and self.imagine_steps > 0 and self.tick[k] % self.window >= self.window - self.imagine_steps
                   for k, o in enumerate(observations)]
        if self.model.rssm is None:
            out = self._single_frame(frames, imagine)
        elif self.mode == "reset":
            out = self._reset_mode(frames, imagine, live)
        else:
            out = self._step(frames, imagine, live)
        action = out["action"].float().clamp(-1, 1)
        actions: list[np.ndarray | None] = [None] * self.slots
        seconds = (time.perf_counter() - start) / max(len(live), 1)
        for k in live:
            t = self.tick[k]
            self.previous[k] = action[k]
            self.tick[k] += 1
            self.seconds[k].append(seconds)
            actions[k] = action[k].numpy()
            self.imagining[k] = imagine[k] and t > 0
            if self.decode and t % self.decode_every == 0:
                self.decoded[k] = out["bev"]["segmentation"][-1][k].argmax(0).numpy().astype(np.uint8)
            if self.bev_iou and "bev" in observations[k]:
                self._score(out["bev"]["segmentation"][-1][k], observations[k]["bev"], k)
        return actions

    def _frame(self, obs: dict | None) -> dict:
        if obs is None:
            return self.blank
        return {"image": torch.tensor(obs["image"]).permute(2, 0, 1)[None],
                "route": torch.tensor(obs["route_map"])[None],
                "speed": torch.tensor(obs["speed"])[None].float()}

    def _single_frame(self, frames: list[dict], imagine: list[bool]) -> dict:
        """A model without memory cannot imagine: while MILE imagines, it acts on its last observed
        frame (the paper's one-frame baseline of Figure 4)."""
        observe = [not i or not self.observed[k] for k, i in enumerate(imagine)]
        if any(observe):
            x, r = self.model.embed(**stack_frames(frames))
            if self.x is None:
                self.x, self.r = x, r
            else:
                keep = torch.tensor([not o for o in observe])
                self.x = torch.where(keep.view(-1, *[1] * (x.dim() - 1)), self.x, x)
                self.r = torch.where(keep.view(-1, 1), self.r, r)
            for k, o in enumerate(observe):
                self.observed[k] = self.observed[k] or o
        return self.model.heads(self.x, self.r, decode=self.decode)

    def _step(self, frames: list[dict], imagine: list[bool], live: list[int]) -> dict:
        """Recurrent modes: one observe (or imagine) step of every slot from its carried state."""
        model = self.model
        if self.h is None:
            self.h, self.s = model.rssm.initial(self.slots, torch.device("cpu"))
        h, s = self.h, self.s
        if self.mode == "recurrent_noise":
            for k in live:
                if self.tick[k] > 0:  # a state carried from the tick before
                    h[k] += self.noise * torch.randn(h[k:k + 1].shape, generator=self.generators[k])[0]
                    s[k] += self.noise * torch.randn(s[k:k + 1].shape, generator=self.generators[k])[0]
        imagining = [i and self.observed[k] for k, i in enumerate(imagine)]
        if all(imagining[k] for k in live) and live:
            h, s, _ = model.rssm.imagine_step(h, s, self.previous, sample=False)
        else:
            x, r = model.embed(**stack_frames(frames))
            h, s_post, prior, _ = model.rssm.observe_step(h, s, self.previous, x, sample=False)
            keep = [k for k in range(self.slots) if imagining[k]]  # their s is the prior's mean
            s = s_post.clone() if keep else s_post
            if keep:
                s[keep] = prior.mu[keep]
            self.r = r if self.r is None else torch.where(torch.tensor(imagining).view(-1, 1), self.r, r)
            for k in range(self.slots):
                self.observed[k] = self.observed[k] or (k in live and not imagining[k])
        self.h, self.s = h, s
        return model.heads(model.latent(h, s), self.r, decode=self.decode)

    def _reset_mode(self, frames: list[dict], imagine: list[bool], live: list[int]) -> dict:
        """Reset state: per slot, a fresh zero state observes the buffered frames and the last one
        decides (the paper's 6.2 Hz mode); while imagining, it steps the prior from its last state."""
        model = self.model
        if self.h is None:
            self.h, self.s = model.rssm.initial(self.slots, torch.device("cpu"))
            self.r = torch.zeros(self.slots, model.cfg.encoder.route_channels)
        outs = {}
        for k in live:
            previous = self.previous[k:k + 1]
            if imagine[k] and self.observed[k]:
                h, s, _ = model.rssm.imagine_step(self.h[k:k + 1], self.s[k:k + 1], previous, sample=False)
                self.frames[k].append((frames[k], previous.clone()))
            else:
                self.frames[k].append((frames[k], previous.clone()))
                h, s = model.rssm.initial(1, torch.device("cpu"))
                for frame, before in self.frames[k]:
                    x, self.r[k:k + 1] = model.embed(**frame)
                    h, s, _, _ = model.rssm.observe_step(h, s, before, x, sample=False)
                self.observed[k] = True
            self.h[k:k + 1], self.s[k:k + 1] = h, s
            outs[k] = model.heads(model.latent(h, s), self.r[k:k + 1], decode=self.decode)
        return _gather(outs, self.slots)

    def _score(self, logits: torch.Tensor, labels: np.ndarray, slot: int) -> None:
        pred = logits.argmax(0).numpy()
        for c in range(8):
            self.iou[slot, 0, c] += np.count_nonzero((pred == c) & (labels == c))
            self.iou[slot, 1, c] += np.count_nonzero((pred == c) | (labels == c))

    def video_overlay(self, slot: int = 0) -> tuple[np.ndarray | None, bool]:
        return self.decoded[slot], self.imagining[slot]

    def summary(self, slot: int = 0) -> dict:
        """Inference frequency (Hz, model time only, a batched tick's shared among its routes) and
        BEV IoU (mean over classes present, in percent as the paper's Figure 4) of the route in `slot`."""
        seconds = self.seconds[slot]
        out = {"inference_hz": 1.0 / float(np.mean(seconds)) if seconds else 0.0}
        present = self.iou[slot, 1] > 0
        if present.any():
            out["bev_iou"] = 100.0 * float((self.iou[slot, 0][present] / self.iou[slot, 1][present]).mean())
        return out


def _gather(outs: dict[int, dict], slots: int) -> dict:
    """Per-slot outputs of batch 1 (at least one) -> one output of batch `slots` (zeros where a
    slot was idle)."""

    def merge(parts: list) -> object:
        sample = parts[0]
        if isinstance(sample, torch.Tensor):
            rows = [torch.zeros_like(sample)] * slots
            for k, part in zip(outs, parts):
                rows[k] = part
            return torch.cat(rows)
        if isinstance(sample, dict):
            return {key: merge([p[key] for p in parts]) for key in sample}
        return [merge([p[i] for p in parts]) for i in range(len(sample))]

    return merge(list(outs.values()))
