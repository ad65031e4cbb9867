# Roach on the small profile: the agent at quarter width, as MILE's encoder there.
features: 128
student: {widths: [16, 32, 64, 128], route_channels: 32, speed_channels: 32, features: 256}
