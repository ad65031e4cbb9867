# Evaluation: routes cut to max_route_length; routes/weathers: the first N of a spec's lists (null: all). Profile ci.
max_route_length: 250.0
routes: 2
weathers: 2
