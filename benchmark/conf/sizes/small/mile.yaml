# MILE's sizes on the small profile (the paper's are benchmark/conf/model/mile.yaml).
encoder: {widths: [16, 32, 64, 128], feature_channels: 32, embedding: 256, bev_widths: [16, 32, 64, 128]}
rssm: {hidden: 256, state: 128, action_embedding: 32}
decoder: {channels: [64, 64, 32, 16]}
squeeze: 256
