# CILRS on the small profile: quarter width, as MILE's encoder there.
perception: {widths: [16, 32, 64, 128], route_channels: 32, speed_channels: 32, features: 256}
hidden: 128
