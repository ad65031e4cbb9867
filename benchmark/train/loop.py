"""The training loop, in one place: data, model, AdamW + OneCycleLR, bf16 autocast where the
hardware has it, gradient clipping, a JSONL metrics log, atomic checkpoints, resume after a kill,
and open-loop metrics.

Runs are deterministic on CPU for a seed: batches are drawn from a generator seeded by (seed,
epoch), so a resumed run sees exactly the batches an uninterrupted run would, and the RNG
states travel in the checkpoint. A finished run resumed with more phases (more on-policy rounds)
goes on as the run planned with them would have.

A model is a `Trainable` (benchmark/models/trainable.py: its losses, fields, window, phases, on-policy
rounds and validation). `train` runs the phases that the model declares (`Phase`), in order, each
by its kind: an offline phase (a teacher's, its student's) takes its steps on the expert data
(`Run.phase_to_end`), with its own OneCycle schedule; a reinforcement phase takes none, the model
training itself in the simulator (`Trainable.reinforce`: Roach's coach's PPO) from where the
phase before left it; an on-policy round first collects its data, with the checkpoint written at
its start, by the agent that `make_driver` builds from the run folder (the caller supplies it, as
this loop never drives), then takes its steps on the expert data and every round's so far. A
resumed run skips the phases done.
"""

from __future__ import annotations

import json
import math
import os
import random
import time
from dataclasses import replace
from pathlib import Path
from typing import Callable

import numpy as np
import torch
from omegaconf import DictConfig, OmegaConf

from benchmark import kernels
from benchmark.checkpoint import TrainingError, save_atomic
from benchmark.data.collection import DataConfig, DriverFactory, collect
from benchmark.data.dataset import SequenceDataset
from benchmark.models.losses import kl_balancing
from benchmark.models.on_policy import OnPolicyConfig
from benchmark.models.registry import build_model, model_config
from benchmark.models.trainable import OFFLINE, ON_POLICY, REINFORCEMENT, Phase, Reinforced, Trainable
from benchmark.profiles import profile_from
from benchmark.progress import progress
from benchmark.sensors.bev import CLASSES
from benchmark.settings import TrainConfig
from benchmark.typed import ConfigError, build, typed

VALIDATION_FRACTION = 0.1
CHECKPOINT = "checkpoint.pt"
ROUND_SEED = 7919  # on-policy round r drives the episodes of data seed + r x this: routes the expert data has not
LOG_EVERY_SECONDS = 30.0  # off a terminal, a progress line at most this often (a training would fill its log)


def check_config(cfg: DictConfig) -> None:
    """Build every typed part of a composed config (seed, train, model, profile), so that a bad key
    or value fails naming it (ConfigError, TownError) before any work: train() would meet a bad
    model value only after collecting the data, and a bad seed as a bare ValueError."""
    typed(int, cfg.seed, "seed")
    tcfg = build(TrainConfig, cfg.train, "train")
    check_depth_data(cfg)
    single = getattr(model_config(cfg.model)[1], "single_frames", 0)
    if single and cfg.model.get("recurrent", True) and sequence_length(cfg) == 1:
        raise ConfigError(f"model.single_frames={single:g}: with train.sequence_length=1 every step is on single "
                          "frames already; leave it 0")
    if profile_from(cfg).kernels == "portable" and tcfg.threads != 1:
        raise ConfigError(f"train.threads: portable kernels compute on one thread (a reduction split over more "
                          f"sums in another order), got {tcfg.threads}")


def check_depth_data(cfg: DictConfig) -> None:
    """The model config is valid, and a depth loss (`model.losses.depth`, MILE's) has the data
    set's depth field to learn from: without it the data set would fail only once it loads."""
    _, model = model_config(cfg.model)
    weight = getattr(getattr(model, "losses", None), "depth", 0.0)
    if weight > 0 and not profile_from(cfg).data.depth:
        raise ConfigError(f"model.losses.depth={weight:g} needs the data set's depth field: add +data.depth=true")


def seed_everything(seed: int) -> None:
    random.seed(seed)
    np.random.seed(seed)
    torch.manual_seed(seed)


