"""Closed-loop evaluation: agents (privileged, MILE in its deployment modes) driving routes,
scored by benchmark.metrics. May import every stage before it; never specs or report."""
