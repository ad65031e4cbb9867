# Roach on the small profile: the agent at quarter width, as MILE's encoder there, and one
# DAgger round after the offline phases (the student drives 16 train-town episodes, the expert labels).
features: 128
student: {widths: [16, 32, 64, 128], route_channels: 32, speed_channels: 32, features: 256}
on_policy: {rounds: 1, batch: 8}
