"""docs/reproduction.md: the verdict rules, and the committed page is what the committed records give."""

from __future__ import annotations

import math

import pytest

from benchmark.report.reproduction import (CONTRADICTED, MISSING, REPRODUCED, UNTOLD, Comparison, RateRatio,
                                           judge, main)


@pytest.mark.parametrize("diff,low,high,expect,verdict", [
    (-5.0, -9.0, -1.0, -1, REPRODUCED),  # told apart below, as the paper
    (+5.0, +1.0, +9.0, -1, CONTRADICTED),  # told apart on the other side
    (-5.0, -9.0, +1.0, -1, UNTOLD),
    (+1.0, -3.0, +4.0, 0, REPRODUCED),  # a match holds while its interval holds 0
    (-6.0, -9.0, -2.0, 0, UNTOLD),
    (math.nan, math.nan, math.nan, -1, MISSING),
])
def test_a_comparison_is_judged_by_its_interval_and_the_papers_side(diff, low, high, expect, verdict):
    assert Comparison("x", -1.0, diff, low, high, "24", expect).verdict == verdict


def test_a_claim_holds_only_when_every_comparison_does():
    yes = Comparison("a", -1, -2, -3, -1, "24", -1)
    no = Comparison("b", -1, 2, 1, 3, "24", -1)
    untold = Comparison("c", -1, -2, -3, 1, "24", -1)
    assert judge([yes, RateRatio("hz", 6.9, 6.4, "6")]) == REPRODUCED
    assert judge([yes, untold]) == UNTOLD and judge([yes, untold, no]) == CONTRADICTED
    assert judge([yes, RateRatio("hz", 6.9, 0.9, "6")]) == CONTRADICTED


def test_the_committed_page_matches_the_committed_records(capsys):
    assert main(["--check"]) == 0, capsys.readouterr().out
