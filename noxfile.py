"""Sessions share one environment (.nox/shared), created once with the CPU build of torch
(.ci/constraints.txt) and refreshed only when pyproject.toml or the constraints change.

    nox -s tests                      the test suite
    nox -s lint                       pyflakes over the package and tests
    nox -s fuzz                       10,000 town and 2,000 spec mutants (tests/test_fuzz.py at length)
    nox -s reproduce_table2 [-- ARGS] python -m benchmark.run ablations/components.yaml ARGS
                                      (one session per paper table and figure; reproduce_all runs them all)
    nox -s regression [-- --update]   ci-profile specs against results/reference/ci
    nox -s slurm                      a ci spec through a real SLURM cluster (.ci/slurm.sh)
    nox -s drive -- ARGS              python -m benchmark.drive ARGS
    nox -s bench -- ARGS              python -m benchmark.bench ARGS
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
    """Create or refresh the shared environment; return the variables to run in it. Its commands
    run by path (`python(session, ...)`): nox looks a bare "python" up on its own PATH, not on the
    one given here, and would run the interpreter nox was started from."""
    stamp = ENV / ".installed"
    digest = hashlib.sha256(b"".join((ROOT / f).read_bytes() for f in ("pyproject.toml", ".ci/constraints.txt"))).hexdigest()
    if not (stamp.exists() and stamp.read_text() == digest):
        session.run(sys.executable, "-m", "venv", str(ENV), external=True)
        session.run(str(BIN / "python"), "-m", "pip", "install", "-q", "-c", str(ROOT / ".ci/constraints.txt"),
                    "-e", f"{ROOT}[test]", external=True)
        stamp.write_text(digest)
    return {"PATH": f"{BIN}{os.pathsep}{os.environ.get('PATH', '')}", "VIRTUAL_ENV": str(ENV),
            "OMP_WAIT_POLICY": "PASSIVE"}


def python(session: nox.Session, *args: str) -> None:
    """`python ARGS` in the shared environment, by the interpreter's own path."""
    session.run(str(BIN / "python"), *args, env=shared_env(session), external=True)


@nox.session(venv_backend="none")
def tests(session: nox.Session) -> None:
    python(session, "-m", "pytest", "-q", *session.posargs)


@nox.session(venv_backend="none")
def fuzz(session: nox.Session) -> None:
    """tests/test_fuzz.py at length: 10,000 town and 2,000 spec mutants from a fixed seed, in this
    process (the suite runs a few); `-- -k town` runs the towns alone."""
    env = {**shared_env(session), "MILE_BENCH_FUZZ_TOWNS": "10000", "MILE_BENCH_FUZZ_SPECS": "2000"}
    session.run(str(BIN / "python"), "-m", "pytest", "-q", "-n", "0", "tests/test_fuzz.py",
                "--hypothesis-show-statistics", *session.posargs, env=env, external=True)


@nox.session(venv_backend="none")
def drive(session: nox.Session) -> None:
    python(session, "-m", "benchmark.drive", *session.posargs)


@nox.session(venv_backend="none")
def bench(session: nox.Session) -> None:
    python(session, "-m", "benchmark.bench", *(session.posargs or ["sim"]))


# paper result -> the spec that reproduces it (Tables 4 and 5 come from one spec)
REPRODUCE = {"table1": "baselines", "table2": "components", "table3": "deployment", "table4": "resolution",
             "table5": "resolution", "table6": "train_town", "table7": "transfuser_setting",
             "table8": "lav_setting", "figure3": "latent_dim", "figure4": "imagination"}


def _reproduce(spec: str):
    def session(session: nox.Session) -> None:
        python(session, "-m", "benchmark.run", f"ablations/{spec}.yaml", *session.posargs)

    session.__doc__ = f"python -m benchmark.run ablations/{spec}.yaml [-- runner arguments, e.g. --profile ci]"
    return session


for _result, _spec in REPRODUCE.items():
    nox.session(name=f"reproduce_{_result}", venv_backend="none")(_reproduce(_spec))


@nox.session(venv_backend="none")
def reproduce_all(session: nox.Session) -> None:
    """Every spec once (Tables 4 and 5 share one), in the order of the paper."""
    for spec in dict.fromkeys(REPRODUCE.values()):
        python(session, "-m", "benchmark.run", f"ablations/{spec}.yaml", *session.posargs)


@nox.session(venv_backend="none")
def lint(session: nox.Session) -> None:
    python(session, "-m", "pyflakes", "benchmark", "tests", "noxfile.py")


@nox.session(venv_backend="none")
def regression(session: nox.Session) -> None:
    """ci-profile specs against the committed reference records (results/reference/ci);
    `-- --update` rewrites the reference after an intended change and says what changed."""
    python(session, "-m", "benchmark.regression", *session.posargs)


@nox.session(venv_backend="none")
def slurm(session: nox.Session) -> None:
    """A ci-profile spec through `--launcher slurm` on a one-node cluster (started here when root
    with apt, as on CI), checked against the local launcher; then scancel and resume."""
    session.run("bash", str(ROOT / ".ci" / "slurm.sh"), *session.posargs, env=shared_env(session), external=True)
