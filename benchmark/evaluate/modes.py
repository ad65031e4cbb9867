"""MILE's deployment modes (benchmark/evaluate/agents.py drives them), named where a spec or a
command line checks them without importing torch."""

MODES = ("reset", "recurrent", "recurrent_noise")
