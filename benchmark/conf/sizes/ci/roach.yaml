# Roach on the ci profile: the agent at quarter width, as MILE's encoder there.
features: 128
student: {widths: [16, 32, 64, 128], route_channels: 16, speed_channels: 16, features: 128}
