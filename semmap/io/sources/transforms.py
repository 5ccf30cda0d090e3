"""Coordinate frames over time, as tf2 keeps them: the ``/tf`` and ``/tf_static`` of a recording.

A :class:`TransformTree` holds, for every frame, the transform from its parent
(``map -> odom -> base_link``): static transforms hold at every time; a moving
one is interpolated between its two samples around the time asked (the
translation linearly, the rotation by spherical interpolation), and, as tf2
does, it is not extrapolated: before its first sample or after its last one
there is no transform (:data:`SKIP_NO_TRANSFORM`), and between two samples
further apart than ``max_gap`` seconds neither (:data:`SKIP_POSE_GAP`).

Two locators build on it, each with ``at(t)`` like :class:`~.poses.PoseTrack`:
:class:`FrameLocator`, the origin of a frame (the robot's ``base_link``) in
another one (``map``), and :class:`TransformedTrack`, the positions of a pose
topic carried into another frame (``odom`` poses into ``map``).
"""
from __future__ import annotations

import bisect
import math

import numpy as np

from ...exceptions import InputError
from .poses import DEFAULT_MAX_GAP, PoseLookupError, PoseTrack
from .records import SKIP_POSE_GAP
from .stamps import TimeBase

__all__ = ["SKIP_NO_TRANSFORM", "TransformTree", "FrameLocator", "TransformedTrack", "frame_name"]

SKIP_NO_TRANSFORM = "no transform to the map frame at that time"


def frame_name(name: str) -> str:
    """A frame id as tf2 compares them: without a leading ``/`` (ROS 1 allowed one).

    Examples
    --------
    >>> frame_name("/odom"), frame_name("base_link")
    ('odom', 'base_link')
    """
    return str(name).lstrip("/")


def _matrix(q) -> np.ndarray:
    """Rotation matrix of a quaternion (x, y, z, w), normalized first."""
    x, y, z, w = np.asarray(q, dtype=np.float64) / (np.linalg.norm(q) or 1.0)
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])


def _slerp(q0, q1, w: float) -> np.ndarray:
    q0 = np.asarray(q0, dtype=np.float64) / (np.linalg.norm(q0) or 1.0)
    q1 = np.asarray(q1, dtype=np.float64) / (np.linalg.norm(q1) or 1.0)
    dot = float(q0 @ q1)
    if dot < 0.0:  # the shorter way round
        q1, dot = -q1, -dot
    if dot > 0.9995:
        q = q0 + w * (q1 - q0)
        return q / np.linalg.norm(q)
    theta = math.acos(min(dot, 1.0))
    return (math.sin((1 - w) * theta) * q0 + math.sin(w * theta) * q1) / math.sin(theta)


class _Edge:
    """The transforms parent -> child over time (or one static transform)."""

    def __init__(self, parent: str, child: str, static: bool):
        self.parent, self.child, self.static = parent, child, static
        self.samples: list[tuple[int, tuple, tuple]] = []

    def finish(self) -> None:
        self.samples.sort(key=lambda s: s[0])  # stable: of equal stamps, the last received stays last
        kept: list = []
        for sample in self.samples:
            if kept and kept[-1][0] == sample[0]:
                kept[-1] = sample
            else:
                kept.append(sample)
        self.samples = kept
        self.times = [s[0] for s in kept]

    def at(self, t: int, gap: float, clock: TimeBase) -> tuple[np.ndarray, np.ndarray]:
        if self.static:
            _, p, q = self.samples[-1]
            return _matrix(q), np.asarray(p, dtype=np.float64)
        times, show = self.times, clock.show
        if not times[0] <= t <= times[-1]:
            raise PoseLookupError(
                f"no transform {self.parent} -> {self.child} at {show(t)}: the recording has it from "
                f"{show(times[0])} to {show(times[-1])}", SKIP_NO_TRANSFORM)
        k = bisect.bisect_left(times, t)
        if times[k] == t:
            _, p, q = self.samples[k]
            return _matrix(q), np.asarray(p, dtype=np.float64)
        (t0, p0, q0), (t1, p1, q1) = self.samples[k - 1], self.samples[k]
        if t1 - t0 > gap:
            raise PoseLookupError(
                f"time {show(t)} falls in a gap of {clock.span(t1 - t0)} between the transforms "
                f"{self.parent} -> {self.child} at {show(t0)} and {show(t1)}", SKIP_POSE_GAP)
        w = (t - t0) / (t1 - t0)
        p = (1.0 - w) * np.asarray(p0, dtype=np.float64) + w * np.asarray(p1, dtype=np.float64)
        return _matrix(_slerp(q0, q1, w)), p


