# The expert data set: episodes x frames of random routes in the train towns. Profile ci.
episodes: 8
frames: 40
route_length: 1000.0
