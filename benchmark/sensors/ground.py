"""A top-down class raster of a town's ground, shared by the camera and the BEV labels.

The ground of a town is drawn once per process (`ground_of(road_map)`, cached per road map) with
PIL's C rasteriser into a uint8 raster of `Ground` classes at `RESOLUTION` m per pixel. Most of a
town is grass between the streets, so the raster is stored as 256 x 256 pixel tiles and only the
tiles that hold something other than off-road are kept: memory follows the road area, not the
town's bounding box: at 0.1 m Town01 10 MB, Town02 5, Town03 21, Town04 16, Town05 16 and Town06
(1.5 x 0.6 km, 99 Mpx dense) 23 MB; a town builds in under 0.5 s.

What is drawn, bottom to top: the kerb strip (`SHOULDER` m beside the outer lanes, where parked
cars stand), the junction boxes (the polygon through the road edges of a junction's arms, so the
interior of signalised and priority junctions is road; a disc for roundabouts, with a grass island),
sidewalks and corners, every lane (roads, junction movements, ring lanes), dashed white lines
between lanes of one direction, a double yellow centre line between opposite directions (no
markings inside junctions), zebra stripes on crosswalks and a white stop line on each arm that has
one.
"""

from __future__ import annotations

from collections import OrderedDict
from dataclasses import dataclass
from enum import IntEnum

import numpy as np
from PIL import Image, ImageDraw

from benchmark.sim.lanes import PolylineLane, offset_polyline
from benchmark.sim.road_map import CROSSWALK_WIDTH, SHOULDER, RoadMap

RESOLUTION = 0.1  # m per pixel
TILE = 256  # pixels per tile side
DASH = (3.0, 5.0)  # lane divider: painted, gap (m)
LINE_WIDTH = 0.15  # painted line width (m)
STOP_LINE_WIDTH = 0.4
ZEBRA = 0.5  # crosswalk stripe and gap width (m)
MARGIN = 10.0  # metres of grass kept around the town


class Ground(IntEnum):
    """Ground classes of the raster (uint8 values)."""

    OFFROAD = 0  # grass, terrain, roundabout islands
    ROAD = 1  # lanes, junction interiors
    KERB = 2  # the shoulder strip between the outer lane and the sidewalk
    SIDEWALK = 3
    LANE_DASHED = 4  # white dashed divider between lanes of one direction
    LANE_CENTRE = 5  # yellow line between opposite directions
    CROSSWALK = 6  # white zebra stripes
    STOP_LINE = 7


DRIVABLE = (Ground.ROAD, Ground.KERB, Ground.LANE_DASHED, Ground.LANE_CENTRE, Ground.CROSSWALK, Ground.STOP_LINE)
MARKINGS = (Ground.LANE_DASHED, Ground.LANE_CENTRE, Ground.CROSSWALK, Ground.STOP_LINE)
N_CLASSES = len(Ground)
# Ground class -> BEV label (bev.py's background 0, road 1, lane marking 2). As in Roach's BEV, the
# road is the driving area (lanes, junction interiors, crosswalks, stop lines); the kerb strip where
# parked cars stand and the sidewalks are background.
BEV_OF_GROUND = np.array([0, 1, 0, 0, 2, 2, 1, 1], np.uint8)


