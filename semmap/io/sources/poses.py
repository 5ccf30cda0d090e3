"""Where the robot was at any time: interpolation over a track of stamped poses."""
from __future__ import annotations

import bisect
from collections.abc import Sequence
from typing import Literal

import numpy as np

from ...exceptions import InputError
from .records import SKIP_OUTSIDE_POSES, SKIP_POSE_GAP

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
        is interpolated inside it. ``math.inf`` disables the check.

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
    """

    def __init__(self, times, positions, max_gap: float = DEFAULT_MAX_GAP):
        self.times = np.asarray(times, dtype=np.float64)
        self.positions = np.asarray(positions, dtype=np.float64).reshape(-1, 2)
        if self.times.ndim != 1 or self.times.shape[0] != self.positions.shape[0]:
            raise InputError(
                f"pose track: {self.times.shape[0]} timestamps for {self.positions.shape[0]} positions"
            )
        if self.times.size == 0:
            raise InputError("pose track: no poses")
        if not np.all(np.isfinite(self.times)):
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

    @classmethod
    def from_samples(
        cls,
        times: Sequence[float],
        positions: Sequence[Sequence[float]],
        max_gap: float = DEFAULT_MAX_GAP,
        labels: Sequence[str] | None = None,
        on_conflict: Literal["error", "last"] = "error",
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
        t = np.asarray(times, dtype=np.float64)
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
                        f"duplicate timestamp {t[i]:.9g} with different positions: "
                        f"{first} gives {tuple(keep_positions[-1].tolist())}, "
                        f"{second} gives {tuple(p[i].tolist())}"
                    )
                conflicts += 1
                keep_positions[-1] = p[i]
                keep_index[-1] = int(i)
                continue
            keep_times.append(float(t[i]))
            keep_positions.append(p[i])
            keep_index.append(int(i))
        return cls(keep_times, np.array(keep_positions), max_gap=max_gap), conflicts

    @property
    def start(self) -> float:
        return float(self.times[0])

    @property
    def end(self) -> float:
        return float(self.times[-1])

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
        times = self.times
        if not (times[0] <= t <= times[-1]):
            raise PoseLookupError(
                f"time {t:.9g} is outside the pose time range [{times[0]:.9g}, {times[-1]:.9g}]",
                SKIP_OUTSIDE_POSES,
            )
        k = bisect.bisect_left(times, t)  # times[k-1] < t <= times[k]
        if times[k] == t:
            return self.positions[k].copy()
        t0, t1 = times[k - 1], times[k]
        if t1 - t0 > self.max_gap:
            raise PoseLookupError(
                f"time {t:.9g} falls in a gap of {t1 - t0:.6g} between poses at {t0:.9g} "
                f"and {t1:.9g} (max_gap={self.max_gap:g})",
                SKIP_POSE_GAP,
            )
        w = (t - t0) / (t1 - t0)
        return (1.0 - w) * self.positions[k - 1] + w * self.positions[k]
