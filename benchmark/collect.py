"""python -m benchmark.collect --profile {ci,small,paper} --out DIR [--workers N]: expert data
(see benchmark.data.collection)."""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")

from benchmark.cli import add_profile  # noqa: E402
from benchmark.data.collection import collect, write_manifest  # noqa: E402
from benchmark.profiles import get_profile  # noqa: E402
from benchmark.sim.town import TownError  # noqa: E402


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m benchmark.collect", description=__doc__.splitlines()[0])
    add_profile(ap)
    ap.add_argument("--out", required=True, help="data folder; shards go to OUT/<config hash>/")
    ap.add_argument("--workers", type=int, default=None, help="worker processes (default: number of cores)")
    args = ap.parse_args(argv)
    try:
        profile = get_profile(args.profile)
        if args.workers is not None and args.workers < 1:
            raise TownError(f"--workers {args.workers}: worker processes, at least 1")
        if Path(args.out).exists() and not Path(args.out).is_dir():
            raise TownError(f"--out {args.out}: a file, not a folder")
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
