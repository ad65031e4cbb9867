"""Where things live: records and rendered tables in the repo (tracked), data and checkpoints in
a cache folder (never committed). The repo root is the package's parent in the editable install
README gives; every folder can be moved with a flag or an environment variable."""

from __future__ import annotations

import os
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
REFERENCE_DIR = REPO / "paper_tables" / "reference"
SPECS_DIR = REPO / "ablations"


def cache_dir() -> Path:
    """Shards and checkpoints: MILE_BENCH_CACHE, default .cache/ in the working directory."""
    return Path(os.environ.get("MILE_BENCH_CACHE", ".cache"))
