"""The paper's Figure 2: the BEV decoded from two sampled futures of 8 s, next to the ground truth.

python -m benchmark.imagine --checkpoint RUN_DIR --town Town05 --seed S --out DIR [--route 0] [--warmup 20]

The model observes `warmup` frames while the expert drives; then it imagines 8 s twice from the
same state (prior samples, its own policy's actions), while the expert drives on for the ground
truth. Writes imagine.png: rows ground truth, future 1, future 2; a column per second.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import torch
from PIL import Image, ImageDraw

from benchmark import ENV_ID
from benchmark.cli import add_town, add_weather
from benchmark.evaluate.agents import load_checkpoint
from benchmark.sensors.bev import colourise
from benchmark.sim.env import road_map_of
from benchmark.sim.expert import Expert
from benchmark.sim.town import TownError

HORIZON = 8.0  # seconds


@torch.no_grad()
def imagine(model, h: torch.Tensor, s: torch.Tensor, action: torch.Tensor, route: torch.Tensor, steps: int,
            every: int, generator_seed: int) -> list[np.ndarray]:
    """BEV class maps decoded every `every` steps of an imagined future from (h, s); the policy
    holds the last observed route feature `route`."""
    torch.manual_seed(generator_seed)
    frames = []
    for k in range(1, steps + 1):
        h, s, _ = model.rssm.imagine_step(h, s, action, sample=True)
        out = model.heads(model.latent(h, s), route)
        action = out["action"]
        if k % every == 0:
            frames.append(out["bev"]["segmentation"][-1][0].argmax(0).numpy().astype(np.uint8))
    return frames


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m benchmark.imagine", description=__doc__.splitlines()[0])
    ap.add_argument("--checkpoint", required=True)
    add_town(ap)
    add_weather(ap, "CloudyNoon")
    ap.add_argument("--route", type=int, default=0)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--warmup", type=int, default=20, help="frames observed before imagining")
    ap.add_argument("--out", required=True)
    args = ap.parse_args(argv)
    try:
        road_map_of(args.town)  # a name or a town file, checked whole
    except TownError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    model, profile, _ = load_checkpoint(args.checkpoint)
    if model.rssm is None:
        print("error: a single-frame model has no dynamics to imagine with", file=sys.stderr)
        return 2
    env = gym.make(ENV_ID, town=args.town, weather=args.weather, route=args.route, seed=args.seed,
                   sensors=profile.sensors, world=profile.world)
    obs, _ = env.reset(seed=args.seed)
    world_env, expert = env.unwrapped, Expert()
    h, s = model.rssm.initial(1, torch.device("cpu"))
    previous = torch.zeros(1, 2)
    with torch.no_grad():
        for _ in range(args.warmup):
            frame = (torch.tensor(obs["image"]).permute(2, 0, 1)[None], torch.tensor(obs["route_map"])[None],
                     torch.tensor(obs["speed"])[None])
            x, route = model.embed(*frame)
            h, s, _, _ = model.rssm.observe_step(h, s, previous, x, sample=False)
            action = expert(world_env.world)
            previous = torch.tensor(action)[None]
            obs, *_ = env.step(action)
    hz = profile.world.policy_hz
    steps, every = int(HORIZON * hz), hz
    futures = [imagine(model, h, s, previous, route, steps, every, args.seed * 10 + k) for k in range(2)]
    truth = []
    for k in range(1, steps + 1):
        obs, *_ = env.step(expert(world_env.world))
        if k % every == 0:
            truth.append(obs["bev"])
    rows = [truth] + futures
    size = profile.sensors.bev.size
    scale = max(1, 96 // size)
    tile = size * scale
    sheet = Image.new("RGB", (tile * len(truth) + 90, tile * 3), "white")
    draw = ImageDraw.Draw(sheet)
    for r, (name, row) in enumerate(zip(("ground truth", "future 1", "future 2"), rows)):
        draw.text((4, r * tile + tile // 2), name, fill=(0, 0, 0))
        for c, labels in enumerate(row):
            img = Image.fromarray(colourise(labels)).resize((tile, tile), Image.NEAREST)
            sheet.paste(img, (90 + c * tile, r * tile))
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    sheet.save(out / "imagine.png")
    print(f"wrote {out / 'imagine.png'}: {len(truth)} seconds, ground truth and two imagined futures")
    return 0


if __name__ == "__main__":
    sys.exit(main())
