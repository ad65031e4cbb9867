"""Agents for closed-loop driving. Each is called as agent(obs, env) -> action, once per 5 Hz tick.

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
from pathlib import Path

import numpy as np
import torch
from omegaconf import OmegaConf

from benchmark import kernels
from benchmark.models.registry import build_model
from benchmark.profiles import profile_from
from benchmark.sensors.suite import SensorConfig
from benchmark.sim.expert import AGENTS as PRIVILEGED

MODES = ("reset", "recurrent", "recurrent_noise")
IMAGINATION_WINDOW = 2.0  # seconds


class Privileged:
    """The expert or the lane keeper: they read the world, not the sensors."""

    sensors: SensorConfig | None = None

    def __init__(self, name: str) -> None:
        self.policy = PRIVILEGED[name]()

    def __call__(self, obs: dict, env) -> np.ndarray:
        return self.policy(env.world)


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


class MileAgent:
    def __init__(self, model, sensors: SensorConfig, mode: str = "recurrent", sequence_length: int = 12,
                 noise: float = 0.5, imagination_ratio: float = 0.0, policy_hz: int = 5, seed: int = 0,
                 bev_iou: bool = False) -> None:
        """`bev_iou` also decodes the BEV every tick and scores it against the labels (slower)."""
        if mode not in MODES:
            raise ValueError(f"unknown deployment mode {mode!r}; valid: {', '.join(MODES)}")
        self.model, self.sensors, self.mode = model, sensors, mode
        self.T = sequence_length if model.rssm is not None else 1
        self.noise = noise
        window = int(round(IMAGINATION_WINDOW * policy_hz))
        self.imagine_steps = int(round(imagination_ratio * window))
        self.window = window
        self.generator = torch.Generator().manual_seed(seed)
        self.bev_iou = bev_iou
        self.seconds: list[float] = []
        self.iou = np.zeros((2, 8))  # intersections, unions of the decoded BEV against the labels
        self.reset()

    def reset(self) -> None:
        self.frames: deque = deque(maxlen=self.T)
        self.state = None
        self.previous = torch.zeros(1, 2)
        self.route = None  # r_t of the last observed frame: imagining holds it (it observes nothing)
        self.tick = 0

    @torch.no_grad()
    def __call__(self, obs: dict, env) -> np.ndarray:
        start = time.perf_counter()
        frame = {"image": torch.tensor(obs["image"]).permute(2, 0, 1)[None],
                 "route": torch.tensor(obs["route_map"])[None],
                 "speed": torch.tensor(obs["speed"])[None].float()}
        imagine = self.imagine_steps > 0 and self.tick % self.window >= self.window - self.imagine_steps
        if self.model.rssm is None:
            # A model without memory cannot imagine: while MILE imagines, it acts on its last
            # observed frame (the paper's one-frame baseline of Figure 4).
            if not imagine or self.state is None:
                self.state = self.model.embed(**frame)  # (x_t, r_t)
            out = self.model.heads(*self.state, decode=self.bev_iou)
        elif self.mode == "reset" and not imagine:
            self.frames.append((frame, self.previous))
            out = self._rerun()
        else:
            out = self._step(frame, imagine)
        action = out["action"][0].float().clamp(-1, 1)
        self.previous = action[None]
        self.tick += 1
        self.seconds.append(time.perf_counter() - start)
        if self.bev_iou and "bev" in obs:
            self._score(out, obs["bev"])
        return action.numpy()

    def _rerun(self) -> dict:
        """Reset state: a fresh zero state observes the buffered frames, the last decides."""
        model = self.model
        h, s = model.rssm.initial(1, torch.device("cpu"))
        for frame, previous in self.frames:
            x, self.route = model.embed(**frame)
            h, s, _, _ = model.rssm.observe_step(h, s, previous, x, sample=False)
        self.state = (h, s)
        return model.heads(model.latent(h, s), self.route, decode=self.bev_iou)

    def _step(self, frame: dict, imagine: bool) -> dict:
        model = self.model
        h, s = self.state if self.state is not None else model.rssm.initial(1, torch.device("cpu"))
        if self.mode == "recurrent_noise" and self.state is not None:
            h = h + self.noise * torch.randn(h.shape, generator=self.generator)
            s = s + self.noise * torch.randn(s.shape, generator=self.generator)
        if imagine and self.route is not None:
            h, s, _ = model.rssm.imagine_step(h, s, self.previous, sample=False)
        else:
            x, self.route = model.embed(**frame)
            h, s, _, _ = model.rssm.observe_step(h, s, self.previous, x, sample=False)
        self.state = (h, s)
        if self.mode == "reset":
            self.frames.append((frame, self.previous))
        return model.heads(model.latent(h, s), self.route, decode=self.bev_iou)

    def _score(self, out: dict, labels: np.ndarray) -> None:
        pred = out["bev"]["segmentation"][-1][0].argmax(0).numpy()
        for c in range(8):
            self.iou[0, c] += np.count_nonzero((pred == c) & (labels == c))
            self.iou[1, c] += np.count_nonzero((pred == c) | (labels == c))

    def summary(self) -> dict:
        """Inference frequency (Hz, model time only) and BEV IoU (mean over classes present)."""
        out = {"inference_hz": 1.0 / float(np.mean(self.seconds)) if self.seconds else 0.0}
        present = self.iou[1] > 0
        if present.any():
            out["bev_iou"] = float((self.iou[0][present] / self.iou[1][present]).mean())
        return out
