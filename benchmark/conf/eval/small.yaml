# Evaluation: routes cut to max_route_length; routes/weathers: the first N of a spec's lists (null: all). Profile small.
max_route_length: 600.0
routes: null
weathers: null
batch: 10  # routes driven at once, one forward pass per tick for all (the 10 Town05 test routes of one weather in one batch; benchmark/evaluate/closed_loop.py)
