"""Run records: one JSON per unit under results/<spec>/<profile>/, written atomically.

A record holds what produced a result (resolved config, hash, seed, spec version, package
versions, git commit and dirty flag, host) beside the result itself (metrics, status, error,
wall time). A unit runs under an exclusive lock on its own lock file, so two runners on one
results folder never run a unit twice nor interleave a record; a half-written record cannot
exist (temporary file + rename), and a record that does not parse counts as missing.
"""

from __future__ import annotations

import contextlib
import fcntl
import json
import platform
import socket
import subprocess
import sys
from functools import lru_cache
from importlib import metadata
from pathlib import Path
from typing import Iterator

from benchmark.specs.paths import REPO

PACKAGES = ("torch", "numpy", "highway-env", "gymnasium", "hydra-core", "submitit", "pandas", "scipy")


def read_json(path: Path) -> dict | None:
    """The record, or None when it is absent or unreadable (e.g. truncated by a full disk)."""
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError):
        return None


@contextlib.contextmanager
def locked(path: Path) -> Iterator[None]:
    """Exclusive lock held for the block; released by the OS if the process dies."""
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "a") as f:
        fcntl.flock(f, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(f, fcntl.LOCK_UN)


@lru_cache(maxsize=1)
def environment() -> dict:
    """Host, Python, package versions, the git state of the checkout and the CPU kernels (the CPU's
    name among them) that ran a unit."""
    versions = {}
    for name in PACKAGES:
        try:
            versions[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            versions[name] = None
    from benchmark import kernels

    return {"host": socket.gethostname(), "python": sys.version.split()[0], "platform": platform.platform(),
            "versions": versions, "git": git_state(), "kernels": kernels.describe()}


def git_state() -> dict:
    def git(*args: str) -> str:
        return subprocess.run(["git", "-C", str(REPO), *args], capture_output=True, text=True, check=True).stdout

    try:
        commit = git("rev-parse", "HEAD").strip()
        dirty = bool(git("status", "--porcelain", "--untracked-files=no", "--", "benchmark", "ablations").strip())
    except (OSError, subprocess.CalledProcessError):
        return {"commit": None, "dirty": None}
    return {"commit": commit, "dirty": dirty}
