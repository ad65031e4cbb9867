# Evaluation: routes cut to max_route_length; routes/weathers: the first N of a spec's lists (null: all). Profile small.
max_route_length: 600.0
routes: null
weathers: null
