# LAV on the ci profile: quarter width, MILE's ci lifting grid (24 cells of 1.6 m).
widths: [16, 32, 64, 128]
feature_channels: 16
lift: {grid: 24, resolution: 1.6}
bev_widths: [16, 32, 64, 64]
hidden: 64
route_channels: 16
