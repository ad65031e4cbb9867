"""Drive an agent through the skills suite and print one row per skill.

python -m benchmark.skills --agent {expert,lane_keeper,module:Class,path/file.py:Class}
    [--checkpoint RUN_DIR [--mode reset|recurrent|recurrent_noise]] [--skills stop_red,go_green|my_skill.yaml] [--instances N]
    [--profile ci|small|paper] [--batch N] [--json OUT.json] [--video DIR]

Each row: passes / n, the pass rate with its Wilson 95 % interval, the median time to act (over the
instances that passed) and the infractions seen. docs/skills.md has the skills and their rules.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from benchmark.cli import add_profile
from benchmark.evaluate.agent_import import AgentError
from benchmark.evaluate.agents import CheckpointError
from benchmark.evaluate.modes import MODES
from benchmark.evaluate.options import agent_kwargs, check_output, video_config
from benchmark.files import write_json
from benchmark.sim.town import TownError, unknown
from benchmark.skills.scenario import ScenarioError, available_skills
from benchmark.skills.trials import run_skills


def row(skill: dict) -> str:
    act = "-" if skill["act_median"] is None else f"{skill['act_median']:.1f} s"
    seen = ", ".join(f"{k} {v}" for k, v in skill["infractions"].items()) or "none"
    other = {k: v for k, v in skill["failures"].items() if k not in skill["infractions"]}
    if other:  # failed the rule without an infraction: no stop, too late, not through...
        seen += "; failed: " + ", ".join(f"{k} {v}" for k, v in other.items())
    return (f"{skill['name']:>13} {skill['passes']:>3}/{skill['n']:<3} {100 * skill['rate']:5.1f} % "
            f"[{100 * skill['low']:5.1f}, {100 * skill['high']:5.1f}] {act:>7}  {seen}")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m benchmark.skills", description=__doc__.splitlines()[0])
    ap.add_argument("--agent", default="expert", help="as benchmark.drive --agent: expert, lane_keeper, mile or a "
                    "baseline with --checkpoint, or a user's agent module:Class or path/to/file.py:Class")
    ap.add_argument("--agent-kwargs", default="{}", help="a user's agent's keyword arguments, as JSON")
    ap.add_argument("--checkpoint", default=None, help="run folder of a trained model (its profile wins)")
    ap.add_argument("--mode", default="recurrent", help="MILE's deployment mode: " + ", ".join(MODES)
                    + " (default recurrent)")
    ap.add_argument("--skills", default=None, help=f"comma-separated skills (default all: {', '.join(available_skills())}), "
                    "or paths to skill .yaml files")
    ap.add_argument("--instances", type=int, default=None, help="the first N instances of each skill (default all)")
    add_profile(ap, why="a checkpoint's own profile wins")
    ap.add_argument("--batch", type=int, default=None, help="instances driven at once (default: the profile's eval.batch)")
    ap.add_argument("--json", default=None, help="write the results here (its folder must exist)")
    ap.add_argument("--video", default=None, metavar="DIR", help="film the failed instances, one MP4 each "
                    "(needs the video extra: pip install -e '.[video]')")
    args = ap.parse_args(argv)
    try:
        if args.batch is not None and args.batch < 1:
            raise TownError(f"--batch {args.batch}: instances driven at once, at least 1")
        if args.mode not in MODES:
            raise TownError(unknown("deployment mode", args.mode, list(MODES)))
        if args.json:
            check_output(args.json)
        video = video_config(args.video, "failed", 3) if args.video else None
        skills = args.skills.split(",") if args.skills else None
        out = run_skills(args.agent, args.checkpoint, args.profile, skills, args.instances,
                         agent_kwargs(args.agent_kwargs), args.batch, video, mode=args.mode)
    except (ScenarioError, TownError, CheckpointError, AgentError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    print(f"{args.agent}, profile {out['profile']}" + (f", {args.mode}" if args.checkpoint else "") + ": skills suite")
    print(f"{'skill':>13} {'passes':>7} {'rate':>7} {'95 % interval':>15} {'act':>7}  infractions seen")
    for skill in out["skills"]:
        print(row(skill))
    print(f"{len(out['instances'])} instances, {out['agent_steps']} agent steps in {out['wall_seconds']:.1f} s "
          f"(batch {out['batch']})")
    if args.json:
        write_json(Path(args.json), out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
