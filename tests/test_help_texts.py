"""What the commands tell a new user: --help lists the choices and defaults, the runner names every
file it rendered."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from benchmark import drive, run
from benchmark.specs.paths import SPECS_DIR


def help_text(main, capsys) -> str:
    with pytest.raises(SystemExit):
        main(["--help"])
    return " ".join(capsys.readouterr().out.split())  # argparse wraps the lines


def test_the_runner_help_lists_the_specs(capsys):
    text = help_text(run.main, capsys)
    specs = sorted(p.name for p in SPECS_DIR.glob("*.yaml"))
    assert specs and all(name in text for name in specs)


@pytest.mark.parametrize("flag, default", [("--routes", "all"), ("--mode", "recurrent"),
                                           ("--imagination-ratio", "0"), ("--noise", "0.5")])
def test_the_drive_help_states_each_default(capsys, flag, default):
    text = help_text(drive.main, capsys)
    entry = re.search(rf"{flag} [A-Z_]+ (.*?) --[a-z]", text).group(1)
    assert f"(default {default})" in entry, entry


def test_the_render_message_names_every_file():
    paths = [Path("t/table2.tex"), Path("t/table2.md"), Path("t/table2.csv"), Path("t/table2_stats.tex"),
             Path("t/table2_paper_vs_ours.md")]
    assert run.written(paths) == "table2 (.tex, .md, .csv), table2_stats (.tex), table2_paper_vs_ours (.md)"
