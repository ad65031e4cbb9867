# The expert data set: episodes x frames of random routes in the train towns. Profile ci.
defaults:
  - /schema/data@_here_  # the defaults: DataConfig (benchmark/data/collection.py)
  - _self_
episodes: 8
frames: 40
route_length: 1000.0
