# LAV at the paper profile's sizes (camera ResNet-18 lifted to MILE's 48x48 grid, lidar fused there);
# benchmark/conf/sizes/<profile>/lav.yaml shrinks it.
name: lav
widths: [64, 128, 256, 512]
feature_channels: 64
lift: {depth_min: 1.0, depth_max: 37.0, depth_bins: 37, top_k: 10, grid: 48, resolution: 0.8, behind: 6.4}
bev_widths: [64, 128, 256, 256]
roi_cells: 4
roi_metres: 12.8
modes: 3
hidden: 256
route_channels: 64
waypoints: {count: 4, stride: 2}
segmentation: 1.0
centre: 20.0
mode_loss: 0.1
collision_radius: 2.5
detection_threshold: 0.5
