"""Where the robot was at any time: interpolation over a track of stamped poses."""
from __future__ import annotations

import bisect
from collections.abc import Sequence
from typing import Literal

import numpy as np

from ...exceptions import InputError
from .records import SKIP_OUTSIDE_POSES, SKIP_POSE_GAP
from .stamps import TimeBase

#: Largest time between two consecutive poses across which a position is interpolated
#: (seconds, or the unit of a pose table's timestamp column).
DEFAULT_MAX_GAP = 1.0


class PoseLookupError(InputError):
    """No position is known at the requested time. ``reason`` is a skip reason.

    Examples
    --------
    >>> track, _ = PoseTrack.from_samples([0.0, 1.0], [[0.0, 0.0], [1.0, 0.0]])
    >>> track.at(0.5).tolist()
    [0.5, 0.0]
    >>> try:
    ...     track.at(2.0)
    ... except PoseLookupError as error:
    ...     print(error)
    time 2 is outside the pose time range [0, 1]
    """

    def __init__(self, message: str, reason: str):
        super().__init__(message)
        self.reason = reason


class PoseTrack:
    """Positions over time, linearly interpolated between consecutive poses.

    Parameters
    ----------
    times : array_like
        ``(m,)`` timestamps, strictly increasing (see :meth:`from_samples` for
        unsorted input or repeated timestamps).
    positions : array_like
        ``(m, 2)`` positions ``(x, y)``.
    max_gap : float
        A time between two consecutive poses longer than this is a gap: no position
        is interpolated inside it. ``math.inf`` disables the check. In seconds when
        ``clock`` counts nanoseconds, else in the unit of ``times``.
    clock : TimeBase, optional
        How ``times`` are counted and shown in messages. A bag's clock
        (``TimeBase(per_second=10**9)``) takes integer nanoseconds, interpolated
        exactly; the default takes numbers in any unit.

    Examples
    --------
    >>> track = PoseTrack([0.0, 1.0, 2.0], [[0, 0], [1, 0], [1, 2]], max_gap=1.5)
    >>> track.at(0.5).tolist()
    [0.5, 0.0]
    >>> track.at(1.75).tolist()
    [1.0, 1.5]
    >>> track.at(3.0)
    Traceback (most recent call last):
    ...
    semmap.io.sources.poses.PoseLookupError: time 3 is outside the pose time range [0, 2]
    >>> from semmap.io.sources.stamps import TimeBase
    >>> clock = TimeBase(per_second=10 ** 9, start=1_700_000_000 * 10 ** 9)
    >>> bag = PoseTrack([1_700_000_000 * 10 ** 9, 1_700_000_004 * 10 ** 9], [[0, 0], [4, 0]], max_gap=5, clock=clock)
    >>> bag.at(1_700_000_002 * 10 ** 9 + 1).tolist()
    [2.000000001, 0.0]
    >>> PoseTrack(bag.times, bag.positions, max_gap=1, clock=clock).at(1_700_000_001 * 10 ** 9)
    Traceback (most recent call last):
    ...
    semmap.io.sources.poses.PoseLookupError: time 2023-11-14T22:13:21Z (+1 s) falls in a gap of 4 s between poses at 2023-11-14T22:13:20Z (+0 s) and 2023-11-14T22:13:24Z (+4 s) (max_gap=1 s)
    """

    def __init__(self, times, positions, max_gap: float = DEFAULT_MAX_GAP, clock: TimeBase | None = None):
        self.clock = clock if clock is not None else TimeBase()
        # a bag's stamps stay integer nanoseconds: a float64 of 1.7e9 s is a quarter of a microsecond coarse
        self.times = np.asarray(times, dtype=np.int64 if self.clock.nanoseconds else np.float64)
        self.positions = np.asarray(positions, dtype=np.float64).reshape(-1, 2)
        if self.times.ndim != 1 or self.times.shape[0] != self.positions.shape[0]:
            raise InputError(
                f"pose track: {self.times.shape[0]} timestamps for {self.positions.shape[0]} positions"
            )
        if self.times.size == 0:
            raise InputError("pose track: no poses")
        if not self.clock.nanoseconds and not np.all(np.isfinite(self.times)):
            i = int(np.flatnonzero(~np.isfinite(self.times))[0])
            raise InputError(f"pose track: timestamp {i} is not finite ({self.times[i]!r})")
        if not np.all(np.isfinite(self.positions)):
            i = int(np.argwhere(~np.isfinite(self.positions))[0, 0])
            raise InputError(f"pose track: position {i} is not finite ({tuple(self.positions[i].tolist())})")
        if np.any(np.diff(self.times) <= 0):
            raise InputError("pose track: timestamps must be strictly increasing")
        if not (max_gap > 0):
            raise InputError(f"max_gap must be positive, got {max_gap!r}")
        self.max_gap = float(max_gap)
        self._gap = self.clock.units(self.max_gap)

    @classmethod
    def from_samples(
        cls,
        times: Sequence[float],
        positions: Sequence[Sequence[float]],
        max_gap: float = DEFAULT_MAX_GAP,
        labels: Sequence[str] | None = None,
        on_conflict: Literal["error", "last"] = "error",
        clock: TimeBase | None = None,
    ) -> tuple[PoseTrack, int]:
        """Build a track from poses in any order.

        Poses are sorted by time (stably). Repeated timestamps with the same position
        are merged. Repeated timestamps with different positions raise
        :class:`InputError` naming both (``labels[i]`` names sample i) when
        ``on_conflict="error"``; with ``"last"`` the later sample (in input order) wins.

        Returns
        -------
        (PoseTrack, int)
            The track and the number of conflicting duplicates resolved by "last".
        """
        show = (clock or TimeBase()).show
        t = np.asarray(times, dtype=np.int64 if clock is not None and clock.nanoseconds else np.float64)
        p = np.asarray(positions, dtype=np.float64).reshape(-1, 2)
        if t.size == 0:
            raise InputError("no poses")
        order = np.argsort(t, kind="stable")
        keep_times: list[float] = []
        keep_positions: list[np.ndarray] = []
        keep_index: list[int] = []
        conflicts = 0
        for i in order:
            if keep_times and t[i] == keep_times[-1]:
                if np.array_equal(p[i], keep_positions[-1]):
                    continue
                if on_conflict == "error":
                    first = labels[keep_index[-1]] if labels else f"pose {keep_index[-1]}"
                    second = labels[i] if labels else f"pose {i}"
                    raise InputError(
                        f"duplicate timestamp {show(t[i])} with different positions: "
                        f"{first} gives {tuple(keep_positions[-1].tolist())}, "
                        f"{second} gives {tuple(p[i].tolist())}"
                    )
                conflicts += 1
                keep_positions[-1] = p[i]
                keep_index[-1] = int(i)
                continue
            keep_times.append(t[i])
            keep_positions.append(p[i])
            keep_index.append(int(i))
        return cls(keep_times, np.array(keep_positions), max_gap=max_gap, clock=clock), conflicts

    @property
    def start(self):
        """The first pose's time (an int for a nanosecond clock)."""
        return self.times[0].item()

    @property
    def end(self):
        """The last pose's time."""
        return self.times[-1].item()

    def __len__(self) -> int:
        return int(self.times.shape[0])

    def at(self, t: float) -> np.ndarray:
        """Position ``(2,)`` at time ``t``.

        Raises
        ------
        PoseLookupError
            ``t`` is outside ``[start, end]`` or falls in a gap longer than
            ``max_gap`` between two poses.
        """
        times, show = self.times, self.clock.show
        if not (times[0] <= t <= times[-1]):
            raise PoseLookupError(
                f"time {show(t)} is outside the pose time range [{show(times[0])}, {show(times[-1])}]",
                SKIP_OUTSIDE_POSES,
            )
        k = bisect.bisect_left(times, t)  # times[k-1] < t <= times[k]
        if times[k] == t:
            return self.positions[k].copy()
        t0, t1 = times[k - 1].item(), times[k].item()
        if t1 - t0 > self._gap:
            unit = " s" if self.clock.nanoseconds else ""
            raise PoseLookupError(
                f"time {show(t)} falls in a gap of {self.clock.span(t1 - t0)} between poses at {show(t0)} "
                f"and {show(t1)} (max_gap={self.max_gap:g}{unit})",
                SKIP_POSE_GAP,
            )
        w = (t - t0) / (t1 - t0)  # integers for a bag: the weight is exact before it becomes a float
        return (1.0 - w) * self.positions[k - 1] + w * self.positions[k]
