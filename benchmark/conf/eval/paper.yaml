# Evaluation: routes cut to max_route_length; routes/weathers: the first N of a spec's lists (null: all). Profile paper.
defaults:
  - /schema/eval@_here_  # the defaults: EvalConfig (benchmark/settings.py)
  - _self_
batch: 10  # drives at once, one forward pass per tick for all (the 10 Town05 test routes of one weather and repeat in one batch; benchmark/evaluate/closed_loop.py)
repeats: 3  # traffic seeds per route: each evaluation drives every route this many times (the paper evaluates three times)
