# LBC at the published sizes (teacher ResNet-18 on the map, student ResNet-34 on the camera);
# benchmark/conf/sizes/<profile>/lbc.yaml shrinks it.
name: lbc
teacher_widths: [64, 128, 256, 512]
speed_channels: 64
student:
  widths: [64, 128, 256, 512]
  blocks: [3, 4, 6, 3]
  route_channels: 64
  speed_channels: 64
  features: 512
hidden: 256
waypoints: {count: 5, stride: 2}
teacher_share: 0.5
