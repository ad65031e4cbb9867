"""The shipped skill files (benchmark/skills/scenarios/*.yaml) as a spec sees them: their names,
how many instances they hold and their text. Read by path, so that loading a spec or
pricing a plan starts no simulator (benchmark.skills builds the worlds and imports torch)."""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path

import yaml

SKILL_DIR = Path(__file__).parents[1] / "skills" / "scenarios"


def shipped() -> list[str]:
    """The names of the shipped skills (their files' stems), sorted."""
    return sorted(p.stem for p in SKILL_DIR.glob("*.yaml"))


def texts(names: list[str]) -> dict[str, str]:
    """Skill name -> its file's text, for the named skills (every shipped one for an empty list): a
    skills unit's key holds them, so an edited or added scenario is new work, as a new data version
    is for a training."""
    return {name: (SKILL_DIR / f"{name}.yaml").read_text() for name in names or shipped()}


@lru_cache(maxsize=64)
def instance_count(names: tuple[str, ...], limit: int | None) -> int:
    """The instances a suite of `names` (empty: every shipped skill) drives, the first `limit` of
    each (None: all): its groups' counts, 1 where a group gives none (benchmark.skills.scenario).
    Cached: a plan prices each of its skills units by it."""
    total = 0
    for name in names or shipped():
        groups = (yaml.safe_load((SKILL_DIR / f"{name}.yaml").read_text()) or {}).get("groups") or []
        count = sum(int(g.get("count", 1)) for g in groups)
        total += min(count, limit) if limit else count
    return total
