"""mile-bench: MILE (Model-Based Imitation Learning for Urban Driving) rebuilt on highway-env.

Data flows one way: sim -> sensors -> data -> models -> train -> evaluate -> specs -> report.
The env is registered here, at the root, because it spans the first two stages: the world
(benchmark.sim) observed through the configured sensors (benchmark.sensors).
"""

import gymnasium

ENV_ID = "mile-bench/UrbanDriving-v0"

if ENV_ID not in gymnasium.registry:
    gymnasium.register(id=ENV_ID, entry_point="benchmark.sensors.suite:make_urban_env")
