# CILRS at the published sizes (ResNet-34); benchmark/conf/sizes/<profile>/cilrs.yaml shrinks it.
name: cilrs
perception:
  widths: [64, 128, 256, 512]
  blocks: [3, 4, 6, 3]
  route_channels: 64
  speed_channels: 64
  features: 512
hidden: 256
dropout: 0.5
speed_loss: 0.05
