"""python -m benchmark.train model=mile profile=small seed=0 out=DIR [any hydra override]"""

from __future__ import annotations

import os
import sys

os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")  # before torch starts its thread pool

from pathlib import Path  # noqa: E402

from benchmark.config import ConfigError, compose  # noqa: E402
from benchmark.evaluate.on_policy import student_driver  # noqa: E402  (the entry point wires the loop to a driver)
from benchmark.sim.town import TownError  # noqa: E402
from benchmark.train.loop import TrainingError, check_config, train  # noqa: E402


def main(argv: list[str]) -> int:
    try:
        cfg = compose(argv)
        check_config(cfg)
    except (ConfigError, TownError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    out = Path(cfg.out or f".cache/runs/{cfg.model.name}-{cfg.profile}-{cfg.seed}")
    try:
        result = train(cfg, out, Path(cfg.data_root), make_driver=student_driver)
    except TrainingError as err:
        print(f"error: {err}", file=sys.stderr)
        return 1
    print(f"{out}: " + ", ".join(f"{k} {v:.4g}" if isinstance(v, float) else f"{k} {v}" for k, v in result.items()))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
