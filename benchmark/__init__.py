"""mile-bench: MILE (Model-Based Imitation Learning for Urban Driving) rebuilt on highway-env.

Data flows one way: sim -> sensors -> data -> models -> train -> evaluate -> specs -> report.
The env is registered here, at the root, because it spans the first two stages: the world
(benchmark.sim) observed through the configured sensors (benchmark.sensors).
"""

import os
import sys

# NumPy picks its SIMD loops once, when it is imported: its AVX-512 float loops round a few results
# differently from its AVX2 ones (a collected vehicle's heading moved by 5e-33), which then move
# the baselines' training. Every CPU this package runs on has AVX2, so it caps NumPy there before
# anything imports it; `kernels.use("portable")` checks that the cap holds.
if "numpy" not in sys.modules:
    os.environ.setdefault("NPY_DISABLE_CPU_FEATURES", "X86_V4 AVX512_ICL AVX512_SPR")

import gymnasium  # noqa: E402

ENV_ID = "mile-bench/UrbanDriving-v0"

if ENV_ID not in gymnasium.registry:
    gymnasium.register(id=ENV_ID, entry_point="benchmark.sensors.suite:make_urban_env")
