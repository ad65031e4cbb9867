# Evaluation: routes cut to max_route_length; routes/weathers: the first N of a spec's lists (null: all). Profile ci.
max_route_length: 250.0
routes: 2
weathers: 2
batch: 1  # routes driven at once, one forward pass per tick for all (one route at a time: the committed ci records were driven so; benchmark/evaluate/closed_loop.py)
