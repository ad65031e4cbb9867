"""Sessions share one environment (.nox/shared), created once with the CPU build of torch
(.ci/constraints.txt) and refreshed only when pyproject.toml or the constraints change.

    nox -s tests            the test suite
    nox -s drive -- ARGS    python -m benchmark.drive ARGS
    nox -s bench -- ARGS    python -m benchmark.bench ARGS
"""

from __future__ import annotations

import hashlib
import os
import sys
from pathlib import Path

import nox

ROOT = Path(__file__).parent
ENV = ROOT / ".nox" / "shared"
BIN = ENV / ("Scripts" if sys.platform == "win32" else "bin")
nox.options.sessions = ["tests"]


def shared_env(session: nox.Session) -> dict[str, str]:
    """Create or refresh the shared environment; return the variables to run in it."""
    stamp = ENV / ".installed"
    digest = hashlib.sha256(b"".join((ROOT / f).read_bytes() for f in ("pyproject.toml", ".ci/constraints.txt"))).hexdigest()
    if not (stamp.exists() and stamp.read_text() == digest):
        session.run(sys.executable, "-m", "venv", str(ENV), external=True)
        session.run(str(BIN / "python"), "-m", "pip", "install", "-q", "-c", str(ROOT / ".ci/constraints.txt"),
                    "-e", f"{ROOT}[test]", external=True)
        stamp.write_text(digest)
    return {"PATH": f"{BIN}{os.pathsep}{os.environ.get('PATH', '')}", "VIRTUAL_ENV": str(ENV),
            "OMP_WAIT_POLICY": "PASSIVE"}


@nox.session(venv_backend="none")
def tests(session: nox.Session) -> None:
    env = shared_env(session)
    session.run("python", "-m", "pytest", "-q", *session.posargs, env=env, external=True)


@nox.session(venv_backend="none")
def drive(session: nox.Session) -> None:
    env = shared_env(session)
    session.run("python", "-m", "benchmark.drive", *session.posargs, env=env, external=True)


@nox.session(venv_backend="none")
def bench(session: nox.Session) -> None:
    env = shared_env(session)
    session.run("python", "-m", "benchmark.bench", *(session.posargs or ["sim"]), env=env, external=True)
