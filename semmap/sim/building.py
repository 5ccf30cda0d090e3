"""Procedural office buildings: rooms, doors, walls and objects.

A building is a set of axis-aligned rectangular rooms that tile its floor
without overlapping. Every room boundary is a wall except where a door (a gap
in the wall) or an open junction between two corridors is. Objects are points
inside rooms, drawn from the room category's object distribution
(:mod:`semmap.sim.catalogue`); like furniture, they stand along the walls,
and not in front of a door.

Three layouts are generated, all built from corridors with rows of rooms on
their sides:

* ``"linear"`` - one long corridor, rooms on both sides (like COLD Freiburg);
* ``"L"`` - two corridors meeting at a right angle;
* ``"loop"`` - four corridors around a core of rooms (a cycle in the map).

Examples
--------
>>> b = make_building(seed=3, layout="L")
>>> b
Building('L-3', layout='L', rooms=16, doors=15, walls=35, objects=99)
>>> b.category_names[0]
'corridor'
>>> sorted(set(b.room_categories[b.room_categories > 0])) == list(range(1, len(b.category_names)))
True
>>> int(b.room_at([[0.5, 1.0]])[0]) == 0   # the first corridor starts at the origin
True
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Mapping, Sequence

import numpy as np

from ..exceptions import InputError
from .catalogue import CORRIDOR, DEFAULT_CATEGORIES, DEFAULT_OBJECTS, PlaceCategory, check_object_names
from .geometry import rect_contains, walls_from_rooms

__all__ = ["Room", "Door", "Building", "LAYOUTS", "make_building", "default_buildings", "as_rng"]

#: Layout names understood by :func:`make_building`.
LAYOUTS = ("linear", "L", "loop")

#: Room dimensions are multiples of this (metres), so shared walls coincide exactly.
_GRID = 0.1
#: Minimum distance (metres) between a door gap and the corner of its room.
_DOOR_MARGIN = 0.3
#: Objects stand this far (metres, min and max) from a wall of their room.
_WALL_BAND = (0.3, 0.8)
#: Objects are kept this far (metres) from the door of their room.
_DOOR_CLEARANCE = 1.0
_TOL = 1e-9


@dataclass(frozen=True)
class Room:
    """An axis-aligned rectangular room.

    Examples
    --------
    >>> r = Room("kitchen 1", "kitchen", 0.0, 0.0, 3.0, 4.0)
    >>> r.center, r.area
    ((1.5, 2.0), 12.0)
    """

    name: str
    category: str
    x0: float
    y0: float
    x1: float
    y1: float

    def __post_init__(self):
        if not all(math.isfinite(v) for v in (self.x0, self.y0, self.x1, self.y1)):
            raise InputError(f"room {self.name!r}: coordinates must be finite")
        if not (self.x0 < self.x1 and self.y0 < self.y1):
            raise InputError(f"room {self.name!r}: needs x0 < x1 and y0 < y1, got {self.rect}")

    @property
    def rect(self) -> tuple[float, float, float, float]:
        return (self.x0, self.y0, self.x1, self.y1)

    @property
    def center(self) -> tuple[float, float]:
        return ((self.x0 + self.x1) / 2, (self.y0 + self.y1) / 2)

    @property
    def area(self) -> float:
        return (self.x1 - self.x0) * (self.y1 - self.y0)


@dataclass(frozen=True)
class Door:
    """A gap in the wall between rooms ``rooms[0]`` and ``rooms[1]``.

    The gap is the axis-aligned segment (x0, y0)-(x1, y1) on their shared
    boundary. Open junctions between corridors are doors as wide as the
    shared boundary.

    Examples
    --------
    >>> d = Door(2.0, 0.5, 2.0, 1.5, (0, 1))
    >>> d.center, d.width, d.vertical
    ((2.0, 1.0), 1.0, True)
    """

    x0: float
    y0: float
    x1: float
    y1: float
    rooms: tuple[int, int]

    def __post_init__(self):
        if abs(self.x0 - self.x1) > _TOL and abs(self.y0 - self.y1) > _TOL:
            raise InputError(f"door {self.segment}: must be horizontal or vertical")
        if self.width <= _TOL:
            raise InputError(f"door {self.segment}: has zero width")

    @property
    def segment(self) -> tuple[float, float, float, float]:
        return (self.x0, self.y0, self.x1, self.y1)

    @property
    def vertical(self) -> bool:
        """True for a door in a vertical wall (crossed moving along x)."""
        return abs(self.x0 - self.x1) <= _TOL

    @property
    def center(self) -> tuple[float, float]:
        return ((self.x0 + self.x1) / 2, (self.y0 + self.y1) / 2)

    @property
    def width(self) -> float:
        return math.hypot(self.x1 - self.x0, self.y1 - self.y0)


@dataclass(frozen=True, eq=False, repr=False)
class Building:
    """A floor plan with objects.

    Parameters
    ----------
    rooms : sequence of Room
        Non-overlapping rooms; a room's index is its position here.
    doors : sequence of Door
        Each on the shared boundary of the two rooms it names.
    object_positions : array_like, shape (K, 2)
        Object locations, each inside a room.
    object_classes : array_like of int, shape (K,)
        Index of each object's class in ``object_names``.
    object_names : sequence of str
        The object list (columns of the detector's output).
    category_names : sequence of str
        Every place category that may occur; room categories must be among
        them. Buildings made with the same catalogue share this tuple, so
        category indices are comparable across buildings.
    spine : array_like, shape (P, 2), optional
        Corridor centre line the robot follows (needed by the route planner).
    spine_closed : bool
        Whether the spine is a loop (its last point joins its first).
    name, layout : str
        Descriptive labels.

    Attributes
    ----------
    walls : numpy.ndarray, shape (W, 4)
        Wall segments x0, y0, x1, y1 (room boundaries minus door gaps).
    rects : numpy.ndarray, shape (R, 4)
        Room rectangles.
    room_categories : numpy.ndarray of int, shape (R,)
        Category index of each room.

    Examples
    --------
    >>> rooms = [Room("a", "corridor", 0, 0, 4, 2), Room("b", "kitchen", 0, 2, 4, 5)]
    >>> b = Building(rooms, [Door(1.0, 2.0, 2.0, 2.0, (0, 1))], [[2.0, 4.0]], [1],
    ...              ("toaster", "stove"), ("corridor", "kitchen"))
    >>> len(b.walls), b.room_at([[1, 1], [3, 4], [9, 9]]).tolist()
    (6, [0, 1, -1])
    """

    rooms: Sequence[Room]
    doors: Sequence[Door]
    object_positions: np.ndarray
    object_classes: np.ndarray
    object_names: Sequence[str] = DEFAULT_OBJECTS
    category_names: Sequence[str] = tuple(DEFAULT_CATEGORIES)
    spine: np.ndarray | None = None
    spine_closed: bool = False
    name: str = "building"
    layout: str = "custom"
    walls: np.ndarray = field(init=False, repr=False)
    rects: np.ndarray = field(init=False, repr=False)
    room_categories: np.ndarray = field(init=False, repr=False)

    def __post_init__(self):
        set_ = lambda k, v: object.__setattr__(self, k, v)  # frozen dataclass
        set_("rooms", tuple(self.rooms))
        set_("doors", tuple(self.doors))
        set_("object_names", check_object_names(self.object_names))
        set_("category_names", tuple(self.category_names))
        if not self.rooms:
            raise InputError("building: has no rooms")
        if not all(isinstance(r, Room) for r in self.rooms):
            raise InputError("building: rooms must be Room instances")
        if not all(isinstance(d, Door) for d in self.doors):
            raise InputError("building: doors must be Door instances")
        unknown = sorted({r.category for r in self.rooms} - set(self.category_names))
        if unknown:
            raise InputError(f"building: room categories {unknown} are not in category_names")
        rects = np.array([r.rect for r in self.rooms], dtype=np.float64)
        self._check_no_overlap(rects)
        for d in self.doors:
            self._check_door(d, rects)
        pos = np.asarray(self.object_positions, dtype=np.float64).reshape(-1, 2)
        cls = np.asarray(self.object_classes).reshape(-1)
        if cls.shape[0] != pos.shape[0]:
            raise InputError(f"building: {pos.shape[0]} object positions but {cls.shape[0]} object classes")
        if cls.size and (cls.dtype.kind not in "iu" or cls.min() < 0 or cls.max() >= len(self.object_names)):
            raise InputError(f"building: object classes must be integers in [0, {len(self.object_names)})")
        if not np.all(np.isfinite(pos)):
            raise InputError("building: object positions contain NaN or inf")
        outside = ~rect_contains(rects, pos).any(axis=1)
        if outside.any():
            raise InputError(f"building: object {int(np.argmax(outside))} at {pos[outside][0].tolist()} is in no room")
        set_("object_positions", pos)
        set_("object_classes", cls.astype(np.int64))
        if self.spine is not None:
            spine = np.asarray(self.spine, dtype=np.float64)
            if spine.ndim != 2 or spine.shape[1] != 2 or spine.shape[0] < 2:
                raise InputError(f"building: spine must have shape (P >= 2, 2), got {spine.shape}")
            set_("spine", spine)
        set_("rects", rects)
        set_("walls", walls_from_rooms(rects, np.array([d.segment for d in self.doors]).reshape(-1, 4)))
        index = {name: i for i, name in enumerate(self.category_names)}
        set_("room_categories", np.array([index[r.category] for r in self.rooms], dtype=np.int64))
        for a in ("walls", "rects", "room_categories", "object_positions", "object_classes"):
            getattr(self, a).setflags(write=False)

    @staticmethod
    def _check_no_overlap(rects: np.ndarray) -> None:
        x0, y0, x1, y1 = (rects[:, i] for i in range(4))
        overlap = (
            (np.minimum(x1[:, None], x1[None]) - np.maximum(x0[:, None], x0[None]) > _TOL)
            & (np.minimum(y1[:, None], y1[None]) - np.maximum(y0[:, None], y0[None]) > _TOL)
        )
        np.fill_diagonal(overlap, False)
        if overlap.any():
            i, j = np.argwhere(overlap)[0]
            raise InputError(f"building: rooms {int(i)} and {int(j)} overlap")

    def _check_door(self, d: Door, rects: np.ndarray) -> None:
        a, b = d.rooms
        if not (0 <= a < len(rects) and 0 <= b < len(rects)) or a == b:
            raise InputError(f"door {d.segment}: rooms {d.rooms} must be two distinct room indices")
        ra, rb = rects[a], rects[b]
        if d.vertical:
            x, lo, hi = d.x0, min(d.y0, d.y1), max(d.y0, d.y1)
            on_shared = (abs(ra[2] - x) < _TOL and abs(rb[0] - x) < _TOL) or (abs(ra[0] - x) < _TOL and abs(rb[2] - x) < _TOL)
            inside = max(ra[1], rb[1]) - _TOL <= lo and hi <= min(ra[3], rb[3]) + _TOL
        else:
            y, lo, hi = d.y0, min(d.x0, d.x1), max(d.x0, d.x1)
            on_shared = (abs(ra[3] - y) < _TOL and abs(rb[1] - y) < _TOL) or (abs(ra[1] - y) < _TOL and abs(rb[3] - y) < _TOL)
            inside = max(ra[0], rb[0]) - _TOL <= lo and hi <= min(ra[2], rb[2]) + _TOL
        if not (on_shared and inside):
            raise InputError(f"door {d.segment}: does not lie on the shared wall of rooms {a} and {b}")

    def __repr__(self) -> str:
        return (f"Building({self.name!r}, layout={self.layout!r}, rooms={len(self.rooms)}, "
                f"doors={len(self.doors)}, walls={len(self.walls)}, objects={len(self.object_classes)})")

    # ------------------------------------------------------------------ queries
    @property
    def n_objects(self) -> int:
        """Length of the object list (the detector's output dimension)."""
        return len(self.object_names)

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        """x0, y0, x1, y1 of the whole floor plan."""
        return (float(self.rects[:, 0].min()), float(self.rects[:, 1].min()),
                float(self.rects[:, 2].max()), float(self.rects[:, 3].max()))

    def room_at(self, points) -> np.ndarray:
        """Index of the room containing each point, -1 outside every room.

        A point on a boundary shared by two rooms belongs to the lower index.
        """
        pts = np.asarray(points, dtype=np.float64).reshape(-1, 2)
        inside = rect_contains(self.rects, pts)
        return np.where(inside.any(axis=1), np.argmax(inside, axis=1), -1)

    def nearest_room(self, points) -> np.ndarray:
        """Index of the room containing each point, or of the closest room."""
        pts = np.asarray(points, dtype=np.float64).reshape(-1, 2)
        r = self.rects
        dx = np.maximum(np.maximum(r[None, :, 0] - pts[:, 0:1], pts[:, 0:1] - r[None, :, 2]), 0.0)
        dy = np.maximum(np.maximum(r[None, :, 1] - pts[:, 1:2], pts[:, 1:2] - r[None, :, 3]), 0.0)
        # argmin picks the lowest index among rooms at distance 0, like room_at.
        return np.argmin(dx * dx + dy * dy, axis=1)

    def category_at(self, points) -> np.ndarray:
        """Category index of the room containing (or closest to) each point."""
        return self.room_categories[self.nearest_room(points)]

    def doors_of(self, room: int) -> list[int]:
        """Indices of the doors of one room."""
        return [k for k, d in enumerate(self.doors) if room in d.rooms]


# ====================================================================== layouts
@dataclass
class _Strip:
    """A row of rooms along one side of a corridor.

    Rooms line up along ``axis`` ("x": the shared wall is horizontal) over
    [lo, hi]; the wall is the line ``wall`` and rooms extend ``depth`` metres
    from it in direction ``side`` (+1 or -1).
    """

    corridor: int
    axis: str
    lo: float
    hi: float
    wall: float
    side: int
    depth: float


def _snap(v: float) -> float:
    return round(round(v / _GRID) * _GRID, 6)


def _layout_linear(rng, w, depth, frontage):
    length = _snap(max(rng.uniform(18.0, 24.0), frontage / 2))
    corridors = [(0.0, 0.0, length, w)]
    strips = [
        _Strip(0, "x", 0.0, length, 0.0, -1, depth()),
        _Strip(0, "x", 0.0, length, w, +1, depth()),
    ]
    spine = [(0.8, w / 2), (length - 0.8, w / 2)]
    return corridors, strips, spine, False


def _layout_l(rng, w, depth, frontage):
    scale = max(1.0, frontage / (2 * 14.0 + 2 * 11.0))
    l1, l2 = _snap(rng.uniform(12.0, 16.0) * scale), _snap(rng.uniform(10.0, 13.0) * scale)
    north_depth = depth()
    corridors = [(0.0, 0.0, l1 + w, w), (l1, w, l1 + w, w + l2)]
    strips = [
        _Strip(0, "x", 0.0, l1 + w, 0.0, -1, depth()),
        _Strip(0, "x", 0.0, l1, w, +1, north_depth),
        _Strip(1, "y", w + north_depth, w + l2, l1, -1, depth()),
        _Strip(1, "y", w, w + l2, l1 + w, +1, depth()),
    ]
    spine = [(0.8, w / 2), (l1 + w / 2, w / 2), (l1 + w / 2, w + l2 - 0.8)]
    return corridors, strips, spine, False


def _layout_loop(rng, w, depth, frontage):
    scale = max(1.0, frontage / (4 * 15.0))
    width = _snap(rng.uniform(14.0, 18.0) * scale)
    core = _snap(rng.uniform(3.6, 4.4)) * 2  # two rows of rooms back to back
    height = w + core + w
    corridors = [
        (0.0, 0.0, width, w),                  # south
        (0.0, height - w, width, height),      # north
        (0.0, w, w, height - w),               # west
        (width - w, w, width, height - w),     # east
    ]
    strips = [
        _Strip(0, "x", 0.0, width, 0.0, -1, depth()),
        _Strip(1, "x", 0.0, width, height, +1, depth()),
        _Strip(0, "x", w, width - w, w, +1, core / 2),
        _Strip(1, "x", w, width - w, height - w, -1, core / 2),
    ]
    spine = [(w / 2, w / 2), (width - w / 2, w / 2), (width - w / 2, height - w / 2), (w / 2, height - w / 2)]
    return corridors, strips, spine, True


_LAYOUT_BUILDERS = {"linear": _layout_linear, "L": _layout_l, "loop": _layout_loop}


def _fill_strip(strip, queue, fillers, categories, rng):
    """Cut a strip into rooms; returns [(category, lo, hi)] and consumes ``queue``.

    Categories still in ``queue`` (those the building must contain) are placed
    first, offices (``fillers``) fill the rest; the leftover length is spread
    over the strip's rooms so that they tile it exactly.
    """
    pieces, pos = [], strip.lo
    while True:
        remaining = strip.hi - pos
        fitting = [c for c in queue if categories[c].width[0] <= remaining]
        if fitting:
            name = fitting[0]
            queue.remove(name)
        else:
            fitting = [c for c in fillers if categories[c].width[0] <= remaining]
            if not fitting:
                break
            name = fitting[rng.integers(len(fitting))]
        lo, hi = categories[name].width
        width = min(rng.uniform(lo, hi), remaining)
        pieces.append([name, width])
        pos += width
    if not pieces:
        return []
    stretch = (strip.hi - strip.lo) / sum(wd for _, wd in pieces)
    out, pos = [], strip.lo
    for k, (name, wd) in enumerate(pieces):
        end = strip.hi if k == len(pieces) - 1 else _snap(pos + wd * stretch)
        out.append((name, pos, end))
        pos = end
    return out


def _door_on_strip(strip, corridor_rect, lo, hi, category: PlaceCategory, rng):
    """The door gap (x0, y0, x1, y1) of a room spanning [lo, hi] of its strip."""
    c_lo, c_hi = (corridor_rect[0], corridor_rect[2]) if strip.axis == "x" else (corridor_rect[1], corridor_rect[3])
    a, b = max(lo, c_lo) + _DOOR_MARGIN, min(hi, c_hi) - _DOOR_MARGIN
    if category.door_width is None:  # an alcove, open over nearly its whole width
        g0, g1 = a, b
    else:
        half = min(category.door_width, b - a) / 2
        mid = rng.uniform(a + half, b - half) if b - a > 2 * half else (a + b) / 2
        g0, g1 = _snap(mid - half), _snap(mid + half)
    if strip.axis == "x":
        return (g0, strip.wall, g1, strip.wall)
    return (strip.wall, g0, strip.wall, g1)


def _shared_boundary(a, b):
    """The boundary segment two touching rectangles share, or None."""
    for ax_lo, ax_hi in ((0, 2), (2, 0)):
        if abs(a[ax_hi] - b[ax_lo]) < _TOL:
            lo, hi = max(a[1], b[1]), min(a[3], b[3])
            if hi - lo > _TOL:
                x = a[ax_hi]
                return (x, lo, x, hi)
    for ay_lo, ay_hi in ((1, 3), (3, 1)):
        if abs(a[ay_hi] - b[ay_lo]) < _TOL:
            lo, hi = max(a[0], b[0]), min(a[2], b[2])
            if hi - lo > _TOL:
                y = a[ay_hi]
                return (lo, y, hi, y)
    return None


def _segment_distance(points, seg):
    """Distance from each point (N, 2) to the segment (x0, y0, x1, y1)."""
    a, b = np.array(seg[:2]), np.array(seg[2:])
    ab = b - a
    t = np.clip(((points - a) @ ab) / max(float(ab @ ab), 1e-12), 0.0, 1.0)
    return np.linalg.norm(points - (a + t[:, None] * ab), axis=1)


def _wall_spots(room, count, rng, keep_clear=()):
    """``count`` points along the walls of ``room`` (furniture stands against
    walls), at least ``_DOOR_CLEARANCE`` from the door segments in
    ``keep_clear`` (nobody blocks a doorway)."""
    w, h = room.x1 - room.x0, room.y1 - room.y0
    inset = (min(_WALL_BAND[0], w / 4, h / 4), min(_WALL_BAND[1], w / 3, h / 3))
    out = np.zeros((count, 2))
    for k in range(count):
        for attempt in range(20):
            side = rng.choice(4, p=np.array([w, h, w, h]) / (2 * (w + h)))  # south, east, north, west
            d = rng.uniform(*inset)
            if side in (0, 2):
                x = rng.uniform(room.x0 + inset[0], room.x1 - inset[0])
                y = room.y0 + d if side == 0 else room.y1 - d
            else:
                y = rng.uniform(room.y0 + inset[0], room.y1 - inset[0])
                x = room.x1 - d if side == 1 else room.x0 + d
            point = np.array([[x, y]])
            if all(_segment_distance(point, seg)[0] >= _DOOR_CLEARANCE for seg in keep_clear) or attempt == 19:
                out[k] = point[0]
                break
    return out


def _place_objects(rooms, doors, categories, object_names, rng):
    """Objects of every room, drawn from its category's distribution.

    In rooms, objects stand along the walls and not in front of a door; in
    corridors (categories with ``per_area``) anywhere along their walls.
    """
    index = {name: i for i, name in enumerate(object_names)}
    positions, classes = [], []
    for r, room in enumerate(rooms):
        cat = categories[room.category]
        scale = room.area / cat.per_area if cat.per_area else 1.0
        keep_clear = [] if cat.per_area else [
            d.segment for d in doors if r in d.rooms and categories[rooms[d.rooms[0] + d.rooms[1] - r].category].per_area
            and categories[room.category].door_width is not None]
        for obj, expected in cat.objects.items():
            if obj not in index:  # the object list is configurable
                continue
            mean = expected * scale
            count = int(mean) + int(rng.random() < mean - int(mean))
            positions += list(map(tuple, _wall_spots(room, count, rng, keep_clear)))
            classes += [index[obj]] * count
    return np.array(positions, dtype=np.float64).reshape(-1, 2), np.array(classes, dtype=np.int64)


def as_rng(seed) -> np.random.Generator:
    """A numpy Generator from a non-negative int, a tuple of them, or a Generator.

    Examples
    --------
    >>> float(as_rng((3, 1)).random()) == float(as_rng((3, 1)).random())
    True
    """
    if isinstance(seed, np.random.Generator):
        return seed
    parts = seed if isinstance(seed, (tuple, list)) else (seed,)
    if not parts or not all(isinstance(v, (int, np.integer)) and not isinstance(v, bool) and v >= 0 for v in parts):
        raise InputError(f"seed: expected a non-negative integer (or a tuple of them) or a numpy Generator, got {seed!r}")
    return np.random.default_rng([int(v) for v in parts] if len(parts) > 1 else int(parts[0]))


def make_building(
    seed: int | np.random.Generator = 0,
    layout: str = "linear",
    *,
    categories: Mapping[str, PlaceCategory] | None = None,
    object_names: Sequence[str] = DEFAULT_OBJECTS,
    required: Sequence[str] | None = None,
    fillers: Sequence[str] = ("one_person_office", "two_person_office"),
    corridor_width: float | None = None,
    name: str | None = None,
) -> Building:
    """Generate an office building.

    Parameters
    ----------
    seed : int or numpy.random.Generator
        The same seed and arguments always give the same building.
    layout : {"linear", "L", "loop"}
        Corridor arrangement (see the module docstring).
    categories : mapping of str to PlaceCategory, optional
        Place categories (default :data:`DEFAULT_CATEGORIES`); must contain
        ``"corridor"``. Their order defines the category indices.
    object_names : sequence of str
        The object list; objects of the distributions that are not in it are
        not placed.
    required : sequence of str, optional
        Categories the building must contain at least once (default: every
        category but the corridor).
    fillers : sequence of str
        Categories that fill the remaining frontage (offices by default).
    corridor_width : float, optional
        Corridor width in metres (default: drawn in the corridor category's
        width range, 2.0-2.4 m).
    name : str, optional
        Defaults to ``"<layout>-<seed>"``.

    Returns
    -------
    Building

    Examples
    --------
    >>> a, b = make_building(0, "linear"), make_building(0, "linear")
    >>> bool(np.array_equal(a.walls, b.walls)), len(a.rooms) > 8
    (True, True)
    """
    rng = as_rng(seed)
    if layout not in _LAYOUT_BUILDERS:
        raise InputError(f"layout: expected one of {list(LAYOUTS)}, got {layout!r}")
    categories = DEFAULT_CATEGORIES if categories is None else categories
    if CORRIDOR not in categories:
        raise InputError(f"categories: must contain a {CORRIDOR!r} category")
    object_names = check_object_names(object_names)
    if required is None:
        required = [c for c in categories if c != CORRIDOR]
    for what, names in (("required", required), ("fillers", fillers)):
        missing = [c for c in names if c not in categories]
        if missing:
            raise InputError(f"{what}: unknown categories {missing}")
    fillers = [c for c in fillers if c != CORRIDOR]
    if not fillers:
        raise InputError("fillers: at least one non-corridor category is needed to fill the building")
    corridor_cat = categories[CORRIDOR]
    w = _snap(rng.uniform(*corridor_cat.width) if corridor_width is None else corridor_width)
    if not (1.2 <= w <= 10):
        raise InputError(f"corridor_width: expected 1.2 to 10 m, got {corridor_width!r}")
    frontage = 1.5 * sum(np.mean(categories[c].width) for c in required)

    def depth():
        return _snap(rng.uniform(4.0, 5.0))

    corridor_rects, strips, spine, closed = _LAYOUT_BUILDERS[layout](rng, w, depth, frontage)
    queue = list(required)
    rng.shuffle(queue)
    counts: dict[str, int] = {}

    def room(category, rect):
        counts[category] = counts.get(category, 0) + 1
        label = category.replace("_", " ")
        return Room(f"{label} {counts[category]}", category, *map(float, rect))

    rooms = [room(CORRIDOR, r) for r in corridor_rects]
    doors = []
    for strip in strips:
        for category, lo, hi in _fill_strip(strip, queue, fillers, categories, rng):
            near, far = strip.wall, strip.wall + strip.side * strip.depth
            d0, d1 = min(near, far), max(near, far)
            rect = (lo, d0, hi, d1) if strip.axis == "x" else (d0, lo, d1, hi)
            rooms.append(room(category, rect))
            gap = _door_on_strip(strip, corridor_rects[strip.corridor], lo, hi, categories[category], rng)
            doors.append(Door(*gap, rooms=(strip.corridor, len(rooms) - 1)))
    if queue:  # cannot happen with the frontage reserved above, unless widths are extreme
        raise InputError(f"make_building: no room left for required categories {queue}; widen the layout")
    for i in range(len(corridor_rects)):
        for j in range(i + 1, len(corridor_rects)):
            shared = _shared_boundary(corridor_rects[i], corridor_rects[j])
            if shared is not None:
                doors.append(Door(*shared, rooms=(i, j)))
    positions, classes = _place_objects(rooms, doors, categories, object_names, rng)
    if isinstance(seed, np.random.Generator):
        seed_label = "rng"
    else:
        seed_label = "-".join(str(int(v)) for v in (seed if isinstance(seed, (tuple, list)) else (seed,)))
    return Building(
        rooms, doors, positions, classes, object_names, tuple(categories),
        spine=np.array(spine), spine_closed=closed,
        name=name or f"{layout}-{seed_label}", layout=layout,
    )


def default_buildings(n: int = 3, seed: int = 0, **kwargs) -> list[Building]:
    """``n`` buildings sharing the default categories but not their layout.

    Building ``i`` has layout ``LAYOUTS[i % 3]`` and seed ``seed + i``.

    Examples
    --------
    >>> [b.name for b in default_buildings(4)]
    ['linear-0', 'L-1', 'loop-2', 'linear-3']
    """
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
        raise InputError(f"n: expected a positive number of buildings, got {n!r}")
    return [make_building(seed + i, LAYOUTS[i % len(LAYOUTS)], **kwargs) for i in range(n)]
