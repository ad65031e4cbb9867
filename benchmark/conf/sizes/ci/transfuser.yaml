# TransFuser on the ci profile: quarter width, one transformer layer, anchors to fit 40x104 images and 16x16 lidar.
widths: [16, 32, 64, 128]
image_anchors: [2, 4]
lidar_anchors: [2, 2]
layers: 1
