"""Closed-loop evaluation: agents (each an `Agent`, agent.py: privileged, MILE in its deployment
modes, the baselines', a user's) driving routes, scored by benchmark.metrics. May import every stage
before it; never specs or report."""
