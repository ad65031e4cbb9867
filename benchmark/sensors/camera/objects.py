"""The boxes drawn into the image: each box intersected (slab test) with the rays of its screen
bounds only, the nearest hit per pixel kept (a z-buffer), its face lit by its orientation to the
sun, its details painted (`shading.paint_details`) and fogged with its distance."""

from __future__ import annotations

import numpy as np

from benchmark.sensors.camera.atmosphere import FrameLight
from benchmark.sensors.camera.rays import PixelRays
from benchmark.sensors.camera.scene import BOX_EDGES, NEAR, VIEW_DISTANCE, box_corners
from benchmark.sensors.camera.shading import paint_details


class ObjectPainter:
    """Draws the boxes of `Actors.boxes` through the pixel rays `rays`."""

    def __init__(self, rays: PixelRays) -> None:
        self.rays = rays

    def draw(self, b: dict | None, img: np.ndarray, label: np.ndarray | None, light: FrameLight
             ) -> tuple[np.ndarray, np.ndarray] | None:
        """Draw the boxes' nearest hits into the planar `img` (3, N) and their codes into `label`
        (N,) if given; returns (pixel, distance along its unit ray) of each hit, or None."""
        if b is None:
            return None
        r = self.rays
        cam = r.cam
        bx, by, cy_, sy_ = b["bx"], b["by"], b["cos"], b["sin"]
        hx, hy, z0, z1 = b["hx"], b["hy"], b["z0"], b["z1"]
        reach = np.hypot(hx, hy)
        keep = (bx + reach > cam[0]) & (np.hypot(bx - cam[0], by - cam[1]) < VIEW_DISTANCE + reach)
        if not keep.any():
            return None
        sel = np.nonzero(keep)[0]
        bx, by, cy_, sy_, hx, hy, z0, z1 = (v[sel] for v in (bx, by, cy_, sy_, hx, hy, z0, z1))
        # Corners in the camera frame (x right = -y_ego, y down = -z_ego, z forward = x_ego).
        px, py, pz = box_corners(bx, by, cy_, sy_, hx, hy, z0, z1)
        X, Y, Z = -(py - cam[1]), -(pz - cam[2]), px - cam[0]  # (m, 8)
        c0, c1, r0, r1, ok = r.screen_bounds(X, Y, Z, BOX_EDGES)
        if not ok.any():
            return None
        obj, pix = r.windows(c0, c1, r0, r1, ok)
        near = NEAR
        # Slab test in each box's frame.
        d = np.take(r.rays, pix, axis=0)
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
        look, sun_e = light.look, light.sun
        cyo, syo = cy_[o].astype(np.float32), sy_[o].astype(np.float32)
        nxe = np.where(axis == 0, cyo, np.where(axis == 1, -syo, 0.0)) * sgn
        nye = np.where(axis == 0, syo, np.where(axis == 1, cyo, 0.0)) * sgn
        nze = np.where(axis == 2, sgn, 0.0)
        lam = np.maximum(nxe * sun_e[0] + nye * sun_e[1] + nze * sun_e[2], 0.0).astype(np.float32)
        amb = np.where(axis == 2, 1.0, 0.8).astype(np.float32)
        shade = look.ambient * amb[:, None] + look.direct * lam[:, None]
        kind = b["kind"][sel][o]
        base = np.take(b["colour"], sel[o], axis=0) * np.float32(0.85)
        emit = np.zeros_like(base)
        hxw, hyw = hx[o].astype(np.float32), hy[o].astype(np.float32)
        z0w = z0[o].astype(np.float32)
        paint_details(kind, b["extra"][sel][o], axis, sgn, lxh, lyh, lzh - z0w, hxw, hyw, base, emit, look)
        colour = base * shade + emit
        fog = (1 - np.exp(-look.beta * t))[:, None]
        haze = look.horizon + light.halo[p][:, None] * look.sun_colour
        img[:, p] = (colour * (1 - fog) + haze * fog).T
        if label is not None:
            label[p] = b["label"][sel][o]
        return p, t
