"""The camera's renderer: per frame, the ground looked up where each downward ray meets it, the
sky, the boxes of cars, pedestrians, obstacles and lights intersected with their screen bounds'
rays (a z-buffer), shadows, shading, fog, rain and sensor noise (benchmark.sensors.camera)."""

from __future__ import annotations

import numpy as np

from benchmark.sensors.camera.geometry import CameraConfig, extrinsics, intrinsics, pixel_rays
from benchmark.sensors.camera.scene import (BARRIER_HEIGHT, BOX_EDGES, CORNER_PAIRS, GROUND_DISTANCE, HEAD_SIZE,
                                            KIND_BARRIER, KIND_CABIN, KIND_CAR, KIND_HEAD, KIND_PEDESTRIAN, KIND_POLE,
                                            LABEL_OBSTACLE, LABEL_PEDESTRIAN, LABEL_TRAFFIC_LIGHT, LAMP_RADIUS,
                                            LAMP_SPACING, LIGHT_STATE, NEAR, PEDESTRIAN_SIZE, POLE_HEIGHT, POLE_WIDTH,
                                            VIEW_DISTANCE, car_boxes, traffic_light_poses)
from benchmark.sensors.camera.shading import (LAMP_OFF, LAMP_ON, Look, SHIRTS, SKIN, TROUSERS, WETTABLE, lerp,
                                              look_of, smoothstep, textures)
from benchmark.sensors.ground import Ground, ground_of


