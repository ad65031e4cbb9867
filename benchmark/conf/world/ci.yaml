# The world: simulation rates, the simulated radius around the ego, traffic and jaywalking. Profile ci.
defaults:
  - /schema/world@_here_  # the defaults: WorldConfig (benchmark/sim/world.py)
  - _self_
radius: 50.0
traffic_scale: 0.6
