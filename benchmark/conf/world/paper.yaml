# The world: simulation rates, the simulated radius around the ego, traffic and jaywalking. Profile paper.
defaults:
  - /schema/world@_here_  # the defaults: WorldConfig (benchmark/sim/world.py)
  - _self_
radius: 80.0
