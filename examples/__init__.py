"""Examples of what a user brings to the benchmark: an agent (red_brake.py) and a town (towns/)."""
