"""python -m benchmark.train model=mile profile=small seed=0 out=DIR [any hydra override]"""

from __future__ import annotations

import os
import sys

os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")  # before torch starts its thread pool

from pathlib import Path  # noqa: E402

from benchmark.config import ConfigError, compose  # noqa: E402
from benchmark.evaluate.student import student_driver  # noqa: E402  (the entry point wires the loop to a driver)
from benchmark.sim.town import TownError  # noqa: E402
from benchmark.train.loop import TrainingError, check_config, train  # noqa: E402


USAGE = """usage: python -m benchmark.train [KEY=VALUE ...]

Trains one model into `out` (default .cache/runs/<model>-<profile>-<seed>), collecting the
profile's expert data first where missing; a killed run resumes from its last checkpoint.
Every argument is a hydra override of benchmark/conf, for instance:
  model=mile profile=small seed=0 out=runs/mile   the model, the profile (scale), the seed
  train.steps=2000 train.batch_size=16            the training loop (TrainConfig, benchmark/settings.py)
  model.rssm.hidden=512                           a model setting (its config dataclass, e.g. MileConfig)
A model of your own: its config folder on MILE_BENCH_CONFIG_PATH (examples/tiny_cnn.py shows how).
"""


def usage() -> str:
    from benchmark.config import CONF_DIR

    groups = {g.name: sorted(p.stem for p in g.glob("*.yaml")) for g in sorted(CONF_DIR.iterdir())
              if g.is_dir() and any(g.glob("*.yaml"))}
    keys = ", ".join(sorted(compose(["profile=ci"]).train))
    return (USAGE + "groups and their options:\n" + "".join(f"  {g}: {', '.join(o)}\n" for g, o in groups.items())
            + f"train keys: {keys}\n")


def _brief(value: object) -> str:
    """A result's value to 4 significant digits, those of a per-class dict too."""
    if isinstance(value, float):
        return f"{value:.4g}"
    if isinstance(value, dict):
        return "{" + ", ".join(f"{k}: {_brief(v)}" for k, v in value.items()) + "}"
    return str(value)


def main(argv: list[str]) -> int:
    if any(a in ("-h", "--help") for a in argv):
        print(usage(), end="")
        return 0
    try:
        cfg = compose(argv)
        check_config(cfg)
    except (ConfigError, TownError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    out = Path(cfg.out or f".cache/runs/{cfg.model.name}-{cfg.profile}-{cfg.seed}")
    try:
        result = train(cfg, out, Path(cfg.data_root), make_driver=student_driver)
    except ConfigError as err:  # one that needs the model built (its phases)
        print(f"error: {err}", file=sys.stderr)
        return 2
    except TrainingError as err:
        print(f"error: {err}", file=sys.stderr)
        return 1
    print(f"{out}: " + ", ".join(f"{k} {_brief(v)}" for k, v in result.items()))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
