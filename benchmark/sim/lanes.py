"""A polyline lane for highway-env's road network.

highway-env's own `PolyLane` projects points with a Python loop over samples; town roads,
junction turns and roundabout rings are all polylines here, so this lane keeps cumulative
arc lengths and projects with one vectorised numpy pass. Coordinates are mathematical
(x east, y north, heading counter-clockwise), so highway-env's positive lateral is to the left.
"""

from __future__ import annotations

import bisect

import numpy as np
from highway_env.road.lane import AbstractLane, LineType


class PolylineLane(AbstractLane):
    """A lane along a polyline centreline of constant width."""

    def __init__(self, points: np.ndarray, width: float, speed_limit: float,
                 line_types: tuple[int, int] = (LineType.STRIPED, LineType.STRIPED),
                 priority: int = 0, forbidden: bool = False) -> None:
        pts = np.asarray(points, dtype=np.float64)
        seg = np.diff(pts, axis=0)  # (N-1, 2)
        seg_len = np.linalg.norm(seg, axis=1)
        keep = np.concatenate([[True], seg_len > 1e-6])
        self.points = pts[keep]
        seg = np.diff(self.points, axis=0)
        self.seg_len = np.linalg.norm(seg, axis=1)  # (N-1,)
        self.seg_dir = seg / self.seg_len[:, None]  # (N-1, 2)
        self.cum = np.concatenate([[0.0], np.cumsum(self.seg_len)])  # (N,)
        self.seg_heading = np.arctan2(self.seg_dir[:, 1], self.seg_dir[:, 0])
        self.length = float(self.cum[-1])
        self._cum_list = self.cum.tolist()
        self._dir_list = self.seg_dir.tolist()
        self._pts_list = self.points.tolist()
        self._heading_list = self.seg_heading.tolist()
        self.width = width
        self.speed_limit = speed_limit
        self.line_types = list(line_types)
        self.priority = priority
        self.forbidden = forbidden

    def _segment(self, s: np.ndarray) -> np.ndarray:
        i = np.searchsorted(self.cum, s, side="right") - 1
        return np.minimum(np.maximum(i, 0), len(self.seg_len) - 1)

    def _segment_of(self, s: float) -> int:
        """Scalar `_segment`, without numpy's per-call overhead (hot in the drivers)."""
        return min(max(bisect.bisect_right(self._cum_list, s) - 1, 0), len(self.seg_len) - 1)

    def positions(self, s: np.ndarray, lateral: float = 0.0) -> np.ndarray:
        """Centreline points at arc lengths `s` (extrapolated linearly past both ends)."""
        s = np.asarray(s, dtype=np.float64)
        i = self._segment(s)
        d = self.seg_dir[i]  # (K, 2)
        base = self.points[i] + d * (s - self.cum[i])[..., None]
        if lateral:
            base = base + lateral * np.stack([-d[..., 1], d[..., 0]], axis=-1)
        return base

    def position(self, longitudinal: float, lateral: float) -> np.ndarray:
        i = self._segment_of(longitudinal)
        dx, dy = self._dir_list[i]
        t = longitudinal - self._cum_list[i]
        x, y = self._pts_list[i]
        return np.array([x + dx * t - lateral * dy, y + dy * t + lateral * dx])

    def heading_at(self, longitudinal: float) -> float:
        return self._heading_list[self._segment_of(longitudinal)]

    def width_at(self, longitudinal: float) -> float:
        return self.width

    def local_coordinates(self, position: np.ndarray) -> tuple[float, float]:
        rel = np.asarray(position, dtype=np.float64) - self.points[:-1]  # (N-1, 2)
        along = np.einsum("ij,ij->i", rel, self.seg_dir)  # (N-1,)
        t = np.clip(along, 0.0, self.seg_len)
        cross = self.seg_dir[:, 0] * rel[:, 1] - self.seg_dir[:, 1] * rel[:, 0]
        dist2 = (along - t) ** 2 + cross**2
        i = int(np.argmin(dist2))
        # Past either end, extrapolate along the end segment so `s` keeps growing.
        if i == len(self.seg_len) - 1 and along[i] > self.seg_len[i]:
            return float(self.cum[i] + along[i]), float(cross[i])
        if i == 0 and along[0] < 0:
            return float(along[0]), float(cross[0])
        return float(self.cum[i] + t[i]), float(cross[i])

    def project(self, position: np.ndarray, s_lo: float, s_hi: float) -> tuple[float, float]:
        """(s, distance) of the nearest point with s in [s_lo, s_hi]: progress along a route that
        may pass the same place twice."""
        lo = max(int(np.searchsorted(self.cum, s_lo)) - 1, 0)
        hi = min(int(np.searchsorted(self.cum, s_hi)) + 1, len(self.seg_len))
        rel = np.asarray(position, dtype=np.float64) - self.points[lo:hi]
        along = np.clip(np.einsum("ij,ij->i", rel, self.seg_dir[lo:hi]), 0.0, self.seg_len[lo:hi])
        dist2 = ((rel - along[:, None] * self.seg_dir[lo:hi]) ** 2).sum(axis=1)
        i = int(np.argmin(dist2))
        return float(self.cum[lo + i] + along[i]), float(np.sqrt(dist2[i]))

    def to_config(self) -> dict:
        return {"class_name": "PolylineLane", "config": {"points": self.points.tolist(), "width": self.width,
                                                          "speed_limit": self.speed_limit}}


def bezier(p0: np.ndarray, h0: float, p1: np.ndarray, h1: float, step: float = 1.0) -> np.ndarray:
    """A cubic Bezier from pose (p0, h0) to pose (p1, h1): the path of a junction turn."""
    chord = float(np.linalg.norm(p1 - p0))
    k = chord * 0.4
    c0 = p0 + k * np.array([np.cos(h0), np.sin(h0)])
    c1 = p1 - k * np.array([np.cos(h1), np.sin(h1)])
    n = max(4, int(np.ceil(chord * 1.3 / step)))
    t = np.linspace(0.0, 1.0, n)[:, None]
    return (1 - t) ** 3 * p0 + 3 * (1 - t) ** 2 * t * c0 + 3 * (1 - t) * t**2 * c1 + t**3 * p1


def arc(center: np.ndarray, radius: float, a0: float, a1: float, step: float = 1.0) -> np.ndarray:
    """Points on a circle from angle a0 to a1 (counter-clockwise when a1 > a0)."""
    n = max(2, int(np.ceil(abs(a1 - a0) * radius / step)) + 1)
    a = np.linspace(a0, a1, n)
    return center + radius * np.stack([np.cos(a), np.sin(a)], axis=1)


def offset_polyline(points: np.ndarray, lateral: float) -> np.ndarray:
    """Shift a polyline sideways (positive = left), using per-vertex averaged normals."""
    seg = np.diff(points, axis=0)
    seg /= np.linalg.norm(seg, axis=1, keepdims=True)
    tang = np.concatenate([seg[:1], seg[:-1] + seg[1:], seg[-1:]])
    tang /= np.linalg.norm(tang, axis=1, keepdims=True)
    normal = np.stack([-tang[:, 1], tang[:, 0]], axis=1)
    return points + lateral * normal