class TransformTree:
    """The frames of a recording and the transforms between them over time.

    Parameters
    ----------
    clock : TimeBase
        How stamps are counted (integer nanoseconds for a bag) and shown.
    max_gap : float
        Longest time (seconds) between two samples of a moving transform across
        which it is interpolated.

    Examples
    --------
    A robot 2 m along x in ``odom``, whose ``odom`` is 10 m along y in ``map``:

    >>> from semmap.io.sources.stamps import TimeBase
    >>> tree = TransformTree(TimeBase(per_second=10 ** 9))
    >>> tree.add("map", "odom", 0, (0.0, 10.0, 0.0), (0.0, 0.0, 0.0, 1.0), static=True)
    >>> for t in (0, 10 ** 9):
    ...     tree.add("odom", "base_link", t, (2.0 * t / 10 ** 9, 0.0, 0.0), (0.0, 0.0, 0.0, 1.0))
    >>> tree.finish()
    >>> tree.point("map", "base_link", 5 * 10 ** 8).tolist()
    [1.0, 10.0, 0.0]
    >>> tree.ancestors("base_link")
    ['odom', 'map']
    """

    def __init__(self, clock: TimeBase, max_gap: float = DEFAULT_MAX_GAP):
        self.clock = clock
        self.max_gap = float(max_gap)
        self._gap = clock.units(self.max_gap)
        self._edges: dict[str, _Edge] = {}

    def add(self, parent: str, child: str, stamp, translation, rotation, static: bool = False) -> None:
        """One transform: ``child``'s pose in ``parent`` at ``stamp``.

        Raises
        ------
        InputError
            ``child`` had another parent before (tf2 keeps a tree: one parent per frame).
        """
        parent, child = frame_name(parent), frame_name(child)
        if not parent or not child or parent == child:
            raise InputError(f"transform {parent!r} -> {child!r}: a transform joins two named frames")
        edge = self._edges.get(child)
        if edge is None:
            edge = self._edges[child] = _Edge(parent, child, static)
        elif edge.parent != parent:
            raise InputError(f"frame {child!r} has two parents in the recording, {edge.parent!r} and {parent!r} "
                             "(a transform tree gives each frame one parent)")
        edge.static = edge.static or static
        edge.samples.append((stamp, tuple(float(v) for v in translation), tuple(float(v) for v in rotation)))

    def finish(self) -> None:
        """Sort every transform by time (call once, after the last :meth:`add`)."""
        for edge in self._edges.values():
            edge.finish()

    @property
    def frames(self) -> list[str]:
        """Every frame named, sorted."""
        return sorted({e.child for e in self._edges.values()} | {e.parent for e in self._edges.values()})

    def __contains__(self, frame: str) -> bool:
        frame = frame_name(frame)
        return frame in self._edges or any(e.parent == frame for e in self._edges.values())

    def ancestors(self, frame: str) -> list[str]:
        """The frames above ``frame``, nearest first."""
        out, frame = [], frame_name(frame)
        while frame in self._edges and len(out) <= len(self._edges):
            frame = self._edges[frame].parent
            out.append(frame)
        return out

    def connects(self, a: str, b: str) -> bool:
        """Whether a transform between the two frames can be looked up."""
        a, b = frame_name(a), frame_name(b)
        return a == b or bool(set([a, *self.ancestors(a)]) & set([b, *self.ancestors(b)]))

    def _common(self, target: str, source: str) -> str:
        target, source = frame_name(target), frame_name(source)
        up_target = [target, *self.ancestors(target)]
        common = next((f for f in [source, *self.ancestors(source)] if f in up_target), None)
        if common is None:
            raise InputError(f"the recording has no transform between {target!r} and {source!r}; its frames: "
                             + (", ".join(self.frames) or "none"))
        return common

    def path(self, target: str, source: str) -> list[str]:
        """The frames from ``target`` to ``source`` (``['map', 'odom', 'base_link']``).

        Raises
        ------
        InputError
            No transform joins the two frames.
        """
        common = self._common(target, source)
        target, source = frame_name(target), frame_name(source)
        up_source = [source, *self.ancestors(source)]
        up_target = [target, *self.ancestors(target)]
        return up_target[:up_target.index(common) + 1] + list(reversed(up_source[:up_source.index(common)]))

    def _to_ancestor(self, frame: str, ancestor: str, t) -> tuple[np.ndarray, np.ndarray]:
        R, p = np.eye(3), np.zeros(3)
        while frame != ancestor:
            edge = self._edges[frame]
            Re, pe = edge.at(t, self._gap, self.clock)
            R, p = Re @ R, Re @ p + pe
            frame = edge.parent
        return R, p

    def point(self, target: str, source: str, t, point=(0.0, 0.0, 0.0)) -> np.ndarray:
        """A point given in ``source`` (default its origin) in ``target`` at time ``t``.

        Raises
        ------
        PoseLookupError
            A moving transform on the way has no sample around ``t``, or two too far apart.
        """
        top = self._common(target, source)
        Rs, ps = self._to_ancestor(frame_name(source), top, t)
        Rt, pt = self._to_ancestor(frame_name(target), top, t)
        in_top = Rs @ np.asarray(point, dtype=np.float64) + ps
        return Rt.T @ (in_top - pt)

    def span(self, target: str, source: str) -> tuple[int, int] | None:
        """The times at which every moving transform between the two frames has samples
        (None when all of them are static)."""
        frames = self.path(target, source)
        moving = [self._edges[f] for f in frames if f in self._edges and self._edges[f].parent in frames
                  and not self._edges[f].static]
        if not moving:
            return None
        return max(e.times[0] for e in moving), min(e.times[-1] for e in moving)


