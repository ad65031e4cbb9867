"""Closed-loop evaluation: driving metrics (CARLA leaderboard 1.0 / Roach), deployment modes.
May import benchmark.sim and benchmark.sensors, never the reverse."""
