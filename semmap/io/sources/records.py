"""What every source yields and counts: :class:`Frame` records, :class:`SourceStats`, the :class:`Source` base."""
from __future__ import annotations

import abc
import logging
import math
from collections import Counter
from collections.abc import Iterator
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from ...exceptions import InputError
from .stamps import seconds_to_ns

#: every source logs its skips here (the name the docs give)
log = logging.getLogger("semmap.sources")



# Skip reasons counted in SourceStats.
SKIP_UNREADABLE_IMAGE = "unreadable image"


SKIP_CORRUPT_MESSAGE = "corrupt message"


SKIP_CORRUPT_IMAGE = "corrupt image data"


SKIP_OUTSIDE_POSES = "image outside pose time range"


SKIP_POSE_GAP = "pose gap longer than max_gap"


SKIP_DUPLICATE_POSE = "duplicate pose timestamp (last kept)"


@dataclass(frozen=True, eq=False)
class Frame:
    """One observation: where the robot was and what it saw.

    Attributes
    ----------
    timestamp : float
        Time of the observation, in seconds for bag files, in the unit of the
        timestamp column for tables, or the row/frame index when the input has no
        time.
    position : numpy.ndarray
        ``(2,)`` float64 array ``(x, y)``.
    image : numpy.ndarray or None
        ``(H, W, 3)`` uint8 RGB image, for image sources.
    objects : numpy.ndarray or None
        ``(n,)`` float64 object certainties in [0, 1], for object-vector sources (or
        after recognition, see :func:`semmap.recognition.recognize_frames`).
    category : int, str or None
        Ground-truth place category when the input has one (object-vector files).
    origin : str
        Where the frame came from (file name, ``topic[index]`` or ``file:line``),
        for messages.
    stamp_ns : int or None
        The exact time stamp in integer nanoseconds, where the input has one (the
        header stamp of a bag, a table's decimal timestamp): what the outputs write,
        so that a stamp comes out as it went in. ``timestamp`` is its nearest float.
    camera_frame : str or None
        The frame id of the image's header (the camera), where a bag gives one.

    Examples
    --------
    >>> import numpy as np
    >>> Frame(12.5, np.array([1.0, 2.0]), objects=np.array([0.9, 0.0]))
    Frame(t=12.5, position=(1, 2), objects=(2,), origin='')
    >>> Frame(1700000000.1, np.zeros(2), stamp_ns=1700000000100000000).nanoseconds()
    1700000000100000000
    """

    timestamp: float
    position: np.ndarray
    image: np.ndarray | None = None
    objects: np.ndarray | None = None
    category: int | str | None = None
    origin: str = ""
    stamp_ns: int | None = None
    camera_frame: str | None = None

    def nanoseconds(self) -> int | None:
        """The stamp in integer nanoseconds: :attr:`stamp_ns`, else the nearest to
        :attr:`timestamp` (None without a time)."""
        if self.stamp_ns is not None:
            return int(self.stamp_ns)
        if self.timestamp is None:
            return None
        return seconds_to_ns(self.timestamp)

    def __repr__(self) -> str:
        content = []
        if self.image is not None:
            content.append(f"image={self.image.shape[1]}x{self.image.shape[0]}")
        if self.objects is not None:
            content.append(f"objects=({self.objects.shape[0]},)")
        if self.category is not None:
            content.append(f"category={self.category!r}")
        x, y = self.position
        return (
            f"Frame(t={self.timestamp:.6g}, position=({x:.6g}, {y:.6g}), "
            f"{', '.join(content)}, origin={self.origin!r})"
        )


