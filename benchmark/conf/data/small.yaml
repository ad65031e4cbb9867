# The expert data set: episodes x frames of random routes in the train towns. Profile small.
episodes: 128
frames: 200
route_length: 1500.0
# Acceleration pulses on ~20 % of the executed commands (the labels stay the expert's): the
# starts and stops a stochastic expert's data holds (docs/deviations.md, "expert data").
throttle_noise: 0.2
