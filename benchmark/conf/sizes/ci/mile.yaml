# MILE's sizes on the ci profile (the paper's are MileConfig's defaults, benchmark/models/mile.py).
encoder: {widths: [16, 32, 64, 128], feature_channels: 16, embedding: 128, bev_widths: [16, 32, 64, 128]}
lift: {grid: 24, resolution: 1.6}
rssm: {hidden: 128, state: 64, action_embedding: 16}
decoder: {channels: [64, 32, 16]}
squeeze: 128