@dataclass
class GroundRaster:
    """The tiled class raster of one town; pixel (row, col) covers x in [x0 + col*res, ...),
    y in (y_top - (row+1)*res, y_top - row*res] (row 0 is the northern edge)."""

    town: str
    resolution: float
    x0: float
    y_top: float
    rows: int
    cols: int
    table: np.ndarray  # (rows / TILE, cols / TILE) int32 index into tiles; 0 is the all-off-road tile
    tiles: np.ndarray  # (T, TILE, TILE) uint8

    def __post_init__(self) -> None:
        self.flat = self.tiles.reshape(-1)
        self.table_flat = self.table.reshape(-1)
        self.tile_cols = self.table.shape[1]

    @property
    def nbytes(self) -> int:
        return int(self.tiles.nbytes + self.table.nbytes)

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        """(x_min, y_min, x_max, y_max) in metres."""
        r = self.resolution
        return self.x0, self.y_top - self.rows * r, self.x0 + self.cols * r, self.y_top

    def pixel_of(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(row, col) of the pixel containing each point (may fall outside the raster)."""
        inv = 1.0 / self.resolution
        col = np.floor((np.asarray(x) - self.x0) * inv).astype(np.int64)
        row = np.floor((self.y_top - np.asarray(y)) * inv).astype(np.int64)
        return row, col

    def lookup(self, row: np.ndarray, col: np.ndarray) -> np.ndarray:
        """Classes at integer pixels; OFFROAD outside the raster."""
        inside = (row >= 0) & (row < self.rows) & (col >= 0) & (col < self.cols)
        row = np.where(inside, row, 0)
        col = np.where(inside, col, 0)
        tile = self.table_flat[(row >> 8) * self.tile_cols + (col >> 8)]
        out = self.flat[(tile.astype(np.int64) << 16) + ((row & 255) << 8) + (col & 255)]
        return np.where(inside, out, np.uint8(Ground.OFFROAD))

    def classes_at(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Ground class (uint8, `Ground` values) at world points (nearest pixel), any array shape."""
        row, col = self.pixel_of(x, y)
        return self.lookup(row, col)

    def bev_classes(self, points: np.ndarray) -> np.ndarray:
        """(..., 2) world points -> uint8 BEV labels (`BEV_OF_GROUND`: background, road, lane marking)."""
        points = np.asarray(points)
        return BEV_OF_GROUND[self.classes_at(points[..., 0], points[..., 1])]

    def crop(self, x_min: float, y_min: float, x_max: float, y_max: float) -> np.ndarray:
        """Dense classes of a world rectangle at the raster's resolution, north up (row 0 = y_max)."""
        r = self.resolution
        xs = x_min + (np.arange(int(round((x_max - x_min) / r))) + 0.5) * r
        ys = y_max - (np.arange(int(round((y_max - y_min) / r))) + 0.5) * r
        return self.classes_at(xs[None, :], ys[:, None])

    def dense(self) -> np.ndarray:
        """The whole raster as one (rows, cols) array (large: for pictures and debugging)."""
        tr, tc = self.table.shape
        full = self.tiles[self.table].transpose(0, 2, 1, 3).reshape(tr * TILE, tc * TILE)
        return full[: self.rows, : self.cols]


_RASTERS: OrderedDict[int, tuple[RoadMap, GroundRaster]] = OrderedDict()  # by road map, most recent last


def ground_of(road_map: RoadMap) -> GroundRaster:
    """The ground raster of a road map, built once per process and road map (a shipped town's or
    a town file's: `road_map_of` gives each one road map object; a hand-made map gets its own)."""
    key = id(road_map)
    if key in _RASTERS and _RASTERS[key][0] is road_map:
        _RASTERS.move_to_end(key)
        return _RASTERS[key][1]
    raster = build_ground(road_map)
    _RASTERS[key] = (road_map, raster)  # the map is kept, so its id is not reused while cached
    while len(_RASTERS) > 8:
        _RASTERS.popitem(last=False)
    return raster


def build_ground(road_map: RoadMap, resolution: float = RESOLUTION) -> GroundRaster:
    """Rasterise a road map (any map, including hand-made test towns)."""
    shapes = _shapes(road_map)
    lo = np.min([s.lo for s in shapes], axis=0) - MARGIN
    hi = np.max([s.hi for s in shapes], axis=0) + MARGIN
    x0, y_top = float(lo[0]), float(hi[1])
    cols = int(np.ceil((hi[0] - lo[0]) / resolution))
    rows = int(np.ceil((hi[1] - lo[1]) / resolution))
    tr, tc = -(-rows // TILE), -(-cols // TILE)
    table = np.zeros((tr, tc), np.int32)
    tiles = [np.zeros((TILE, TILE), np.uint8)]
    band = 8  # tile rows drawn at a time: bounds the memory of the dense strip
    inv = 1.0 / resolution
    for r0 in range(0, tr, band):
        r1 = min(r0 + band, tr)
        top = y_top - r0 * TILE * resolution
        bottom = y_top - r1 * TILE * resolution
        img = Image.new("L", (tc * TILE, (r1 - r0) * TILE), 0)
        draw = ImageDraw.Draw(img)
        for s in shapes:
            if s.hi[1] < bottom or s.lo[1] > top:
                continue
            pix = [((x - x0) * inv, (top - y) * inv) for x, y in s.points]
            if s.kind == "line":
                draw.line(pix, fill=int(s.cls), width=max(1, int(round(s.width * inv))), joint="curve")
            elif s.kind == "polygon":
                draw.polygon(pix, fill=int(s.cls))
            else:  # disc: points = [centre], width = radius
                (cx, cy), rad = pix[0], s.width * inv
                draw.ellipse([cx - rad, cy - rad, cx + rad, cy + rad], fill=int(s.cls))
        arr = np.asarray(img).reshape(r1 - r0, TILE, tc, TILE).transpose(0, 2, 1, 3)
        for i in range(r1 - r0):
            for j in range(tc):
                t = arr[i, j]
                if t.any():
                    table[r0 + i, j] = len(tiles)
                    tiles.append(np.ascontiguousarray(t))
    return GroundRaster(road_map.town.name, resolution, x0, y_top, rows, cols, table, np.stack(tiles))


# ---------------------------------------------------------------- geometry to shapes
@dataclass
class _Shape:
    kind: str  # line, polygon, disc
    points: np.ndarray  # (N, 2) world metres
    cls: Ground
    width: float = 0.0  # line width or disc radius (m)

    def __post_init__(self) -> None:
        self.points = np.asarray(self.points, dtype=np.float64).reshape(-1, 2)
        pad = self.width if self.kind != "polygon" else 0.0
        self.lo = self.points.min(axis=0) - pad
        self.hi = self.points.max(axis=0) + pad


def _trim(points: np.ndarray, s0: float, s1: float) -> np.ndarray | None:
    lane = PolylineLane(points, 1.0, 1.0)
    if s1 - s0 < 0.05:
        return None
    s = np.concatenate([[s0], lane.cum[(lane.cum > s0) & (lane.cum < s1)], [s1]])
    return lane.positions(s)


def _shapes(rm: RoadMap) -> list[_Shape]:
    """Everything to draw, in drawing order."""
    town = rm.town
    w, sw = town.lane_width, town.sidewalk_width
    pos = {n: np.array(j.pos, dtype=float) for n, j in town.junctions.items()}
    boxed = {n for n, j in town.junctions.items() if j.type in ("signalised", "priority", "roundabout")}
    out: list[_Shape] = []
    # Kerb strips: the whole road width plus the shoulders, trimmed at junction boxes.
    for road in town.roads:
        pts = rm.road_centres[road.name]
        arm = rm.arms[road.start][road.end]
        left, right = arm.extent_left, arm.extent_right
        length = PolylineLane(pts, 1.0, 1.0).length
        s0 = rm.junction_radius[road.start] if road.start in boxed else 0.0
        s1 = length - (rm.junction_radius[road.end] if road.end in boxed else 0.0)
        seq = _trim(pts, s0, s1)
        if seq is not None:
            out.append(_Shape("line", offset_polyline(seq, (left - right) / 2), Ground.KERB,
                              left + right + 2 * SHOULDER + 0.4))  # under the sidewalks' inner edge: no gap
    # Junctions: links get a kerb disc so bends have no notch; boxes are road.
    for name, j in town.junctions.items():
        arms = rm.arms[name]
        if not arms:
            continue
        widest = max(max(a.extent_left, a.extent_right) for a in arms.values())
        if j.type == "link":
            out.append(_Shape("disc", [pos[name]], Ground.KERB, widest + SHOULDER))
        elif j.type == "roundabout":
            out.append(_Shape("disc", [pos[name]], Ground.ROAD, j.radius + w / 2 + 0.5))
            r = rm.junction_radius[name]
            for a in arms.values():  # a flared apron from each arm's end to the ring
                lft = np.array([-a.u[1], a.u[0]])
                el, er = a.extent_left + SHOULDER, a.extent_right + SHOULDER
                ring = j.radius + w / 2

                def on_ring(phi, u=a.u):
                    c, s = np.cos(phi), np.sin(phi)
                    return pos[name] + ring * np.array([c * u[0] - s * u[1], s * u[0] + c * u[1]])

                out.append(_Shape("polygon", np.stack([
                    pos[name] + r * a.u - lft * er, pos[name] + r * a.u + lft * el,
                    on_ring(1.6 * np.arctan2(el, ring)), on_ring(-1.6 * np.arctan2(er, ring))]), Ground.ROAD))
        elif j.type in ("signalised", "priority"):
            r = rm.junction_radius[name]
            poly = []
            for nb in sorted(arms, key=lambda n: arms[n].angle):
                a = arms[nb]
                lft = np.array([-a.u[1], a.u[0]])
                poly.append(pos[name] + r * a.u - lft * (a.extent_right + SHOULDER))
                poly.append(pos[name] + r * a.u + lft * (a.extent_left + SHOULDER))
            if len(arms) == 1:
                out.append(_Shape("disc", [pos[name]], Ground.ROAD, widest + SHOULDER))
            elif len(arms) == 2:  # a bend: the box is the union of both arms' ends
                out.append(_Shape("disc", [pos[name]], Ground.ROAD, widest + SHOULDER))
                out.append(_Shape("polygon", np.stack(poly[:2] + [pos[name]]), Ground.ROAD))
                out.append(_Shape("polygon", np.stack(poly[2:] + [pos[name]]), Ground.ROAD))
            else:
                out.append(_Shape("polygon", np.stack(poly), Ground.ROAD))
    for wk in rm.walkways:
        if wk.kind in ("sidewalk", "corner"):
            out.append(_Shape("line", wk.points, Ground.SIDEWALK, sw))
            for end in (wk.points[0], wk.points[-1]):  # round caps close the joints
                out.append(_Shape("disc", [end], Ground.SIDEWALK, sw / 2))
    for index, lane in rm.lanes.items():
        out.append(_Shape("line", lane.points, Ground.ROAD, lane.width))
    for name, j in town.junctions.items():
        if j.type == "roundabout":
            out.append(_Shape("disc", [pos[name]], Ground.KERB, j.radius - w / 2))
            out.append(_Shape("disc", [pos[name]], Ground.OFFROAD, j.radius - w / 2 - 0.5))
    out += _markings(rm)
    # Crosswalks: stripes along the road across its lanes, CROSSWALK_WIDTH long.
    for wk in rm.walkways:
        if wk.kind != "crosswalk" or wk.arm is None:
            continue
        a = rm.arms[wk.junction][wk.arm]
        lft = np.array([-a.u[1], a.u[0]])
        centre = pos[wk.junction] + (rm.junction_radius[wk.junction] - CROSSWALK_WIDTH / 2) * a.u
        along = a.u * (CROSSWALK_WIDTH / 2 - 0.2)
        for lat in np.arange(-a.extent_right + ZEBRA / 2 + 0.1, a.extent_left - 0.1, 2 * ZEBRA):
            c = centre + lft * lat
            half = lft * ZEBRA / 2
            out.append(_Shape("polygon", np.stack([c - along - half, c + along - half, c + along + half,
                                                   c - along + half]), Ground.CROSSWALK))
    for arms in rm.arms.values():
        for a in arms.values():
            if a.stop_line is None:
                continue
            p, q = a.stop_line
            shift = a.u * (STOP_LINE_WIDTH / 2 + 0.1)
            out.append(_Shape("line", np.stack([p + shift, q + shift]), Ground.STOP_LINE, STOP_LINE_WIDTH))
    return out


def _markings(rm: RoadMap) -> list[_Shape]:
    """Dashed dividers and the centre line, on road lanes only (so none inside junctions)."""
    out = []
    for (a, b, i), lane in rm.lanes.items():
        if rm.info[(a, b, i)].kind != "road":
            continue
        n = len(rm.network.graph[a][b])
        if i < n - 1:  # divider on the left edge of lane i
            period = DASH[0] + DASH[1]
            starts = np.arange(DASH[1] / 2, lane.length - DASH[0] / 2, period)
            for s in starts:
                ss = np.linspace(s, min(s + DASH[0], lane.length), 3)
                out.append(_Shape("line", lane.positions(ss, lane.width / 2), Ground.LANE_DASHED, LINE_WIDTH))
            continue
        # Inner lane: a centre line if the road has lanes the other way (drawn by one side only).
        src, dst = a.split(">")[0], b.split("<")[0]
        other = (f"{dst}>{src}", f"{src}<{dst}", 0)
        if other in rm.lanes and src < dst:
            for off in (0.15, -0.15):
                out.append(_Shape("line", offset_polyline(lane.points, lane.width / 2 + off), Ground.LANE_CENTRE,
                                  LINE_WIDTH * 0.8))
    return out