def optimizer_for(model: torch.nn.Module, cfg: TrainConfig) -> torch.optim.Optimizer:
    """AdamW with weight decay on weights only: biases, norm parameters (1-D) and the depth prior
    (a bias table) are exempt."""
    decay, exempt = [], []
    for name, p in model.named_parameters():
        if p.requires_grad:
            (exempt if p.dim() <= 1 else decay).append(p)
    return torch.optim.AdamW([{"params": decay, "weight_decay": cfg.weight_decay},
                              {"params": exempt, "weight_decay": 0.0}], lr=cfg.lr, fused=True)


def batch_indices(pool: list[int], batch: int, step: int, seed: int) -> list[int]:
    """The items of batch `step`: epochs are seeded permutations of `pool` (dataset indices, some
    repeated), so any step can be recomputed."""
    out, position, n = [], step * batch, len(pool)
    while len(out) < batch:
        epoch, offset = divmod(position, n)
        order = torch.randperm(n, generator=torch.Generator().manual_seed(seed * 100_003 + epoch))
        take = order[offset:offset + batch - len(out)].tolist()
        out += [pool[i] for i in take]
        position += len(take)
    return out


def sequence_length(cfg: DictConfig) -> int:
    """Frames per window the model acts on: train.sequence_length, 1 for the single-frame model."""
    return int(cfg.train.sequence_length) if cfg.model.get("recurrent", True) else 1


def training_device() -> torch.device:
    """A GPU where torch sees one (the paper profile), else the CPU."""
    return torch.device("cuda" if torch.cuda.is_available() else "cpu")


def collate(items: list[dict[str, torch.Tensor]], device: torch.device) -> dict[str, torch.Tensor]:
    """One batch on `device`; to a GPU through pinned memory, so that the copy runs beside the
    previous step's kernels."""
    batch = {k: torch.stack([it[k] for it in items]) for k in items[0]}
    if device.type != "cuda":
        return batch
    return {k: v.pin_memory().to(device, non_blocking=True) for k, v in batch.items()}


def resolve_precision(precision: str, device: torch.device) -> str:
    """`auto`: on a GPU, bf16 where it is supported, else fp16; on a CPU, bf16 only where it has AMX
    tiles, else fp32. AVX-512 BF16 alone does not pay: a small MILE step on an AMD EPYC with
    AVX-512 BF16 and no AMX ran about 2x slower in bf16 than in fp32, and on an AVX2-only CPU, where
    oneDNN emulates bf16, 8x slower (python -m benchmark.bench train --profile small times both)."""
    if precision != "auto":
        return precision
    if device.type == "cuda":
        return "bf16" if torch.cuda.is_bf16_supported() else "fp16"
    amx = getattr(torch.cpu, "_is_amx_tile_supported", lambda: False)  # private; an older torch lacks it
    return "bf16" if amx() else "fp32"


def autocast(device: torch.device, precision: str):
    precision = resolve_precision(precision, device)
    if precision == "fp32":
        return torch.autocast(device.type, enabled=False)
    dtype = torch.float16 if precision == "fp16" else torch.bfloat16
    return torch.autocast(device.type, dtype=dtype)


def split_shards(root: Path) -> tuple[list[str], list[str]]:
    """(training, validation) shards: the last tenth (at least one) is held out."""
    shards = json.loads((root / "manifest.json").read_text())["shards"]
    n_val = max(1, int(round(VALIDATION_FRACTION * len(shards)))) if len(shards) > 1 else 0
    return shards[: len(shards) - n_val], shards[len(shards) - n_val:]


def trim_log(path: Path, step: int) -> None:
    """Drop the log lines past the checkpoint being resumed from: this run logs those steps again."""
    if not path.exists():
        return
    kept = []
    for line in path.read_text().splitlines():
        try:
            if json.loads(line)["step"] <= step:
                kept.append(line + "\n")
        except ValueError:  # a line cut short by a kill
            pass
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text("".join(kept))
    os.replace(tmp, path)


def stepping(phases: list[Phase]) -> list[Phase]:
    """The phases that take the loop's steps, each on its own OneCycle schedule: all but the
    reinforcement ones."""
    return [phase for phase in phases if phase.kind != REINFORCEMENT]


