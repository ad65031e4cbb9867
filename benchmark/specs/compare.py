"""Whether two results folders hold the same results: for every unit (matched by spec, profile
and unit id) the same status and the same metrics, exactly. For checking that a launcher (SLURM
against local jobs) or an interrupted and resumed run gives what an uninterrupted one gives.

    python -m benchmark.specs.compare DIR_A DIR_B [--ignore inference_hz,train_seconds] [--subset]

A folder is a results/<spec>/<profile> folder or any folder above ones. Wall-clock figures
(--ignore, default inference_hz, wall_seconds, train_seconds) are left out: no rerun repeats
them. With --subset, units that only B has are no difference (A reran part of B, e.g. one seed).
Prints each difference; exit code 0 when there is none, 1 when there is one, 2 when a folder
holds no records.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path
from typing import Any

from benchmark.specs.records import read_json
from benchmark.specs.units import TIMING  # measured rates and times: they differ between any two runs


def load_records(folder: Path) -> dict[str, dict]:
    """'spec/profile/unit id' (the folders the record lies in, results/<spec>/<profile>/: a record
    copied from another spec keeps that spec's name inside) -> record, for every run record under
    `folder` (lock files and other JSON, such as tables, are skipped)."""
    out = {}
    for path in sorted(Path(folder).rglob("*.json")):
        record = read_json(path)
        if isinstance(record, dict) and {"unit", "hash", "status"} <= record.keys():
            path = path.resolve()
            out[f"{path.parent.parent.name}/{path.parent.name}/{record['unit']}"] = record
    return out


def _same(a: Any, b: Any) -> bool:
    """Equal, with NaN equal to NaN (an undefined metric, e.g. a correlation of constants)."""
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    return a == b


def differences(a: dict[str, dict], b: dict[str, dict], ignore: tuple[str, ...] = TIMING,
                subset: bool = False) -> list[str]:
    """One line per difference between two record sets (from load_records), empty when equal;
    with `subset`, only the units of A are compared."""
    lines = []
    for key in sorted(a.keys() if subset else a.keys() | b.keys()):
        ra, rb = a.get(key), b.get(key)
        if ra is None or rb is None:
            have = rb if ra is None else ra
            lines.append(f"{key} ({have.get('name')}): only in {'B' if ra is None else 'A'}")
            continue
        name = f"{key} ({ra.get('name')})"
        if ra.get("hash") != rb.get("hash"):
            lines.append(f"{name}: hash {ra.get('hash')} != {rb.get('hash')}")
        if ra["status"] != "done" or rb["status"] != "done":
            lines.append(f"{name}: status {ra['status']} in A, {rb['status']} in B")
            continue
        ma, mb = ra.get("metrics") or {}, rb.get("metrics") or {}
        for metric in sorted((ma.keys() | mb.keys()) - set(ignore)):
            if metric not in ma or metric not in mb:
                lines.append(f"{name}: {metric} only in {'A' if metric in ma else 'B'}")
            elif not _same(ma[metric], mb[metric]):
                lines.append(f"{name}: {metric} {ma[metric]!r} != {mb[metric]!r}")
    return lines


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m benchmark.specs.compare", description=__doc__.splitlines()[0])
    ap.add_argument("a", type=Path, help="results folder A")
    ap.add_argument("b", type=Path, help="results folder B")
    ap.add_argument("--subset", action="store_true", help="units only in B are no difference")
    ap.add_argument("--ignore", default=",".join(TIMING),
                    help=f"comma-separated metrics not compared (default {','.join(TIMING)}; '' compares all)")
    args = ap.parse_args(argv)
    a, b = load_records(args.a), load_records(args.b)
    for folder, records in ((args.a, a), (args.b, b)):
        if not records:
            print(f"error: no run records under {folder}", file=sys.stderr)
            return 2
    ignore = tuple(m for m in args.ignore.split(",") if m)
    lines = differences(a, b, ignore, args.subset)
    for line in lines:
        print(line)
    metrics = sum(len(r.get("metrics") or {}) for r in a.values())
    verdict = f"{len(lines)} difference(s)" if lines else "identical"
    print(f"{len(a)} unit(s) in A, {len(b)} in B, {metrics} metric values in A"
          + (f" ({', '.join(ignore)} not compared)" if ignore else "") + f": {verdict}")
    return 1 if lines else 0


if __name__ == "__main__":
    sys.exit(main())
