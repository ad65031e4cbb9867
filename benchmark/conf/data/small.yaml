# The expert data set: episodes x frames of random routes in the train towns. Profile small.
episodes: 128
frames: 200
route_length: 1500.0
