"""Planar geometry of the simulator: segment crossings and walls from rooms.

Everything is vectorized over many segments at once, because the detector asks
"does the line of sight cross a wall?" for tens of thousands of (robot, object)
pairs per run.

Examples
--------
>>> import numpy as np
>>> walls = np.array([[0.0, 0.0, 0.0, 2.0]])          # a wall on x = 0
>>> crosses_walls(np.array([[-1.0, 1.0], [1.0, 1.0]]), np.array([[1.0, 1.0], [2.0, 1.0]]), walls)
array([ True, False])
"""
from __future__ import annotations

from collections import defaultdict

import numpy as np

__all__ = ["segments_cross", "crosses_walls", "walls_from_rooms", "rect_contains"]

#: Coordinates are rounded to this many decimals when grouping collinear edges,
#: so that two rooms sharing a boundary at y = 2.3 agree on it being one line.
_DECIMALS = 6
#: Wall pieces shorter than this (metres) are dropped.
_MIN_WALL = 1e-6
#: Pairs of segments are tested in blocks of this many (x number of walls) to
#: bound memory.
_BLOCK = 4096


def _cross(ax, ay, bx, by):
    return ax * by - ay * bx


def segments_cross(p0, p1, q0, q1) -> np.ndarray:
    """Whether segment p0-p1 touches or crosses segment q0-q1, broadcast.

    Touching counts as crossing (a line of sight grazing the end of a wall is
    blocked); collinear segments cross when they overlap.

    Parameters
    ----------
    p0, p1, q0, q1 : array_like, shape (..., 2)
        Segment end points; the leading dimensions broadcast.

    Returns
    -------
    numpy.ndarray of bool

    Examples
    --------
    >>> bool(segments_cross([0, 0], [2, 2], [0, 2], [2, 0]))
    True
    >>> bool(segments_cross([0, 0], [1, 0], [2, 0], [3, 0]))   # collinear, apart
    False
    """
    p0, p1, q0, q1 = (np.asarray(a, dtype=np.float64) for a in (p0, p1, q0, q1))
    rx, ry = p1[..., 0] - p0[..., 0], p1[..., 1] - p0[..., 1]
    sx, sy = q1[..., 0] - q0[..., 0], q1[..., 1] - q0[..., 1]
    d1 = _cross(sx, sy, p0[..., 0] - q0[..., 0], p0[..., 1] - q0[..., 1])
    d2 = _cross(sx, sy, p1[..., 0] - q0[..., 0], p1[..., 1] - q0[..., 1])
    d3 = _cross(rx, ry, q0[..., 0] - p0[..., 0], q0[..., 1] - p0[..., 1])
    d4 = _cross(rx, ry, q1[..., 0] - p0[..., 0], q1[..., 1] - p0[..., 1])
    # The bounding-box test settles the collinear case (all four products 0).
    boxes = (
        (np.minimum(p0[..., 0], p1[..., 0]) <= np.maximum(q0[..., 0], q1[..., 0]))
        & (np.minimum(q0[..., 0], q1[..., 0]) <= np.maximum(p0[..., 0], p1[..., 0]))
        & (np.minimum(p0[..., 1], p1[..., 1]) <= np.maximum(q0[..., 1], q1[..., 1]))
        & (np.minimum(q0[..., 1], q1[..., 1]) <= np.maximum(p0[..., 1], p1[..., 1]))
    )
    return (d1 * d2 <= 0) & (d3 * d4 <= 0) & boxes


def crosses_walls(starts: np.ndarray, ends: np.ndarray, walls: np.ndarray) -> np.ndarray:
    """For each segment starts[i]-ends[i], whether it touches any wall.

    Parameters
    ----------
    starts, ends : numpy.ndarray, shape (M, 2)
    walls : numpy.ndarray, shape (W, 4)
        One wall per row: x0, y0, x1, y1.

    Returns
    -------
    numpy.ndarray of bool, shape (M,)

    Examples
    --------
    >>> import numpy as np
    >>> wall = np.array([[[1.0, -1.0], [1.0, 1.0]]])     # one wall along x = 1
    >>> crosses_walls(np.array([[0.0, 0.0], [0.0, 0.0]]), np.array([[2.0, 0.0], [0.5, 0.0]]), wall).tolist()
    [True, False]
    """
    starts = np.asarray(starts, dtype=np.float64).reshape(-1, 2)
    ends = np.asarray(ends, dtype=np.float64).reshape(-1, 2)
    walls = np.asarray(walls, dtype=np.float64).reshape(-1, 4)
    out = np.zeros(starts.shape[0], dtype=bool)
    if walls.shape[0] == 0 or starts.shape[0] == 0:
        return out
    q0, q1 = walls[None, :, 0:2], walls[None, :, 2:4]
    for lo in range(0, starts.shape[0], _BLOCK):
        hi = min(lo + _BLOCK, starts.shape[0])
        hit = segments_cross(starts[lo:hi, None, :], ends[lo:hi, None, :], q0, q1)
        out[lo:hi] = hit.any(axis=1)
    return out