@dataclass
class SourceStats:
    """What a source did during its last pass: frames yielded, inputs skipped and why.

    Attributes
    ----------
    yielded : int
        Frames handed out.
    unstamped : collections.Counter
        Messages per topic whose header stamp was unset (zero) and that took the
        bag's receive time instead (they are not skipped).
    skipped : collections.Counter
        Skipped inputs per reason (e.g. ``"unreadable image"``, ``"corrupt message"``,
        ``"image outside pose time range"``).
    examples : dict
        Up to ``max_examples`` details (file, topic and index, error) per reason.

    Examples
    --------
    >>> stats = SourceStats()
    >>> stats.yielded = 10
    >>> stats.record_skip("unreadable image", "a.png: cannot identify image file")
    >>> stats.n_skipped
    1
    >>> print(stats)
    10 frames yielded, 1 skipped (1 unreadable image)
    """

    yielded: int = 0
    skipped: Counter = field(default_factory=Counter)
    examples: dict[str, list[str]] = field(default_factory=dict)
    max_examples: int = 5
    unstamped: Counter = field(default_factory=Counter)
    quiet: int = 0

    def record_skip(self, reason: str, detail: str, quiet: bool = False) -> None:
        """Count one skipped input.

        The first ``max_examples`` skips of each reason are logged at WARNING level and
        kept in :attr:`examples`, later ones at DEBUG level; the source logs a summary
        at the end of a pass that skipped anything. A ``quiet`` skip is logged at DEBUG
        level only: one the source explains once, as a whole (an image on another
        clock than the poses, see :meth:`Source.explain_empty`).
        """
        self.skipped[reason] += 1
        self.quiet += bool(quiet)
        kept = self.examples.setdefault(reason, [])
        if len(kept) < self.max_examples:
            kept.append(detail)
            (log.debug if quiet else log.warning)("skipped (%s): %s", reason, detail)
        else:
            log.debug("skipped (%s): %s", reason, detail)

    @property
    def n_skipped(self) -> int:
        """Total number of skipped inputs."""
        return sum(self.skipped.values())

    def __str__(self) -> str:
        text = f"{self.yielded} frames yielded"
        if self.skipped:
            reasons = ", ".join(f"{n} {reason}" for reason, n in self.skipped.most_common())
            text += f", {self.n_skipped} skipped ({reasons})"
        else:
            text += ", none skipped"
        return text


class Source(abc.ABC):
    """Iterable of :class:`Frame` records, in time order.

    Attributes
    ----------
    kind : {"images", "objects"}
        Whether frames carry images (need a recognizer) or object vectors.
    object_names : tuple of str or None
        Names of the object vector components (object-vector sources only).
    stats : SourceStats
        Counts of the current or last pass; reset at the start of each pass.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> table = pathlib.Path(tempfile.mkdtemp()) / "tour.csv"
    >>> _ = table.write_text("x,y,stove,desk\\n0.0,0.0,0.9,0.0\\n0.5,0.0,0.8,0.1\\n")
    >>> from semmap.io.sources import ObjectVectorSource
    >>> source = ObjectVectorSource(table)   # one of the Source kinds
    >>> [frame.timestamp for frame in source], source.stats.yielded
    ([0.0, 1.0], 2)
    """

    kind: Literal["images", "objects"]
    object_names: tuple[str, ...] | None = None

    def __init__(self) -> None:
        self.stats = SourceStats()

    def __iter__(self) -> Iterator[Frame]:
        self.stats = SourceStats()
        for frame in self._frames():
            self.stats.yielded += 1
            yield frame
        if self.stats.n_skipped:
            # skips explained as a whole (explain_empty) are not summed up again
            (log.warning if self.stats.n_skipped > self.stats.quiet else log.debug)(
                "%s: %s", self.description, self.stats)

    @abc.abstractmethod
    def _frames(self) -> Iterator[Frame]:
        """Yield the frames; report skips to ``self.stats``."""

    @abc.abstractmethod
    def __len__(self) -> int:
        """Number of frames a pass tries to yield (before skips)."""

    @property
    @abc.abstractmethod
    def description(self) -> str:
        """One line saying what is read."""

    def explain_empty(self) -> str:
        """Why the last pass yielded no frame, in one line (for an error message)."""
        return f"{self.description}: no frame could be read ({self.stats})"

    def __repr__(self) -> str:
        return f"<{type(self).__name__} {self.description}>"


def subsample(frames, every: float) -> Iterator[Frame]:
    """Frames at least ``every`` time units apart (seconds for bags), by time stamp.

    The first frame is kept, then each frame whose stamp is ``every`` or more after
    the last kept one (up to 1 microsecond less, so that a 30 Hz stream
    subsampled to ``every=0.1`` keeps every third frame despite rounding in its
    stamps). A camera at 30 Hz sees the same objects many times a second: with
    ``every`` given before recognition, the network runs only on the kept frames.

    Examples
    --------
    >>> frames = [Frame(t / 30, np.zeros(2)) for t in range(10)]
    >>> [round(f.timestamp * 30) for f in subsample(frames, 0.1)]
    [0, 3, 6, 9]
    """
    if not (every >= 0.0) or math.isinf(every):
        raise InputError(f"every must be a non-negative number of seconds, got {every!r}")
    step_ns = seconds_to_ns(every) - 1000  # a bag's stamps in integer nanoseconds: exact at 1.7e9 s as at 0
    last = last_ns = None
    for frame in frames:
        exact = frame.stamp_ns
        if exact is not None and last_ns is not None:
            keep = exact >= last_ns + step_ns
        else:
            keep = last is None or frame.timestamp >= last + every - 1e-6
        if keep:
            last, last_ns = frame.timestamp, exact
            yield frame
