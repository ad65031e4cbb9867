# TransFuser on the small profile: quarter width, two transformer layers, anchors to fit 80x208 images and 32x32 lidar.
widths: [16, 32, 64, 128]
image_anchors: [4, 8]
lidar_anchors: [4, 4]
layers: 2
