"""python -m benchmark.collect --profile {ci,small,paper} --out DIR [--workers N]: expert data
(see benchmark.data.collect)."""

from __future__ import annotations

import argparse
import os
import sys

os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")

from benchmark.data.collect import collect, write_manifest  # noqa: E402
from benchmark.profiles import get_profile  # noqa: E402
from benchmark.sim.town import TownError  # noqa: E402


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m benchmark.collect", description=__doc__.splitlines()[0])
    ap.add_argument("--profile", default="small")
    ap.add_argument("--out", required=True, help="data folder; shards go to OUT/<config hash>/")
    ap.add_argument("--workers", type=int, default=None, help="worker processes (default: number of cores)")
    args = ap.parse_args(argv)
    try:
        profile = get_profile(args.profile)
    except TownError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    root = collect(profile.data, args.out, args.workers)
    manifest = write_manifest(profile.data, root)
    print(f"{root}: {len(manifest['shards'])} shards, {manifest['frames']} frames, "
          f"{len(manifest['rejected'])} episodes filtered out")
    return 0


if __name__ == "__main__":
    sys.exit(main())
