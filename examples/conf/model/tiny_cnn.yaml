# A user's model (examples/tiny_cnn.py), found through MILE_BENCH_CONFIG_PATH=examples/conf.
name: tiny_cnn
entry: examples.tiny_cnn:TinyCnn
width: 16
route_channels: 16
