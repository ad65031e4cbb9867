"""mile-bench: MILE (Model-Based Imitation Learning for Urban Driving) rebuilt on highway-env.

Data flows one way: sim -> sensors -> data -> models -> train -> evaluate -> specs -> report.
The env is registered here, at the root, because it spans the first two stages: the world
(benchmark.sim) observed through the configured sensors (benchmark.sensors). It is registered
when ENV_ID is first read (`from benchmark import ENV_ID`), not on import: gymnasium and the
NumPy it imports take about 0.2 s, which loading a spec or a command's --help need not pay.
"""

import os
import sys

# NumPy picks its SIMD loops once, when it is imported: its AVX-512 float loops round a few results
# differently from its AVX2 ones (a collected vehicle's heading moved by 5e-33), which then move
# the baselines' training. Every CPU this package runs on has AVX2, so it caps NumPy there before
# anything imports it; `kernels.use("portable")` checks that the cap holds.
if "numpy" not in sys.modules:
    os.environ.setdefault("NPY_DISABLE_CPU_FEATURES", "X86_V4 AVX512_ICL AVX512_SPR")


def __getattr__(name: str) -> str:
    """`ENV_ID`, registered with gymnasium on first use (PEP 562: read only for names not defined here)."""
    if name != "ENV_ID":
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    import gymnasium

    env_id = "mile-bench/UrbanDriving-v0"
    if env_id not in gymnasium.registry:
        gymnasium.register(id=env_id, entry_point="benchmark.sensors.suite:make_urban_env")
    globals()["ENV_ID"] = env_id  # later reads find it defined
    return env_id
