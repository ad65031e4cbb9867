"""The front RGB camera: a vectorised ray caster over the town's ground raster and object boxes.
`geometry` (config, K, M, pixel rays) and `rays` (each pixel's ray, where it meets the ground and
the clouds, screen windows); `scene` (what is drawn and its sizes) and `shading` (weather, light and
colour); `world_view` (what the camera reads of a world), `actors` (the boxes read from it);
`atmosphere` (sky, fog, rain, noise), `surface` (the ground, its shadows and reflections),
`objects` (the boxes' z-buffer), `buffers` (per-pixel depth and ground class); `renderer`
(`CameraRenderer`, which runs them in order). Outside the package they import benchmark.typed,
benchmark.sensors.ground and, for types, benchmark.sim.

MILE's camera is 600 x 960 with a 100 degree horizontal field of view, 1.5 m behind the ego's
centre and 2 m up, cropped to 320 x 832 (`CameraConfig`). Each output pixel has a fixed ray in the
ego frame (computed once per config); the ground is flat (z = 0), so where each downward ray meets
the ground is fixed in the ego frame too, and a frame only rotates those points by the ego pose and
looks their class up in the ground raster (`benchmark.sensors.ground`). Vehicles, pedestrians,
static obstacles and traffic lights are boxes; every box is intersected (slab test) with the rays
of its screen bounding box only, and the nearest hit per pixel wins (a z-buffer).

Weathers (`benchmark.sim.weather`) set the sun (altitude, colour; boxes cast shadows on the ground
when the sun is out), the sky (gradient, cloud cover), ambient and direct light (faces are shaded
by their orientation to the sun), fog and haze that grow with depth, wet roads (darker, reflecting
the sky and the sun, with puddles), rain streaks and sensor noise. Streaks and noise are drawn from a generator
seeded by the world's seed and tick, so the same world state gives the same image bytes.

Frames: ego x forward, y left, z up (z = 0 on the ground); camera OpenCV style, x right, y down,
z forward. `extrinsics(cfg)` is camera -> ego; `intrinsics(cfg)` is the cropped image's K.
"""

from benchmark.sensors.camera.geometry import CameraConfig, extrinsics, intrinsics, pixel_rays, project
from benchmark.sensors.camera.renderer import CameraRenderer
from benchmark.sensors.camera.scene import car_boxes, traffic_light_poses
from benchmark.sensors.camera.world_view import CameraWorld

__all__ = ["CameraConfig", "CameraRenderer", "CameraWorld", "car_boxes", "extrinsics", "intrinsics", "pixel_rays",
           "project", "traffic_light_poses"]
