"""The urban driving world on highway-env: towns (data), road geometry, lights, pedestrians,
traffic, weathers, the privileged expert and the world's gymnasium env. Imports nothing
downstream (sensors, models, train, evaluate); only the leaf `benchmark.metrics`."""
