"""python -m benchmark.diagnostics.policy_probe --checkpoint RUN [--every 2] [--steps 3000] [--brake-weight 5]:
can a policy on MILE's latent state brake where the expert brakes?

A MILE whose BEV draws red lights and cars can still stop for neither: either its latent state
lacks what braking needs, or its policy does not read it. This reads the run's policy input
([h, s] and the route feature, at the end of each window of T frames) on the expert's own frames
(every `--every`-th training frame, and every held-out one), then fits fresh policies of the run's
own shape on the frozen training inputs: the action loss as the run had it, and with the frames
that brake while moving weighted `--brake-weight` x. For each, and for the run's own policy, it
prints the held-out acceleration on the frames that brake while moving, on those that cruise and
on those that stand: its L1 to the expert's label, the mean against the label's, and the share
below 0 (where the expert brakes, it brakes; where it cruises, it brakes for nothing). A refit
that brakes where the run's policy does not says the state holds it and the training does not
ask for it; one that does not says the state lacks it.
"""

from __future__ import annotations

import argparse
import os
import sys
from dataclasses import replace
from pathlib import Path

os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")  # before torch starts its thread pool

import numpy as np  # noqa: E402
import torch  # noqa: E402

from benchmark.data.dataset import load_shard  # noqa: E402
from benchmark.diagnostics.light_probe import load_mile_run, mile_readout  # noqa: E402
from benchmark.evaluate.agents import CheckpointError  # noqa: E402
from benchmark.models.losses import LossConfig, action_loss, weighted_frames  # noqa: E402
from benchmark.models.policy import Policy  # noqa: E402
from benchmark.train.loop import sequence_length, split_shards  # noqa: E402


def frames_of(root: Path, shards: list[str], every: int) -> list[tuple[str, int]]:
    """(shard, frame) of every `every`-th frame of the shards."""
    return [(name, i) for name in shards for i in range(0, len(load_shard(root / name, ("speed",))["speed"]), every)]


def fit_policy(x: np.ndarray, target: np.ndarray, speed: np.ndarray, losses: LossConfig, width: int | None,
               steps: int, seed: int) -> Policy:
    """A fresh policy on inputs x (N, P) against the labels (N, 2), the action loss of `losses`,
    Adam at 1e-3 in batches of 256."""
    torch.manual_seed(seed)
    policy = Policy(x.shape[1], width=width)
    optimizer = torch.optim.Adam(policy.parameters(), 1e-3)
    xs, ys, vs = (torch.from_numpy(a).float() for a in (x, target, speed))
    rng = np.random.default_rng(seed)
    for _ in range(steps):
        i = torch.from_numpy(rng.integers(0, len(xs), 256))
        loss = action_loss(policy(xs[i]), ys[i], vs[i], losses)
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()
    return policy.eval()


def groups(label: np.ndarray, speed: np.ndarray, start_speed: float) -> dict[str, np.ndarray]:
    """Masks of the frames that brake while moving (those the brake weight weights), that cruise
    (move, label not braking), that stand."""
    standing = speed < start_speed
    _, brakes = weighted_frames(label, speed, start_speed)
    return {"brake": brakes, "cruise": ~standing & ~brakes, "stand": standing}


def row(name: str, acceleration: np.ndarray, label: np.ndarray, masks: dict[str, np.ndarray]) -> str:
    cells = []
    for m in masks.values():
        a, y = acceleration[m], label[m]
        cells.append(f"{np.abs(a - y).mean():.3f} {a.mean():+.3f}/{y.mean():+.3f} {(a < 0).mean():4.2f}" if m.any() else "-")
    return f"{name:28s} " + "   ".join(f"{c:>22s}" for c in cells)


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(prog="python -m benchmark.diagnostics.policy_probe", description=__doc__.split("\n")[0])
    parser.add_argument("--checkpoint", required=True, help="a MILE run folder of benchmark.train")
    parser.add_argument("--every", type=int, default=2, help="read every N-th training frame")
    parser.add_argument("--steps", type=int, default=3000, help="each refit policy's steps")
    parser.add_argument("--brake-weight", type=float, default=5.0)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    if args.every < 1 or args.steps < 1 or not args.brake_weight > 0:
        print(f"error: --every and --steps take 1 or more, --brake-weight more than 0; got {args.every}, "
              f"{args.steps}, {args.brake_weight}", file=sys.stderr)
        return 2
    torch.set_num_threads(1)
    try:
        model, _, cfg, root = load_mile_run(args.checkpoint)
    except CheckpointError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    train_shards, val_shards = split_shards(root)
    T = sequence_length(cfg)
    fit = mile_readout(model, root, frames_of(root, train_shards, args.every), T)
    test = mile_readout(model, root, frames_of(root, val_shards, 1), T)
    losses = model.cfg.losses
    masks = groups(test["label"][:, 0], test["speed"], losses.start_speed)
    n = {k: int(m.sum()) for k, m in masks.items()}
    print(f"{len(fit['kept'])} training and {len(test['kept'])} held-out windows of {T} frames; held out: "
          f"{n['brake']} brake while moving, {n['cruise']} cruise, {n['stand']} stand")
    print(f"{'acceleration, held out':28s} " + "   ".join(f"{g + ': L1 mean/label <0':>22s}" for g in masks))
    print(row("the run's own policy", test["acceleration"], test["label"][:, 0], masks))
    refits: dict[float, np.ndarray] = {}  # brake weight -> held-out acceleration (a run weighted as asked fits once)
    for name, weight in (("refit, the run's loss", losses.brake_weight), (f"refit, brakes x{args.brake_weight:g}", args.brake_weight)):
        if weight not in refits:
            policy = fit_policy(fit["policy_in"], fit["label"], fit["speed"], replace(losses, brake_weight=weight),
                                model.cfg.policy_width, args.steps, args.seed)
            with torch.no_grad():
                refits[weight] = policy(torch.from_numpy(test["policy_in"]))[:, 0].numpy()
        print(row(name, refits[weight], test["label"][:, 0], masks))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
