"""Bad input to each command: exit 2, one line on stderr that names what is wrong, no traceback,
and nothing written."""

from pathlib import Path

import pytest

from benchmark import bench, collect, drive, render, run
from benchmark.specs.paths import SPECS_DIR
from benchmark.train import __main__ as train_cli


def _bad_town(tmp: Path) -> str:
    path = tmp / "in" / "Bad.yaml"
    path.write_text("name: X\njunctions: {a: [1, 2\n")
    return str(path)


def _binary(tmp: Path) -> str:
    path = tmp / "in" / "spec.yaml"
    path.write_bytes(b"\x89PNG\x00\xff\xfe")
    return str(path)


CASES = [
    (drive.main, lambda t: ["--town", _bad_town(t), "--profile", "ci"], "Bad.yaml: line 3"),
    (drive.main, lambda t: ["--profile", "ci", "--json", str(t / "out" / "no" / "x.json")], "does not exist"),
    (drive.main, lambda t: ["--profile", "ci", "--batch", "0"], "--batch 0"),
    (drive.main, lambda t: ["--profile", "ci", "--routes", "first"], "unknown routes 'first'"),
    (drive.main, lambda t: ["--agent", "mile", "--profile", "ci"], "needs --checkpoint"),
    (run.main, lambda t: [str(t / "in"), "--profile", "ci", "--dry-run"], "a folder, not a spec file"),
    (run.main, lambda t: [_binary(t), "--profile", "ci", "--dry-run"], "not a YAML text file"),
    (run.main, lambda t: [str(SPECS_DIR / "components.yaml"), "--profile", "tiny", "--dry-run"], "unknown profile"),
    (run.main, lambda t: [str(SPECS_DIR / "components.yaml"), "--profile", "ci", "--variants", "mlie", "--dry-run"],
     "--variants: unknown variant 'mlie' (did you mean 'mile'?)"),
    (train_cli.main, lambda t: ["profile=ci", "train.steps=-5", f"out={t / 'out' / 'run'}"], "train.steps"),
    (train_cli.main, lambda t: ["profile=ci", "model.rssm.hiden=3", f"out={t / 'out' / 'run'}"], "rssm has:"),
    (collect.main, lambda t: ["--profile", "tiny", "--out", str(t / "out" / "data")], "unknown profile"),
    (collect.main, lambda t: ["--profile", "ci", "--workers", "0", "--out", str(t / "out" / "data")], "--workers 0"),
    (render.main, lambda t: ["--town", _bad_town(t), "--out", str(t / "out" / "pictures")], "Bad.yaml: line 3"),
    (bench.main, lambda t: ["train", "--profile", "ci", "--threads", "0"], "--threads 0"),
    (render.main, lambda t: ["--weather", "Foggy", "--out", str(t / "out" / "pictures")], "unknown weather"),
]


@pytest.mark.parametrize("command, argv, message", CASES)
def test_bad_input_exits_2_with_one_line_and_writes_nothing(tmp_path, capsys, command, argv, message):
    (tmp_path / "in").mkdir()
    (tmp_path / "out").mkdir()
    args = argv(tmp_path)
    try:
        code = command(args)
    except SystemExit as exit_:  # argparse's own errors
        code = exit_.code
    err = capsys.readouterr().err.strip()
    assert code == 2, err
    assert "Traceback" not in err and len(err.splitlines()) == 1 and message in err, err
    assert list((tmp_path / "out").iterdir()) == []
