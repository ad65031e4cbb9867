# TransFuser at the published sizes (ResNet-34 camera, ResNet-18 lidar, 8x8 anchors, 8 layers);
# benchmark/conf/sizes/<profile>/transfuser.yaml shrinks it.
name: transfuser
widths: [64, 128, 256, 512]
image_blocks: [3, 4, 6, 3]
lidar_blocks: [2, 2, 2, 2]
image_anchors: [8, 8]
lidar_anchors: [8, 8]
layers: 8
heads: 4
dropout: 0.1
gru_hidden: 64
waypoints: {count: 4, stride: 2}