def check_phases(phases: list[Phase], tcfg: TrainConfig, single_frame_steps: int = 0) -> None:
    """OneCycleLR divides by its warm-up's length, pct_start x steps - 1 steps: a phase whose
    warm-up is exactly one step cannot be scheduled. The single frames first are the expert data's:
    they must lie within a first, offline, phase."""
    scheduled = stepping(phases)
    first = scheduled[0]
    if single_frame_steps and (first.kind != OFFLINE or single_frame_steps >= first.end):
        raise ConfigError(f"{single_frame_steps} steps on single frames do not fit in the first phase, {first.name} "
                          f"({first.steps} steps, {first.kind}): lower model.single_frames")
    for k, phase in enumerate(scheduled):
        if float(tcfg.pct_start * phase.steps) - 1 == 0:
            raise ConfigError(f"train.steps={tcfg.steps}: training phase {k + 1} of {len(scheduled)} would have "
                              f"{phase.steps} steps, whose warm-up (train.pct_start={tcfg.pct_start}) is exactly "
                              f"one step, which OneCycleLR cannot schedule; change train.steps or train.pct_start")


def one_cycle(optimizer: torch.optim.Optimizer, tcfg: TrainConfig, steps: int) -> torch.optim.lr_scheduler.OneCycleLR:
    """A OneCycle schedule over one phase's `steps`: a teacher trained during the first phase of one
    long cycle would see only its warm-up and never anneal."""
    return torch.optim.lr_scheduler.OneCycleLR(optimizer, max_lr=tcfg.lr, total_steps=max(steps, 1),
                                               pct_start=tcfg.pct_start)


def on_policy_data(data: DataConfig, on_policy: OnPolicyConfig, r: int) -> DataConfig:
    """The episodes of on-policy round r: fresh routes in the train towns, no injected noise (the
    student's own mistakes are the perturbation)."""
    return replace(data, episodes=on_policy.episodes, seed=data.seed + ROUND_SEED * r, noise=0.0, throttle_noise=0.0)


