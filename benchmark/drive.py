"""Drive an agent over a town's routes and print the CARLA metrics.

python -m benchmark.drive --agent {expert,lane_keeper} --town Town05 --weather CloudyNoon
    --routes all|0,3,7 --profile {ci,small,paper} --seed 0 --json OUT.json
python -m benchmark.drive --agent mile --checkpoint RUN_DIR [--mode reset|recurrent|recurrent_noise]
    [--imagination-ratio R] ...   (the profile is the checkpoint's)
python -m benchmark.drive --agent {cilrs,lbc,transfuser,roach,lav} --checkpoint RUN_DIR ...   (a baseline)

Each route's `log` in the JSON holds every counted infraction with the ego's speed and, for a
collision, the other actor's bearing; the printout splits the vehicle collisions by the side hit.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from benchmark.cli import add_profile, add_town, add_weather
from benchmark.evaluate.agent_import import AgentError
from benchmark.evaluate.agents import MODES, CheckpointError
from benchmark.evaluate.closed_loop import REPEAT_SEED_STRIDE, drive_routes
from benchmark.evaluate.factory import agent_factory
from benchmark.evaluate.options import agent_kwargs, check_output, video_config
from benchmark.files import write_json
from benchmark.metrics import collision_sides
from benchmark.models.registry import BASELINES
from benchmark.profiles import get_profile
from benchmark.progress import progress
from benchmark.sim.env import road_map_of
from benchmark.sim.expert import AGENTS as PRIVILEGED
from benchmark.sim.town import TownError, unknown
from benchmark.sim.weather import get_weather

COLUMNS = ("driving_score", "route_completion", "infraction_penalty", "reward", "norm_reward", "km")


def parse_routes(text: str, count: int) -> list[int]:
    if text == "all":
        return list(range(count))
    try:
        routes = [int(x) for x in text.split(",")]
    except ValueError:
        raise TownError(f"unknown routes {text!r}; use 'all' or comma-separated indices 0-{count - 1}") from None
    bad = [r for r in routes if not 0 <= r < count]
    if bad:
        raise TownError(f"unknown route {bad[0]}; valid: all or 0-{count - 1}")
    return routes


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m benchmark.drive", description=__doc__.splitlines()[0])
    learned = ["mile", *BASELINES]
    agents = list(PRIVILEGED) + learned
    ap.add_argument("--agent", default="expert", help=f"one of {', '.join(agents)} (default expert; a learned "
                    "agent needs --checkpoint), or a user's agent: module:Class or path/to/file.py:Class "
                    "(docs/agents.md)")
    ap.add_argument("--agent-kwargs", default="{}", help="a user's agent's keyword arguments, as JSON")
    add_town(ap)
    add_weather(ap, "CloudyNoon")
    ap.add_argument("--routes", default="all", help="'all' or comma-separated route indices of the town, e.g. 0,3,7 "
                    "(default all)")
    add_profile(ap, why="a checkpoint's own profile wins")
    ap.add_argument("--seed", type=int, default=0, help="traffic seed (default 0)")
    ap.add_argument("--repeats", type=int, default=1, help="drive each route this many times, repeat r in the "
                    f"traffic of seed + {REPEAT_SEED_STRIDE} r (default 1)")
    ap.add_argument("--json", default=None, help="write the results here (its folder must exist)")
    ap.add_argument("--checkpoint", default=None, help="run folder of a trained model (--agent mile)")
    ap.add_argument("--mode", default="recurrent", help="MILE's deployment mode: " + ", ".join(MODES)
                    + " (default recurrent)")
    ap.add_argument("--imagination-ratio", type=float, default=0.0,
                    help="the share of each 2 s window that MILE drives without its camera, on its imagined "
                         "latent state (the paper's Figure 4), in [0, 1) (default 0)")
    ap.add_argument("--noise", type=float, default=0.5, help="state noise of recurrent_noise (default 0.5)")
    ap.add_argument("--bev-iou", action="store_true", help="also decode the BEV each tick and report its IoU")
    ap.add_argument("--video", default=None, metavar="DIR",
                    help="write one MP4 per route here: camera, BEV labels, MILE's decoded BEV, infractions "
                         "(needs the video extra: pip install -e '.[video]')")
    ap.add_argument("--video-routes", default="all", help="all, or failed: keep the clips of routes that did not "
                    "complete or had an infraction")
    ap.add_argument("--video-every", type=int, default=3, help="record every n-th tick (default 3: 1.7 frames/s, "
                    "played in real time)")
    ap.add_argument("--batch", type=int, default=None,
                    help="routes driven at once, one forward pass per tick for all (default: the profile's eval.batch)")
    args = ap.parse_args(argv)
    try:
        kwargs = agent_kwargs(args.agent_kwargs)
        if args.mode not in MODES:
            raise TownError(unknown("deployment mode", args.mode, list(MODES)))
        if args.batch is not None and args.batch < 1:
            raise TownError(f"--batch {args.batch}: routes driven at once, at least 1")
        if args.repeats < 1:
            raise TownError(f"--repeats {args.repeats}: drives of each route, at least 1")
        if not 0.0 <= args.imagination_ratio < 1.0:
            raise TownError(f"--imagination-ratio {args.imagination_ratio}: expected a share in [0, 1)")
        if args.json:
            check_output(args.json)
        video = video_config(args.video, args.video_routes, args.video_every) if args.video else None
        get_weather(args.weather)
        get_profile(args.profile)  # checked even where a checkpoint's own profile wins
        routes = parse_routes(args.routes, len(road_map_of(args.town).town.routes))
        make_agent, profile = agent_factory(args.agent, args.checkpoint, args.profile, kwargs, mode=args.mode,
                                            decode=video.every if video else 0, noise=args.noise,
                                            imagination_ratio=args.imagination_ratio, seed=args.seed,
                                            bev_iou=args.bev_iou)
    except (TownError, CheckpointError, AgentError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    print(f"{args.agent} on {args.town} / {args.weather}, profile {profile.name}, seed {args.seed}")
    print(f"{'route':>6} " + " ".join(f"{c:>18}" for c in COLUMNS) + "  termination")

    # A line per finished route while the drives run (routes in a batch finish in any order), the
    # table's rows in route order.
    bar = progress(len(routes) * args.repeats, "drive", "route")

    def finished(r: dict) -> None:
        bar.set_postfix_str(f"route {r['route']}: DS {r['driving_score']:.1f}, {r['termination']}")
        bar.update(1)

    def show(r: dict) -> None:
        name = f"{r['route']}" + (f"/{r['repeat']}" if args.repeats > 1 else "")
        bar.write(f"{name:>6} " + " ".join(f"{r[c]:>18.3f}" for c in COLUMNS) + f"  {r['termination']}")

    try:
        out = drive_routes(make_agent, args.town, args.weather, routes, args.seed, profile, show, args.batch, video,
                           args.repeats, finished)
    except AgentError as err:  # a user's agent broke the protocol while driving
        print(f"error: {err}", file=sys.stderr)
        return 2
    finally:
        bar.close()
    agg = out["aggregate"]
    print(f"{'mean':>6} " + " ".join(f"{agg[c]:>18.3f}" for c in COLUMNS))
    if "inference_hz" in agg:
        print(f"model inference: {agg['inference_hz']:.1f} Hz" + (f", BEV IoU {agg['bev_iou']:.1f} %" if "bev_iou" in agg else ""))
    print("infractions:", {k: v for k, v in agg["infractions"].items() if v},
          f"| routes with NPC-NPC collisions: {100 * agg['npc_collision_routes']:.0f} %")
    print("infractions per km (" + agg["per_km_convention"] + "):",
          {k: round(v, 3) for k, v in agg["infractions_per_km"].items() if v})
    sides = collision_sides(out["routes"])
    if any(sides["count"].values()):
        print("vehicle collisions by the other car's side (ego's median speed, m/s):",
              ", ".join(f"{s} {n} ({sides['median_speed'][s]:.1f})" for s, n in sides["count"].items() if n))
    out["settings"] = {"agent": args.agent, "town": args.town, "weather": args.weather, "routes": routes,
                       "profile": profile.name, "seed": args.seed, "checkpoint": args.checkpoint, "mode": args.mode,
                       "imagination_ratio": args.imagination_ratio, "repeats": args.repeats}
    if video is not None:
        clips = [r["video"] for r in out["routes"] if r.get("video")]
        print(f"videos: {len(clips)} clip(s) in {args.video}" + (f" ({args.video_routes} routes)" if clips else ""))
    if args.json:
        write_json(Path(args.json), out)  # whole or not at all
    return 0


if __name__ == "__main__":
    sys.exit(main())
