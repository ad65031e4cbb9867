# Roach's IL agent and its coach at the published sizes (coach: six convolutions on the BEV;
# agent: ResNet-34); benchmark/conf/sizes/<profile>/roach.yaml shrinks it.
name: roach
coach_channels: [8, 16, 32, 64, 128, 256]
features: 256
student:
  widths: [64, 128, 256, 512]
  blocks: [3, 4, 6, 3]
  route_channels: 64
  speed_channels: 64
  features: 512
gamma: 0.99
value_steps: 8
max_concentration: 50.0  # Beta heads bounded: alpha, beta in (1, 50)
teacher_share: 0.5
feature_loss: 0.05
value_loss: 0.001
speed_loss: 0.05
