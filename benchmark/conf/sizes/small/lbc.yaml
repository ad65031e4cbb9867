# LBC on the small profile: quarter width, as MILE's encoder there, and one on-policy round
# after the offline student (DAgger: the student drives 16 train-town episodes, the expert labels).
teacher_widths: [16, 32, 64, 128]
speed_channels: 32
student: {widths: [16, 32, 64, 128], route_channels: 32, speed_channels: 32, features: 256}
hidden: 128
on_policy: {rounds: 1, batch: 8}
