# LAV on the small profile: quarter width, MILE's lifting grid (48 cells of 0.8 m).
widths: [16, 32, 64, 128]
feature_channels: 32
bev_widths: [16, 32, 64, 64]
hidden: 128
route_channels: 32
