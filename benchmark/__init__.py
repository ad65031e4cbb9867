"""mile-bench: MILE (Model-Based Imitation Learning for Urban Driving) rebuilt on highway-env.

Data flows one way: sim -> sensors -> data -> models -> train -> evaluate -> specs -> report.
"""
