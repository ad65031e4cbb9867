"""The options several commands share, each with its valid choices in its --help (the same lists
the commands check their values against)."""

from __future__ import annotations

import argparse

from benchmark.sim.town import available_towns
from benchmark.sim.weather import WEATHERS
from benchmark.typed import PROFILE_NAMES


def add_town(ap: argparse.ArgumentParser, default: str = "Town05") -> None:
    ap.add_argument("--town", default=default, help=f"one of {', '.join(available_towns())}, or a path to a town "
                    f".yaml file (docs/towns.md; default {default})")


def add_weather(ap: argparse.ArgumentParser, default: str) -> None:
    ap.add_argument("--weather", default=default, help=f"one of {', '.join(WEATHERS)} (default {default})")


def add_profile(ap: argparse.ArgumentParser, default: str = "small", why: str = "") -> None:
    ap.add_argument("--profile", default=default, help=f"one of {', '.join(PROFILE_NAMES)} (default {default}"
                    + (f"; {why}" if why else "") + ")")
