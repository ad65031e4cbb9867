# Evaluation: routes cut to max_route_length; routes/weathers: the first N of a spec's lists (null: all). Profile paper.
max_route_length: null
routes: null
weathers: null
