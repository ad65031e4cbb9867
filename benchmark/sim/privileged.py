"""The privileged agents by name (benchmark/sim/expert.py implements them): what a spec or a command
line checks an agent's name against without building a world."""

PRIVILEGED = ("expert", "lane_keeper")