class Run:
    """One training run's state between steps: model, optimiser, schedule, step, the phase it is
    in, last losses, and where it logs and checkpoints."""

    def __init__(self, model: Trainable, tcfg: TrainConfig, phases: list[Phase], out: Path, device: torch.device,
                 precision: str, seed: int, quiet: bool) -> None:
        self.model, self.tcfg, self.out, self.device = model, tcfg, out, device
        self.scheduled = stepping(phases)
        self.ends = {phase.end for phase in self.scheduled}  # logged and checkpointed whatever the intervals
        self.precision, self.seed = precision, seed
        self.optimizer = optimizer_for(model, tcfg)
        self.scaler = torch.amp.GradScaler(device.type, enabled=precision == "fp16" and device.type == "cuda")
        self.path = out / CHECKPOINT
        ckpt = torch.load(self.path, map_location=device, weights_only=False) if self.path.exists() else None
        self.step = ckpt["step"] if ckpt else 0
        self.phase = self.phase_at(self.step)
        self.scheduler = one_cycle(self.optimizer, tcfg, self.phase.steps)  # sets the lr: before the optimiser's state
        self.last: dict[str, float] = {}
        if ckpt:
            model.load_state_dict(ckpt["model"])
            self.optimizer.load_state_dict(ckpt["optimizer"])
            self.scheduler.load_state_dict(ckpt["scheduler"])
            if self.scheduler.last_epoch >= self.scheduler.total_steps and self.step < self.scheduled[-1].end:
                # A finished run given more phases (say, one more on-policy round): its checkpoint holds
                # the ended cycle, where a run planned with them switches to the next phase's here.
                self.scheduler = one_cycle(self.optimizer, tcfg, self.phase.steps)
            torch.set_rng_state(ckpt["rng"])
            self.last = ckpt["loss"]  # a run resumed at its last step still reports its final loss
        # seconds the run had trained at its checkpoint (a killed run's too): the log and result count the whole run
        self.saved = ckpt.get("seconds", 0.0) if ckpt else 0.0
        self.quiet = quiet
        # the model's first steps on single frames: their count, and their data, pool and frames a step (train())
        self.single_steps = model.single_frame_steps(tcfg.steps)
        self.single: tuple[SequenceDataset, list[int], int] | None = None

    def phase_at(self, step: int) -> Phase:
        """The phase whose steps `step` starts (the last once training is done)."""
        return next((phase for phase in self.scheduled if step < phase.end), self.scheduled[-1])

    def done(self, phase: Phase) -> bool:
        """Whether the run (a process of it before a resume included) is past `phase`. A
        reinforcement phase takes no steps: at its step it is not, and goes on from its own state."""
        return self.step > phase.end if phase.kind == REINFORCEMENT else self.step >= phase.end

    def open(self) -> None:
        """The log and progress bar, once the data is known to load: a damaged shard logs nothing."""
        trim_log(self.out / "metrics.jsonl", self.step)
        self.log = open(self.out / "metrics.jsonl", "a")
        self.bar = progress(self.scheduled[-1].end, f"train ({self.precision})", "it", disable=self.quiet,
                            initial=self.step, every=LOG_EVERY_SECONDS)
        self.start = time.perf_counter() - self.saved  # before any checkpoint of this process
        self.began = self.step  # logged with each line: which process of a resumed run wrote it

    def seconds(self) -> float:
        """Seconds of this run since its log opened, its earlier processes' included."""
        return round(time.perf_counter() - self.start, 2)

    def save_checkpoint(self) -> None:
        self.saved = self.seconds()
        save_atomic({"model": self.model.state_dict(), "optimizer": self.optimizer.state_dict(),
                     "scheduler": self.scheduler.state_dict(), "rng": torch.get_rng_state(), "step": self.step,
                     "loss": self.last, "seconds": self.saved}, self.path)

    def items(self, data: SequenceDataset, pool: list[int]) -> list[dict[str, torch.Tensor]]:
        """The current step's windows of `data`, or during the model's single-frame steps its single frames."""
        if self.step < self.single_steps:
            frames, frame_pool, batch = self.single
            return [frames[i] for i in batch_indices(frame_pool, batch, self.step, self.seed)]
        return [data[i] for i in batch_indices(pool, self.tcfg.batch_size, self.step, self.seed)]

    def phase_to_end(self, phase: Phase, data: SequenceDataset, pool: list[int]) -> None:
        """The steps of `phase` on `data`. Its last step switches to the next phase's schedule
        before it logs and checkpoints, so a run resumed there starts that phase."""
        model, tcfg = self.model, self.tcfg
        self.phase, following = phase, self.scheduled[self.scheduled.index(phase) + 1:]
        while self.step < phase.end:
            batch = collate(self.items(data, pool), self.device)
            model.set_progress(self.step / tcfg.steps)
            with autocast(self.device, self.precision):
                losses = model.losses(batch)
            total = losses["total"]
            if not torch.isfinite(total):
                raise TrainingError(f"non-finite loss at step {self.step}: " + ", ".join(
                    f"{k}={float(v.detach()):.4g}" for k, v in losses.items())
                    + f"; the last good checkpoint is {self.path}")
            self.optimizer.zero_grad(set_to_none=True)
            self.scaler.scale(total).backward()
            self.scaler.unscale_(self.optimizer)
            torch.nn.utils.clip_grad_norm_(model.parameters(), tcfg.grad_clip)
            self.scaler.step(self.optimizer)
            self.scaler.update()
            self.scheduler.step()
            self.step += 1
            if self.step == phase.end and following:  # the next phase's own schedule
                self.scheduler = one_cycle(self.optimizer, tcfg, following[0].steps)
            self.last = {k: float(v.detach()) for k, v in losses.items()}
            self.bar.set_postfix(loss=f"{self.last['total']:.3f}")
            self.bar.update(1)
            if self.step % tcfg.log_every == 0 or self.step in self.ends:
                self.log.write(json.dumps({"step": self.step, "lr": self.scheduler.get_last_lr()[0], **self.last,
                                           "seconds": self.seconds(), "began_at": self.began}) + "\n")
                self.log.flush()
            if self.step % tcfg.checkpoint_every == 0 or self.step in self.ends:
                self.save_checkpoint()

    def close(self) -> None:
        self.bar.close()
        self.log.close()