class CameraRenderer:
    """Renders `world` through the camera of `cfg`; the ground raster is the town's (cached)."""

    def __init__(self, road_map, cfg: CameraConfig | None = None, ground=None) -> None:
        self.cfg = cfg = cfg or CameraConfig()
        self.road_map = road_map
        self.ground = ground if ground is not None else ground_of(road_map)
        self.shape = cfg.shape
        h, w = self.shape
        self.K = intrinsics(cfg)
        self.M = extrinsics(cfg)
        self.cam = np.asarray(cfg.position, np.float64)
        d = pixel_rays(cfg).reshape(-1, 3)
        self.rays = d.astype(np.float32)  # (N, 3) ego frame
        # No pitch or roll: a ray's height depends on its row only, so the rows below the horizon
        # (the ground) are one contiguous tail of the flat pixel array and the sky its head.
        dz = d[:, 2]
        self.n_sky = n = int(np.count_nonzero(dz >= -1e-6))
        assert not (dz[n:] >= -1e-6).any()
        t = np.minimum(-self.cam[2] / np.minimum(dz[n:], -1e-6), 1e5)
        gp = self.cam + d[n:] * t[:, None]
        self.g_x = gp[:, 0].astype(np.float32)
        self.g_y = gp[:, 1].astype(np.float32)
        self.g_t = t.astype(np.float32)
        self.g_fresnel = (0.02 + 0.98 * (1 + dz[n:]) ** 5).astype(np.float32)  # Schlick, water
        self.g_fade = smoothstep(0.7 * GROUND_DISTANCE, GROUND_DISTANCE, self.g_t).astype(np.float32)
        self.sky_el = (np.clip(dz[:n], 0.0, 1.0) ** 0.5).astype(np.float32)
        self.n_cloud = nc = int(np.count_nonzero(dz > 0.01))
        dist = 1000.0 / dz[:nc]  # to the cloud layer, 1 km up; offsets in fine texels (60 m per base texel)
        self.c_px = (d[:nc, 0] * dist * (4 / 60.0)).astype(np.float32)
        self.c_py = (d[:nc, 1] * dist * (4 / 60.0)).astype(np.float32)
        self.c_fade = smoothstep(0.01, 0.12, dz[:nc]).astype(np.float32)
        rng = np.random.default_rng(2024)
        self.noise_tile = rng.standard_normal((3, h + 16, w + 16)).astype(np.float32)
        self._looks: dict = {}
        self._lights = self._light_boxes(road_map)

    # ------------------------------------------------------------ static boxes
    def _light_boxes(self, road_map) -> dict[str, np.ndarray]:
        poses = traffic_light_poses(road_map)
        self.light_poses = poses
        n = len(poses)
        pos = np.array([p[2] for p in poses]).reshape(n, 2)
        yaw = np.array([p[3] for p in poses])
        d, wd, ht = HEAD_SIZE
        return {"pos": pos, "yaw": yaw,
                "pole": np.array([POLE_WIDTH / 2, POLE_WIDTH / 2, 0.0, POLE_HEIGHT]),
                "head": np.array([d / 2, wd / 2, POLE_HEIGHT, POLE_HEIGHT + ht])}

    def _weather_arrays(self, weather) -> tuple[Look, dict]:
        """What depends on the weather and the config only, computed once per pair. Colours are
        planar, (3, pixels): numpy broadcasts a per-pixel factor over long rows much faster."""
        if weather not in self._looks:
            if len(self._looks) >= 4:  # about 11 MB each at 320 x 832: keep the last few
                self._looks.pop(next(iter(self._looks)))
            look = look_of(weather)
            n = self.n_sky
            haze = float(1 - np.exp(-look.beta * 600))
            hz = haze * (1 - self.sky_el)
            grad = lerp(look.horizon[:, None], look.zenith[:, None], self.sky_el[None])
            fog = np.maximum(1 - np.exp(-look.beta * self.g_t), self.g_fade).astype(np.float32)
            dz = self.rays[n:, 2]
            q = np.arange(256) / 255.0  # the smooth noise, quantised
            up = np.sqrt(np.clip(-dz, 0, 1))[None]
            self._looks[weather] = (look, {
                "sky": (grad * (1 - hz) + look.horizon[:, None] * hz).astype(np.float32),
                "sky_disc": (look.disc * (1 - hz)).astype(np.float32),
                "keep": (1 - fog).astype(np.float32),
                "fog": fog,
                "fog_h": (fog[None] * look.horizon[:, None]).astype(np.float32),
                "refl_sky": (lerp(look.horizon[:, None], look.zenith[:, None], up) *
                             (0.85 - 0.3 * look.rain)).astype(np.float32),
                "refl_a": (0.4 * look.wet * np.minimum(2 * self.g_fresnel + 0.1, 1)).astype(np.float32),
                "refl_b": (0.9 * self.g_fresnel).astype(np.float32),
                "palette": np.ascontiguousarray(
                    (look.albedo * (look.ambient + look.direct * max(float(look.sun[2]), 0.0))).T, np.float32),
                "shadow": (np.ascontiguousarray((look.albedo * look.ambient).T, np.float32)
                           if float(look.direct.max()) * look.sun[2] > 0.08 and look.sun[2] > 0.05 else None),
                "noise": (self.noise_tile * np.float32(look.noise / 255.0)),
                "cloud_cover": smoothstep(1 - look.cloud - 0.12, 1 - look.cloud + 0.18, q).astype(np.float32),
                "cloud_shade": np.ascontiguousarray(((0.85 + 0.15 * q)[:, None] * look.cloud_colour).T, np.float32),
                "puddle": smoothstep(1 - 0.35 * look.wet, 1.02 - 0.35 * look.wet, q).astype(np.float32),
            })
        return self._looks[weather]

    # ------------------------------------------------------------ frame
    def render(self, world, labels: bool = False, buffers: dict | None = None):
        """(H, W, 3) uint8 image; with `labels`, also the (H, W) int32 label map (LABEL_* codes).

        With `buffers` (a dict, filled in place), also what each pixel sees, for geometry checks
        (tests/test_lift_geometry.py): "depth" (H, W) float32, its depth along the optical axis
        (the camera's z, the z_cam of lift-splat's d K^-1 [u, v, 1]; inf for the sky), and
        "ground" (H, W) int8, the `Ground` class where it sees the ground, -1 where it sees sky
        or a box. The image and label bytes are the same with or without it."""
        h, w = self.shape
        look, pre = self._weather_arrays(world.weather)
        ex, ey = (float(v) for v in world.ego.position)
        heading = float(world.ego.heading)
        c, s = np.cos(heading), np.sin(heading)
        c32, s32 = np.float32(c), np.float32(s)
        sun_e = np.array([look.sun[0] * c + look.sun[1] * s, -look.sun[0] * s + look.sun[1] * c, look.sun[2]],
                         np.float32)
        sc = look.sun_colour[:, None]
        cos_sun = self.rays @ sun_e  # (N,)
        halo = np.exp((cos_sun - 1) * np.float32(6.0)) * np.float32(look.glow)  # sun halo, sky and haze
        n = self.n_sky
        img = np.empty((3, h * w), np.float32)
        grain_tex, smooth, smooth_u8 = textures()
        # Sky: gradient with haze, sun halo and disc, clouds.
        sky = img[:, :n]
        np.multiply(sc, halo[:n] + pre["sky_disc"] * (cos_sun[:n] > 0.99985), out=sky)
        sky += pre["sky"]
        if look.cloud > 0.0 and self.n_cloud:
            nc = self.n_cloud
            drift = getattr(world, "time", 0.0) * 0.05
            i = (self.c_px * c32 - self.c_py * s32 + np.float32((ex / 60.0 + drift) * 4)).astype(np.int64) & 1023
            j = (self.c_px * s32 + self.c_py * c32 + np.float32(ey / 60.0 * 4)).astype(np.int64) & 1023
            q = smooth_u8[(j << 10) | i].astype(np.intp)
            cov = pre["cloud_cover"][q] * self.c_fade
            cs = sky[:, :nc]
            cs += (np.take(pre["cloud_shade"], q, axis=1) - cs) * cov
        # Ground.
        g = img[:, n:]
        wx = self.g_x * c32 - self.g_y * s32 + np.float32(ex)
        wy = self.g_x * s32 + self.g_y * c32 + np.float32(ey)
        gr = self.ground
        row, col = gr.pixel_of(wx, wy)
        cls = gr.lookup(row, col).astype(np.intp)
        bright = grain_tex[((row & 255) << 8) | (col & 255)] * look.grain[cls]
        bright += np.float32(1.0)
        offroad = np.nonzero(cls == Ground.OFFROAD)[0]
        if len(offroad):
            ro, co = row[offroad], col[offroad]
            bright[offroad] += np.float32(0.35) * (smooth[(((ro >> 2) & 1023) << 10) | ((co >> 2) & 1023)] -
                                                   np.float32(0.5))
        np.multiply(np.take(pre["palette"], cls, axis=1), bright, out=g)
        if buffers is not None:
            depth = np.full(h * w, np.inf, np.float32)
            depth[n:] = self.g_t * self.rays[n:, 0]  # unit ray: its forward part is z_cam per metre
            ground = np.full(h * w, -1, np.int8)
            ground[n:] = cls
        boxes = self._boxes(world, c, s, ex, ey, heading)
        if boxes is not None and pre["shadow"] is not None:
            shade = self._shadows(boxes, sun_e)
            if len(shade):
                g[:, shade] = np.take(pre["shadow"], cls[shade], axis=1) * bright[shade]
        if look.wet > 0:
            puddle = pre["puddle"][smooth_u8[((row & 1023) << 10) | (col & 1023)].astype(np.intp)]
            refl = WETTABLE[cls] * (pre["refl_a"] + pre["refl_b"] * puddle)
            mirror = np.array([sun_e[0], sun_e[1], -sun_e[2]], np.float32)
            ms = self.rays[n:] @ mirror - np.float32(1)
            glint = np.exp(ms * np.float32(6.0)) * np.float32(look.glow * 1.5)
            if look.disc > 0:
                glint += np.exp(ms * np.float32(400.0)) * np.float32(look.disc * 0.6)
            g *= 1 - refl
            g += (pre["refl_sky"] + sc * glint) * refl
        g *= pre["keep"]
        g += pre["fog_h"]
        g += sc * (pre["fog"] * halo[n:])
        # Objects.
        label = np.zeros(h * w, np.int32) if labels else None
        hits = self._objects(boxes, img, label, look, sun_e, halo)
        if buffers is not None:
            if hits is not None:
                pixels, t = hits
                depth[pixels] = t * self.rays[pixels, 0]
                ground[pixels] = -1
            buffers["depth"], buffers["ground"] = depth.reshape(h, w), ground.reshape(h, w)
        # Rain and sensor noise (deterministic from the world's seed and tick).
        ticks = getattr(world, "ticks", None)
        ticks = int(round(getattr(world, "time", 0.0) * 1000)) if ticks is None else int(ticks)
        rng = np.random.default_rng([int(getattr(world, "seed", 0)) & 0xFFFFFFFF, ticks & 0xFFFFFFFF])
        if look.rain > 0:
            self._rain(img, look, rng)
        oy, ox = rng.integers(0, 16, size=2)
        img = img.reshape(3, h, w)
        img += pre["noise"][:, oy:oy + h, ox:ox + w]
        np.clip(img, 0.0, 1.0, out=img)
        img *= np.float32(255.0)
        out = np.ascontiguousarray(img.astype(np.uint8).transpose(1, 2, 0))
        if labels:
            return out, label.reshape(h, w)
        return out

    def _rain(self, img: np.ndarray, look: Look, rng: np.random.Generator) -> None:
        """Thin bright streaks, slanted, a tenth of the image high (img is (3, N) planar)."""
        h, w = self.shape
        n = int(look.rain * h * w / 200)
        if n == 0:
            return
        length = max(2, h // 10)
        y0 = rng.integers(-length, h, n)
        x0 = rng.integers(0, w - 1 - int(length * 0.18), n)
        k = np.arange(length)
        ys = y0[:, None] + k[None, :]
        idx = ys * w + x0[:, None] + (k * 0.18).astype(np.int64)[None, :]
        alpha = np.broadcast_to(rng.uniform(0.05, 0.2, n).astype(np.float32)[:, None], idx.shape)
        ok = (ys >= 0) & (ys < h)
        idx, alpha = idx[ok], alpha[ok]
        streak = (np.float32(0.55) + look.ambient * np.float32(0.5))[:, None]
        px = img[:, idx]
        img[:, idx] = px + (streak - px) * alpha

    # ------------------------------------------------------------ boxes
    def _gather(self, world, ex: float, ey: float) -> dict[str, np.ndarray] | None:
        """Every box near enough: position (M, 2), yaw, half sizes, z range, kind, label, colour, state."""
        rows = []  # x, y, yaw, hx, hy, z0, z1, kind, label, r, g, b, extra
        lim2 = (VIEW_DISTANCE + 5.0) ** 2
        for car in world.cars:
            x, y = car.position
            if (x - ex) ** 2 + (y - ey) ** 2 > lim2:
                continue
            r, g, b = car.color
            for bx, by, hx, hy, z0, z1, kind in car_boxes(car.position, car.heading, car.LENGTH, car.WIDTH):
                rows.append((bx, by, car.heading, hx, hy, z0, z1, kind, car.id, r / 255, g / 255, b / 255, 0))
        for p in world.crowd.people:
            x, y = p.position
            if (x - ex) ** 2 + (y - ey) ** 2 > lim2:
                continue
            rows.append((x, y, 0.0, PEDESTRIAN_SIZE[0] / 2, PEDESTRIAN_SIZE[1] / 2, 0.0, PEDESTRIAN_SIZE[2], KIND_PEDESTRIAN,
                         LABEL_PEDESTRIAN + p.id, 0, 0, 0, p.id))
        for i, o in enumerate(getattr(world, "obstacles", ())):
            x, y = o.position
            if (x - ex) ** 2 + (y - ey) ** 2 > lim2:
                continue
            if o.kind == "barrier":
                rows.append((x, y, o.heading, o.length / 2, o.width / 2, 0.0, BARRIER_HEIGHT, KIND_BARRIER,
                             LABEL_OBSTACLE + i, 0.9, 0.4, 0.05, 0))
            else:
                for bx, by, hx, hy, z0, z1, kind in car_boxes(o.position, o.heading, o.length, o.width):
                    rows.append((bx, by, o.heading, hx, hy, z0, z1, kind, LABEL_OBSTACLE + i, 0.45, 0.47, 0.50, 0))
        L = self._lights
        if len(L["pos"]):
            d2 = ((L["pos"] - (ex, ey)) ** 2).sum(axis=1)
            signals = getattr(world, "signals", None)
            for k in np.nonzero(d2 < lim2)[0]:
                j, nb, (x, y), yaw = self.light_poses[k]
                state = signals.state(j, nb) if signals is not None else None
                code = LIGHT_STATE.get(state, -1)
                hp, hh = L["pole"], L["head"]
                code_k = LABEL_TRAFFIC_LIGHT + int(k)
                rows.append((x, y, yaw, hp[0], hp[1], hp[2], hp[3], KIND_POLE, code_k, 0.28, 0.28, 0.30, 0))
                rows.append((x, y, yaw, hh[0], hh[1], hh[2], hh[3], KIND_HEAD, code_k, 0.12, 0.12, 0.11, code))
        if not rows:
            return None
        a = np.array(rows, np.float64)
        return {"x": a[:, 0], "y": a[:, 1], "yaw": a[:, 2], "hx": a[:, 3], "hy": a[:, 4], "z0": a[:, 5],
                "z1": a[:, 6], "kind": a[:, 7].astype(np.int64), "label": a[:, 8].astype(np.int64),
                "colour": a[:, 9:12].astype(np.float32), "extra": a[:, 12].astype(np.int64)}

    def _boxes(self, world, c: float, s: float, ex: float, ey: float, heading: float) -> dict | None:
        """The boxes near enough, in the ego frame: centre bx, by, yaw (cos, sin), half sizes, z range."""
        b = self._gather(world, ex, ey)
        if b is None:
            return None
        rx, ry = b["x"] - ex, b["y"] - ey
        b["bx"], b["by"] = rx * c + ry * s, -rx * s + ry * c
        yaw = b["yaw"] - heading
        b["cos"], b["sin"] = np.cos(yaw), np.sin(yaw)
        return b

    def _screen_bounds(self, X, Y, Z, pairs) -> tuple[np.ndarray, ...]:
        """Pixel windows (c0, c1, r0, r1, ok) of convex point sets (m, P) in the camera frame: the
        points before the near plane and where the segments `pairs` cross it bound the visible part."""
        h, w = self.shape
        e0, e1 = pairs
        za, zb = Z[:, e0], Z[:, e1]
        near = NEAR
        cross = (za - near) * (zb - near) < 0
        f = np.where(cross, (near - za) / np.where(cross, zb - za, 1.0), 0.0)
        allx = np.concatenate([X, X[:, e0] + f * (X[:, e1] - X[:, e0])], axis=1)
        ally = np.concatenate([Y, Y[:, e0] + f * (Y[:, e1] - Y[:, e0])], axis=1)
        zz = np.concatenate([np.maximum(Z, near), np.full(cross.shape, near)], axis=1)
        valid = np.concatenate([Z >= near, cross], axis=1)
        K = self.K
        u = K[0, 0] * allx / zz + K[0, 2]
        v = K[1, 1] * ally / zz + K[1, 2]
        big = 1e9
        c0 = np.clip(np.floor(np.where(valid, u, big).min(axis=1) - 0.5), 0, w).astype(np.int64)
        c1 = np.clip(np.ceil(np.where(valid, u, -big).max(axis=1) - 0.5) + 1, 0, w).astype(np.int64)
        r0 = np.clip(np.floor(np.where(valid, v, big).min(axis=1) - 0.5), 0, h).astype(np.int64)
        r1 = np.clip(np.ceil(np.where(valid, v, -big).max(axis=1) - 0.5) + 1, 0, h).astype(np.int64)
        ok = valid.any(axis=1) & (c1 > c0) & (r1 > r0)
        return c0, c1, r0, r1, ok

    def _windows(self, c0, c1, r0, r1, ok) -> tuple[np.ndarray, np.ndarray]:
        """(box index, flat pixel index) of every pixel of every box's window."""
        w = self.shape[1]
        bw = c1 - c0
        size = np.where(ok, bw * (r1 - r0), 0)
        obj = np.repeat(np.arange(len(size)), size)
        start = np.cumsum(size) - size
        k = np.arange(int(size.sum())) - start[obj]
        return obj, (r0[obj] + k // bw[obj]) * w + c0[obj] + k % bw[obj]

    @staticmethod
    def _corners(bx, by, cy_, sy_, hx, hy, z0, z1) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(m, 8) ego-frame corners of boxes: 0-3 at the bottom, 4-7 above them."""
        sx = np.array([1, 1, -1, -1, 1, 1, -1, -1], np.float64)
        sy = np.array([1, -1, -1, 1, 1, -1, -1, 1], np.float64)
        top = np.array([0, 0, 0, 0, 1, 1, 1, 1], bool)
        lx, ly = sx[None] * hx[:, None], sy[None] * hy[:, None]
        px = bx[:, None] + lx * cy_[:, None] - ly * sy_[:, None]
        py = by[:, None] + lx * sy_[:, None] + ly * cy_[:, None]
        pz = np.where(top[None], z1[:, None], z0[:, None])
        return px, py, pz

    def _shadows(self, b: dict, sun_e: np.ndarray) -> np.ndarray:
        """Ground pixels (indices into the ground part) from which the sun is hidden by a box."""
        cam = self.cam
        n = self.n_sky
        sx, sy, sz = (float(v) for v in sun_e)
        px, py, pz = self._corners(b["bx"], b["by"], b["cos"], b["sin"], b["hx"], b["hy"], b["z0"], b["z1"])
        # The shadow prism on the ground: footprint and the top corners cast along -sun.
        gx = np.concatenate([px[:, :4], px[:, 4:] - pz[:, 4:] * sx / sz], axis=1)
        gy = np.concatenate([py[:, :4], py[:, 4:] - pz[:, 4:] * sy / sz], axis=1)
        near = (np.hypot(gx - cam[0], gy - cam[1]).min(axis=1) < VIEW_DISTANCE) & ((gx > cam[0]).any(axis=1))
        if not near.any():
            return np.zeros(0, np.int64)
        sel = np.nonzero(near)[0]
        X, Y, Z = -(gy[sel] - cam[1]), np.full((len(sel), 8), cam[2]), gx[sel] - cam[0]
        c0, c1, r0, r1, ok = self._screen_bounds(X, Y, Z, CORNER_PAIRS)
        r0 = np.maximum(r0, n // self.shape[1])  # ground rows only
        ok &= r1 > r0
        if not ok.any():
            return np.zeros(0, np.int64)
        obj, pix = self._windows(c0, c1, r0, r1, ok)
        gi = pix - n
        keep = gi >= 0
        obj, gi = obj[keep], gi[keep]
        bi = sel[obj]
        co, so = b["cos"][bi].astype(np.float32), b["sin"][bi].astype(np.float32)
        rx = self.g_x[gi] - b["bx"][bi].astype(np.float32)
        ry = self.g_y[gi] - b["by"][bi].astype(np.float32)
        ox, oy = co * rx + so * ry, -so * rx + co * ry
        dx, dy = co * np.float32(sx) + so * np.float32(sy), -so * np.float32(sx) + co * np.float32(sy)
        tiny = np.float32(1e-9)
        ix = 1 / np.where(np.abs(dx) < tiny, tiny, dx)
        iy = 1 / np.where(np.abs(dy) < tiny, tiny, dy)
        hxo, hyo = b["hx"][bi].astype(np.float32), b["hy"][bi].astype(np.float32)
        tx1, tx2 = (-hxo - ox) * ix, (hxo - ox) * ix
        ty1, ty2 = (-hyo - oy) * iy, (hyo - oy) * iy
        inv_z = np.float32(1 / sz)
        tz1, tz2 = b["z0"][bi].astype(np.float32) * inv_z, b["z1"][bi].astype(np.float32) * inv_z
        tnear = np.maximum(np.maximum(np.minimum(tx1, tx2), np.minimum(ty1, ty2)), tz1)
        tfar = np.minimum(np.minimum(np.maximum(tx1, tx2), np.maximum(ty1, ty2)), tz2)
        return gi[(tnear <= tfar) & (tfar > 0)]

    def _objects(self, b, img, label, look, sun_e, halo) -> tuple[np.ndarray, np.ndarray] | None:
        """Draw the boxes' nearest hits; returns (pixel, distance along its unit ray) of each, or None."""
        if b is None:
            return None
        cam = self.cam
        bx, by, cy_, sy_ = b["bx"], b["by"], b["cos"], b["sin"]
        hx, hy, z0, z1 = b["hx"], b["hy"], b["z0"], b["z1"]
        reach = np.hypot(hx, hy)
        keep = (bx + reach > cam[0]) & (np.hypot(bx - cam[0], by - cam[1]) < VIEW_DISTANCE + reach)
        if not keep.any():
            return None
        sel = np.nonzero(keep)[0]
        bx, by, cy_, sy_, hx, hy, z0, z1 = (v[sel] for v in (bx, by, cy_, sy_, hx, hy, z0, z1))
        # Corners in the camera frame (x right = -y_ego, y down = -z_ego, z forward = x_ego).
        px, py, pz = self._corners(bx, by, cy_, sy_, hx, hy, z0, z1)
        X, Y, Z = -(py - cam[1]), -(pz - cam[2]), px - cam[0]  # (m, 8)
        c0, c1, r0, r1, ok = self._screen_bounds(X, Y, Z, BOX_EDGES)
        if not ok.any():
            return None
        obj, pix = self._windows(c0, c1, r0, r1, ok)
        near = NEAR
        # Slab test in each box's frame.
        d = np.take(self.rays, pix, axis=0)
        co, so = cy_[obj].astype(np.float32), sy_[obj].astype(np.float32)
        dx = co * d[:, 0] + so * d[:, 1]
        dy = -so * d[:, 0] + co * d[:, 1]
        dz = d[:, 2]
        ox_all = (cam[0] - bx) * cy_ + (cam[1] - by) * sy_
        oy_all = -(cam[0] - bx) * sy_ + (cam[1] - by) * cy_
        ox, oy = ox_all[obj].astype(np.float32), oy_all[obj].astype(np.float32)
        oz = np.float32(cam[2])
        tiny = np.float32(1e-9)
        with np.errstate(divide="ignore", invalid="ignore"):
            ix = 1 / np.where(np.abs(dx) < tiny, tiny, dx)
            iy = 1 / np.where(np.abs(dy) < tiny, tiny, dy)
            iz = 1 / np.where(np.abs(dz) < tiny, tiny, dz)
            hxo, hyo = hx[obj].astype(np.float32), hy[obj].astype(np.float32)
            tx1, tx2 = (-hxo - ox) * ix, (hxo - ox) * ix
            ty1, ty2 = (-hyo - oy) * iy, (hyo - oy) * iy
            tz1, tz2 = (z0[obj].astype(np.float32) - oz) * iz, (z1[obj].astype(np.float32) - oz) * iz
        nx, ny, nz = np.minimum(tx1, tx2), np.minimum(ty1, ty2), np.minimum(tz1, tz2)
        tnear = np.maximum(np.maximum(nx, ny), nz)
        tfar = np.minimum(np.minimum(np.maximum(tx1, tx2), np.maximum(ty1, ty2)), np.maximum(tz1, tz2))
        hit = (tnear <= tfar) & (tnear > near)
        if not hit.any():
            return None
        hi = np.nonzero(hit)[0]
        t = tnear[hi]
        p = pix[hi]
        order = np.lexsort((t, p))
        first = np.ones(len(order), bool)
        first[1:] = p[order][1:] != p[order][:-1]
        win = hi[order[first]]
        t = tnear[win]
        p = pix[win]
        o = obj[win]
        # Face hit: the axis whose entry time is the latest.
        axis = np.where(nx[win] >= ny[win], np.where(nx[win] >= nz[win], 0, 2), np.where(ny[win] >= nz[win], 1, 2))
        lxh = ox[win] + t * dx[win]
        lyh = oy[win] + t * dy[win]
        lzh = oz + t * dz[win]
        sgn = np.where(axis == 0, -np.sign(dx[win]), np.where(axis == 1, -np.sign(dy[win]), -np.sign(dz[win])))
        # Face normal in the ego frame.
        cyo, syo = cy_[o].astype(np.float32), sy_[o].astype(np.float32)
        nxe = np.where(axis == 0, cyo, np.where(axis == 1, -syo, 0.0)) * sgn
        nye = np.where(axis == 0, syo, np.where(axis == 1, cyo, 0.0)) * sgn
        nze = np.where(axis == 2, sgn, 0.0)
        lam = np.maximum(nxe * sun_e[0] + nye * sun_e[1] + nze * sun_e[2], 0.0).astype(np.float32)
        amb = np.where(axis == 2, 1.0, 0.8).astype(np.float32)
        light = look.ambient * amb[:, None] + look.direct * lam[:, None]
        kind = b["kind"][sel][o]
        base = np.take(b["colour"], sel[o], axis=0) * np.float32(0.85)
        emit = np.zeros_like(base)
        hxw, hyw = hx[o].astype(np.float32), hy[o].astype(np.float32)
        z0w = z0[o].astype(np.float32)
        self._texture(kind, b["extra"][sel][o], axis, sgn, lxh, lyh, lzh - z0w, hxw, hyw, base, emit, look, light)
        colour = base * light + emit
        fog = (1 - np.exp(-look.beta * t))[:, None]
        haze = look.horizon + halo[p][:, None] * look.sun_colour
        img[:, p] = (colour * (1 - fog) + haze * fog).T
        if label is not None:
            label[p] = b["label"][sel][o]
        return p, t

    def _texture(self, kind, extra, axis, sgn, lx, ly, lz, hx, hy, base, emit, look, light) -> None:
        """Windows, lights, wheels on cars; clothes on pedestrians; lamps on light heads; stripes."""
        car = kind == KIND_CAR
        side = axis == 1
        ends = axis == 0
        if car.any():
            wheel = car & side & (lz < 0.62) & ((np.abs(lx - (hx - 1.0)) < 0.36) | (np.abs(lx + (hx - 1.0)) < 0.36))
            base[wheel] = (0.04, 0.04, 0.04)
            sill = car & (side | ends) & (lz < 0.25) & ~wheel
            base[sill] *= 0.45
            lamp = car & ends & (lz > 0.55) & (lz < 0.8) & (np.abs(ly) > hy - 0.42) & (np.abs(ly) < hy - 0.06)
            back = lamp & (sgn < 0)
            front = lamp & (sgn > 0)
            base[back] = (0.5, 0.03, 0.03)
            emit[back] = (0.25, 0.0, 0.0)
            base[front] = (0.85, 0.85, 0.78)
            emit[front] = (0.2, 0.2, 0.18)
        cab = kind == KIND_CABIN
        if cab.any():
            # Glass all round below the roof, between pillars 0.12 m wide.
            glass = cab & (side | ends) & (lz > 0.05) & (lz < 0.5) & np.where(side, np.abs(lx) < hx - 0.12,
                                                                              np.abs(ly) < hy - 0.12)
            base[glass] = (0.07, 0.09, 0.12)
            emit[glass] = 0.22 * look.horizon * (0.6 + 0.8 * lz[glass, None])
        ped = kind == KIND_PEDESTRIAN
        if ped.any():
            pid = extra[ped]
            z = lz[ped]
            col = np.where((z < 0.85)[:, None], TROUSERS[pid % len(TROUSERS)],
                           np.where((z < 1.52)[:, None], SHIRTS[pid % len(SHIRTS)], SKIN[(pid // 3) % len(SKIN)]))
            hair = (z > 1.72)
            col[hair] = (0.08, 0.06, 0.05)
            base[ped] = col
        bar = kind == KIND_BARRIER
        if bar.any():
            stripe = (np.floor((ly[bar] + lz[bar] + 5.0) / 0.35).astype(np.int64) % 2) == 0
            base[np.nonzero(bar)[0][stripe]] = (0.9, 0.9, 0.88)
        head = (kind == KIND_HEAD)
        if head.any():
            face = head & ends & (sgn > 0)  # the face towards the approaching traffic
            if face.any():
                fi = np.nonzero(face)[0]
                zc = HEAD_SIZE[2] / 2
                slot = np.clip(np.round((zc - lz[fi]) / LAMP_SPACING).astype(np.int64) + 1, 0, 2)  # 0 top
                dzl = lz[fi] - (zc - (slot - 1) * LAMP_SPACING)
                inside = ly[fi] ** 2 + dzl ** 2 < LAMP_RADIUS ** 2
                fi, slot = fi[inside], slot[inside]
                on = extra[fi] == slot
                base[fi] = 0.0
                emit[fi] = np.where(on[:, None], LAMP_ON[slot], LAMP_OFF[slot])
