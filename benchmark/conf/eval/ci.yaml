# Evaluation: routes cut to max_route_length; routes/weathers: the first N of a spec's lists (null: all). Profile ci.
defaults:
  - /schema/eval@_here_  # the defaults: EvalConfig (benchmark/settings.py)
  - _self_
max_route_length: 250.0
routes: 2
weathers: 2
batch: 4  # drives at once, one forward pass per tick for all (a weather's 2 routes x 2 repeats in one batch; benchmark/evaluate/closed_loop.py)
repeats: 2  # traffic seeds per route: each evaluation drives every route this many times (the paper evaluates three times)
