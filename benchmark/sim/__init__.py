"""The urban driving world on highway-env: towns (data), road geometry, lights, pedestrians,
traffic, weathers, the privileged expert and the gymnasium env. Imports nothing downstream
(sensors, models, train, evaluate); only the leaf `benchmark.metrics`."""

import gymnasium

ENV_ID = "mile-bench/UrbanDriving-v0"

if ENV_ID not in gymnasium.registry:
    gymnasium.register(id=ENV_ID, entry_point="benchmark.sim.env:UrbanDrivingEnv")