def train(cfg: DictConfig, out: Path, data_root: Path, quiet: bool = False,
          make_driver: Callable[[Path], DriverFactory] | None = None) -> dict:
    """Train cfg.model on the profile's data into `out`, phase by phase (`Trainable.phases`): the
    offline phases on the expert data (a teacher's, then its student's), a reinforcement phase in
    the simulator where the model has one (Roach's coach's PPO, between them), then each on-policy
    round on the data it collects; resumes from out/checkpoint.pt. A model with on-policy rounds
    needs `make_driver` (benchmark.evaluate.student.student_driver)."""
    check_config(cfg)
    tcfg = build(TrainConfig, cfg.train, "train")
    profile = profile_from(cfg)
    kernels.use(profile.kernels)  # before the first tensor operation
    torch.set_num_threads(tcfg.threads)
    device = training_device()
    T = sequence_length(cfg)
    seed_everything(int(cfg.seed))
    model = kernels.training_layout(profile.kernels, build_model(cfg.model, profile.sensors).to(device))
    phases = model.phases(tcfg.steps)
    check_phases(phases, tcfg, model.single_frame_steps(tcfg.steps))  # before anything is written
    on_policy = model.on_policy
    rounds = [phase for phase in phases if phase.kind == ON_POLICY]
    if rounds and make_driver is None:
        raise TrainingError(f"{cfg.model.name} has {len(rounds)} on-policy rounds: training needs a driver "
                            "(run it through python -m benchmark.train or the runner)")
    out.mkdir(parents=True, exist_ok=True)
    (out / "config.yaml").write_text(OmegaConf.to_yaml(cfg))
    root = collect(profile.data, data_root, quiet=quiet)
    train_shards, val_shards = split_shards(root)
    window, fields = model.window(T), model.fields

    def training_data(phase: Phase) -> tuple[SequenceDataset, list[int], list[int]]:
        """The expert data, and the on-policy data of every round up to `phase`'s (collected now if
        missing: the checkpoint on disk is the one the round starts from): the data set, its
        sampling pool, and each round's frames."""
        shards = list(train_shards)  # names in `root`; the rounds' shards by their absolute paths
        on_policy_frames = []
        for r in range(1, phase.round + 1):
            round_root = collect(on_policy_data(profile.data, on_policy, r), out / f"on-policy-{r}", quiet=quiet,
                                 make_driver=make_driver(out), slots=on_policy.batch)
            manifest = json.loads((round_root / "manifest.json").read_text())
            shards += [str((round_root / name).resolve()) for name in manifest["shards"]]
            on_policy_frames.append(manifest["frames"])
        torch.set_num_threads(tcfg.threads)  # a driver collecting in this process drives on one
        held = shards[len(train_shards):] if on_policy.standstill_hold else []
        data = SequenceDataset(root, window, stride=max(1, T // 2), fields=fields, shards=shards, held=held,
                               view=model.view)
        return data, list(range(len(data))), on_policy_frames

    if any(p.kind == REINFORCEMENT for p in phases) and not isinstance(model, Reinforced):
        raise TypeError(f"{type(model).__name__} declares a reinforcement phase but is no Reinforced model "
                        "(benchmark.models.trainable.Reinforced: reinforce, reinforcement_summary)")
    precision = resolve_precision(tcfg.precision, device)
    run = Run(model, tcfg, phases, out, device, precision, int(cfg.seed), quiet)
    start = run.phase  # where the run starts or resumes: its data loads before the log opens
    data, pool, on_policy_frames = training_data(start)
    if run.step < run.single_steps:  # within the first, offline, phase (check_phases)
        frames = SequenceDataset(root, model.window(1), stride=1, fields=fields, shards=train_shards, view=model.view)
        run.single = (frames, list(range(len(frames))), tcfg.batch_size * T)
    run.open()
    model.train()
    for phase in phases:
        if run.done(phase):
            continue
        if phase.kind == REINFORCEMENT:  # in the simulator, from where the phase before left the model
            model.reinforce(phase, profile.data, out, quiet)
            run.save_checkpoint()
            continue
        if phase.kind == ON_POLICY and phase != start:  # the student drives the round's episodes first
            data, pool, on_policy_frames = training_data(phase)
        run.phase_to_end(phase, data, pool)
    run.close()
    result = {"final_loss": run.last.get("total", math.nan), "steps": run.step, "precision": precision,
              "train_seconds": run.saved,  # to the last step's checkpoint: a finished run resumed reports it again
              **({"on_policy_frames": on_policy_frames} if on_policy_frames else {}),
              **{phase.name: model.reinforcement_summary(phase, out)
                 for phase in phases if phase.kind == REINFORCEMENT},
              **open_loop(model, root, val_shards, window, fields, device, precision)}
    (out / "result.json").write_text(json.dumps(result, indent=1))
    return result


@torch.no_grad()
def own_scores(model: Trainable, data: SequenceDataset, device: torch.device, precision: str) -> dict | None:
    """The means of a model's own `validation(batch)` scores over held-out windows; None for a
    model scored by its actions."""
    scores: dict[str, list[float]] = {}
    for start in range(0, len(data), 8):
        batch = collate([data[i] for i in range(start, min(start + 8, len(data)))], device)
        with autocast(device, precision):
            own = model.validation(batch)
        if own is None:
            return None
        for k, v in own.items():
            scores.setdefault(k, []).append(v)
    return {f"val_{k}": float(np.mean(v)) for k, v in scores.items()}


@torch.no_grad()
def open_loop(model: Trainable, root: Path, shards: list[str], window: int, fields: tuple[str, ...], device: torch.device,
              precision: str) -> dict:
    """Validation action L1, steering correlation, BEV IoU (mean over the classes present, and
    per class) and KL on held-out episodes."""
    if not shards:
        return {}
    data = SequenceDataset(root, window, stride=window, fields=fields, shards=shards, view=model.view)
    model.eval()
    result = own_scores(model, data, device, precision)
    if result is not None:
        model.train()
        return result
    action_err, kl, inter, union, steer = [], [], torch.zeros(len(CLASSES)), torch.zeros(len(CLASSES)), []
    for start in range(0, len(data), 8):
        batch = collate([data[i] for i in range(start, min(start + 8, len(data)))], device)
        with autocast(device, precision):
            out = model(batch)
        frames = out["action"].shape[0] // batch["action"].shape[0]  # a longer window's first frames act
        target = batch["action"][:, :frames].flatten(0, 1).float()
        action_err.append((out["action"].float() - target).abs().mean().item())
        steer.append(torch.stack([out["action"].float()[:, 1], target[:, 1]]))
        if "prior" in out:
            kl.append(kl_balancing(out["posterior"], out["prior"], 0.5).item())
        if "bev" in out:
            count_bev(out["bev"]["segmentation"][-1], batch["bev"][:, :frames].flatten(0, 1), inter, union)
    model.train()
    # Whether the policy steers at all: a constant steering output scores 0 here however low its L1.
    pred, target = torch.cat(steer, dim=1).numpy()
    both_vary = pred.std() > 0 and target.std() > 0
    result = {"val_action_l1": float(np.mean(action_err)),
              "val_steer_corr": float(np.corrcoef(pred, target)[0, 1]) if both_vary else 0.0}
    if kl:
        result["val_kl"] = float(np.mean(kl))
    result.update(bev_iou(inter, union))
    return result


def count_bev(logits: torch.Tensor, labels: torch.Tensor, inter: torch.Tensor, union: torch.Tensor) -> None:
    """Add one batch's per-class intersections and unions (inter, union: (classes,)) of the
    predicted classes (argmax of logits (N, classes, S, S)) with the labels (N, S, S)."""
    pred, target = logits.argmax(1).cpu(), labels.long().cpu()
    for c in range(len(CLASSES)):
        inter[c] += ((pred == c) & (target == c)).sum()
        union[c] += ((pred == c) | (target == c)).sum()


def bev_iou(inter: torch.Tensor, union: torch.Tensor) -> dict:
    """val_bev_iou (the mean over the classes present in predictions or labels) and
    val_bev_iou_by_class, from the counts of `count_bev`; empty where no class is present."""
    present = union > 0
    if not present.any():
        return {}
    iou = inter[present] / union[present]
    # per class: whether the world model keeps what the policy must act on (a light's colour)
    names = [name for name, kept in zip(CLASSES, present) if kept]
    return {"val_bev_iou": float(iou.mean()), "val_bev_iou_by_class": dict(zip(names, iou.tolist()))}