def _subtract(intervals, holes):
    """Union of ``intervals`` minus the union of ``holes`` (lists of (lo, hi))."""
    merged = []
    for lo, hi in sorted(intervals):
        if merged and lo <= merged[-1][1]:
            merged[-1][1] = max(merged[-1][1], hi)
        else:
            merged.append([lo, hi])
    for hlo, hhi in holes:
        pieces = []
        for lo, hi in merged:
            if hhi <= lo or hlo >= hi:
                pieces.append([lo, hi])
                continue
            if hlo > lo:
                pieces.append([lo, hlo])
            if hhi < hi:
                pieces.append([hhi, hi])
        merged = pieces
    return [(lo, hi) for lo, hi in merged if hi - lo > _MIN_WALL]


def walls_from_rooms(rects: np.ndarray, openings: np.ndarray) -> np.ndarray:
    """Wall segments of a floor plan made of axis-aligned rooms.

    Every room boundary is a wall, a boundary shared by two rooms is one wall,
    and each opening (a door gap, an axis-aligned segment lying on a boundary)
    is cut out of it.

    Parameters
    ----------
    rects : numpy.ndarray, shape (R, 4)
        Rooms as x0, y0, x1, y1 with x0 < x1 and y0 < y1.
    openings : numpy.ndarray, shape (D, 4)
        Door gaps as x0, y0, x1, y1, each horizontal or vertical.

    Returns
    -------
    numpy.ndarray, shape (W, 4)
        Wall segments x0, y0, x1, y1, horizontal ones first.

    Examples
    --------
    >>> rooms = np.array([[0, 0, 2, 2], [2, 0, 4, 2]], dtype=float)
    >>> door = np.array([[2, 0.5, 2, 1.5]])
    >>> walls_from_rooms(rooms, door).tolist()
    [[0.0, 0.0, 4.0, 0.0], [0.0, 2.0, 4.0, 2.0], [0.0, 0.0, 0.0, 2.0], [2.0, 0.0, 2.0, 0.5], [2.0, 1.5, 2.0, 2.0], [4.0, 0.0, 4.0, 2.0]]
    """
    horizontal, vertical = defaultdict(list), defaultdict(list)
    for x0, y0, x1, y1 in np.asarray(rects, dtype=np.float64).reshape(-1, 4):
        horizontal[round(y0, _DECIMALS)].append((x0, x1))
        horizontal[round(y1, _DECIMALS)].append((x0, x1))
        vertical[round(x0, _DECIMALS)].append((y0, y1))
        vertical[round(x1, _DECIMALS)].append((y0, y1))
    h_holes, v_holes = defaultdict(list), defaultdict(list)
    for x0, y0, x1, y1 in np.asarray(openings, dtype=np.float64).reshape(-1, 4):
        if abs(y0 - y1) < _MIN_WALL:
            h_holes[round(y0, _DECIMALS)].append((min(x0, x1), max(x0, x1)))
        else:
            v_holes[round(x0, _DECIMALS)].append((min(y0, y1), max(y0, y1)))
    walls = []
    for y in sorted(horizontal):
        walls += [(lo, y, hi, y) for lo, hi in _subtract(horizontal[y], h_holes.get(y, []))]
    for x in sorted(vertical):
        walls += [(x, lo, x, hi) for lo, hi in _subtract(vertical[x], v_holes.get(x, []))]
    return np.array(walls, dtype=np.float64).reshape(-1, 4)


def rect_contains(rects: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Boolean matrix (points x rects): point inside or on the border of rect.

    Examples
    --------
    >>> rect_contains(np.array([[0, 0, 1, 1.0]]), np.array([[0.5, 0.5], [2, 2]])).ravel().tolist()
    [True, False]
    """
    rects = np.asarray(rects, dtype=np.float64).reshape(-1, 4)
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    x, y = pts[:, 0:1], pts[:, 1:2]
    return (x >= rects[:, 0]) & (x <= rects[:, 2]) & (y >= rects[:, 1]) & (y <= rects[:, 3])
