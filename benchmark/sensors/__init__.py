"""Sensors: perspective camera with weathers, BEV labels, route map, lidar. May import benchmark.sim (and benchmark.metrics), never models/train/evaluate."""
