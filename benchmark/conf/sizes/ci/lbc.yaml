# LBC on the ci profile: quarter width, as MILE's encoder there.
teacher_widths: [16, 32, 64, 128]
speed_channels: 16
student: {widths: [16, 32, 64, 128], route_channels: 16, speed_channels: 16, features: 128}
hidden: 64
