# The expert data set: episodes x frames of random routes in the train towns. Profile paper.
defaults:
  - /schema/data@_here_  # the defaults: DataConfig (benchmark/data/collection.py)
  - _self_
episodes: 2900