class FrameLocator:
    """Where the origin of ``source`` (the robot's base frame) is in ``target``, over
    time: ``at(t)`` as :meth:`PoseTrack.at <semmap.io.sources.PoseTrack.at>`.

    Examples
    --------
    >>> from semmap.io.sources.stamps import TimeBase
    >>> tree = TransformTree(TimeBase(per_second=10 ** 9))
    >>> for t in (0, 10 ** 9):
    ...     tree.add("odom", "base_link", t, (2.0 * t / 10 ** 9, 0.0, 0.0), (0.0, 0.0, 0.0, 1.0))
    >>> tree.finish()
    >>> FrameLocator(tree, "odom", "base_link").at(250_000_000).tolist()
    [0.5, 0.0]
    """

    def __init__(self, tree: TransformTree, target: str, source: str):
        tree.path(target, source)  # not connected: InputError now
        self.tree, self.target, self.source = tree, frame_name(target), frame_name(source)
        span = tree.span(self.target, self.source)
        if span is None:
            raise InputError(f"the transforms from {self.source!r} to {self.target!r} are all static: "
                             "they do not say where the robot went")
        self.start, self.end = span

    def at(self, t) -> np.ndarray:
        return self.tree.point(self.target, self.source, t)[:2]


class TransformedTrack:
    """The positions of a :class:`~semmap.io.sources.PoseTrack` given in ``source``
    (``odom``), carried into ``target`` (``map``) with the transform at each time.

    Examples
    --------
    >>> from semmap.io.sources.stamps import TimeBase
    >>> clock = TimeBase(per_second=10 ** 9)
    >>> tree = TransformTree(clock)
    >>> tree.add("map", "odom", 0, (0.0, 10.0, 0.0), (0.0, 0.0, 0.0, 1.0), static=True)
    >>> tree.finish()
    >>> track = PoseTrack([0, 10 ** 9], [[0.0, 0.0], [2.0, 0.0]], clock=clock)
    >>> TransformedTrack(track, tree, "map", "odom").at(5 * 10 ** 8).tolist()
    [1.0, 10.0]
    """

    def __init__(self, track: PoseTrack, tree: TransformTree, target: str, source: str):
        tree.path(target, source)  # not connected: InputError now
        self.track, self.tree, self.target, self.source = track, tree, frame_name(target), frame_name(source)
        self.start, self.end = track.start, track.end

    def at(self, t) -> np.ndarray:
        x, y = self.track.at(t)
        return self.tree.point(self.target, self.source, t, (x, y, 0.0))[:2]
