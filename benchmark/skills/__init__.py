"""The skills suite: short scenarios that start just before an event and measure one behaviour
each (stop at a red light, follow a braking car, give way to a pedestrian...), with pass rules from
the world's own events. `python -m benchmark.skills --agent A`; docs/skills.md."""

from benchmark.skills.trials import run_skills

__all__ = ["run_skills"]
