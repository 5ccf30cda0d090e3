"""Streams of robot observations: where the robot was and what it saw (positions and recognizer, docs/method.md, section 1).

A *source* is an iterable of :class:`Frame` records, in time order, each holding a
timestamp, a position ``(x, y)`` and either an image (to be passed through an object
recognizer, see :mod:`semmap.recognition`) or an object vector that is already known.
Three kinds of input are supported:

* a folder of images with a pose table (CSV): :class:`ImageFolderSource`;
* ROS 1 or ROS 2 bag files, read with the ``rosbags`` package (no ROS installation
  needed): :class:`RosbagSource`;
* object-vector files (ARFF or CSV, e.g. the COLD-semCTG ``paths/*.arff`` files):
  :class:`ObjectVectorSource`.

:func:`open_source` picks the right one from its arguments.

Every source has a :attr:`Source.stats` (:class:`SourceStats`) that counts the frames
it yielded and every input it had to skip, with the reason; skips are also logged on
the ``semmap.sources`` logger at WARNING level. Nothing is dropped silently. Sources
support ``len()`` (the number of frames they will try to yield, before skips), so
they can drive a progress bar.

Inputs that cannot be used at all (missing file or column, non-numeric value, image
without a pose, missing or ambiguous topic, unreadable bag) raise
:class:`~semmap.exceptions.InputError` with a message naming the file, row or topic.
"""
from __future__ import annotations

import abc
import bisect
import csv
import io
import logging
import math
import os
import re
from collections import Counter
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np

from .exceptions import InputError
from .validation import existing_file

__all__ = [
    "DEFAULT_MAX_GAP",
    "IMAGE_EXTENSIONS",
    "IMAGE_MESSAGE_TYPES",
    "POSE_MESSAGE_TYPES",
    "Frame",
    "SourceStats",
    "PoseTrack",
    "PoseLookupError",
    "Source",
    "ImageFolderSource",
    "RosbagSource",
    "ObjectVectorSource",
    "open_source",
    "read_pose_table",
]

log = logging.getLogger(__name__)

#: Largest time between two consecutive poses across which a position is interpolated
#: (seconds, or the unit of a pose table's timestamp column).
DEFAULT_MAX_GAP = 1.0

#: File name extensions (lower case) recognised as images in an image folder.
IMAGE_EXTENSIONS = frozenset(
    {".png", ".jpg", ".jpeg", ".bmp", ".gif", ".ppm", ".pgm", ".pnm", ".tif", ".tiff", ".webp"}
)

#: ROS message types read as images.
IMAGE_MESSAGE_TYPES = ("sensor_msgs/msg/Image", "sensor_msgs/msg/CompressedImage")

#: ROS message types read as poses (only the x and y of the position are used).
POSE_MESSAGE_TYPES = (
    "nav_msgs/msg/Odometry",
    "geometry_msgs/msg/PoseStamped",
    "geometry_msgs/msg/PoseWithCovarianceStamped",
)

_TIMESTAMP_COLUMNS = ("timestamp", "time")
_FILE_COLUMNS = ("file", "filename")
_CATEGORY_COLUMN = "category"

# Skip reasons counted in SourceStats.
SKIP_UNREADABLE_IMAGE = "unreadable image"
SKIP_CORRUPT_MESSAGE = "corrupt message"
SKIP_CORRUPT_IMAGE = "corrupt image data"
SKIP_OUTSIDE_POSES = "image outside pose time range"
SKIP_POSE_GAP = "pose gap longer than max_gap"
SKIP_DUPLICATE_POSE = "duplicate pose timestamp (last kept)"


# --------------------------------------------------------------------------- records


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

    Examples
    --------
    >>> import numpy as np
    >>> Frame(12.5, np.array([1.0, 2.0]), objects=np.array([0.9, 0.0]))
    Frame(t=12.5, position=(1, 2), objects=(2,), origin='')
    """

    timestamp: float
    position: np.ndarray
    image: np.ndarray | None = None
    objects: np.ndarray | None = None
    category: int | str | None = None
    origin: str = ""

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

    def record_skip(self, reason: str, detail: str) -> None:
        """Count one skipped input.

        The first ``max_examples`` skips of each reason are logged at WARNING level and
        kept in :attr:`examples`, later ones at DEBUG level; the source logs a summary
        at the end of a pass that skipped anything.
        """
        self.skipped[reason] += 1
        kept = self.examples.setdefault(reason, [])
        if len(kept) < self.max_examples:
            kept.append(detail)
            log.warning("skipped (%s): %s", reason, detail)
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


# --------------------------------------------------------------------------- poses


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
    semmap.sources.PoseLookupError: time 3 is outside the pose time range [0, 2]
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


# --------------------------------------------------------------------------- base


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
            log.warning("%s: %s", self.description, self.stats)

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

    def __repr__(self) -> str:
        return f"<{type(self).__name__} {self.description}>"


# --------------------------------------------------------------------------- tables


def _parse_number(text: str, where: str, column: str) -> float:
    value = text.strip()
    if not value:
        raise InputError(f"{where}: column '{column}' is empty")
    try:
        number = float(value)
    except ValueError:
        raise InputError(f"{where}: column '{column}' is not a number: {value!r}") from None
    if not math.isfinite(number):
        raise InputError(f"{where}: column '{column}' is not finite: {value!r}")
    return number


def _read_csv(path: Path) -> tuple[list[str], list[tuple[int, list[str]]]]:
    """Header (stripped) and ``(line number, fields)`` rows; blank and ``#`` lines skipped."""
    existing_file(path)
    try:
        text = path.read_text(encoding="utf-8-sig")
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"{path}: cannot read ({exc})") from None
    reader = csv.reader(io.StringIO(text))
    header: list[str] | None = None
    rows: list[tuple[int, list[str]]] = []
    try:
        for fields in reader:
            if not fields or all(not f.strip() for f in fields) or fields[0].lstrip().startswith("#"):
                continue
            if header is None:
                header = [f.strip() for f in fields]
                continue
            if len(fields) != len(header):
                raise InputError(
                    f"{path}, line {reader.line_num}: {len(fields)} fields, "
                    f"header has {len(header)}"
                )
            rows.append((reader.line_num, fields))
    except csv.Error as exc:
        raise InputError(f"{path}, line {reader.line_num}: {exc}") from None
    if header is None:
        raise InputError(f"{path}: empty file (no header)")
    lowered = [h.lower() for h in header]
    duplicated = sorted({h for h in lowered if lowered.count(h) > 1})
    if duplicated:
        raise InputError(f"{path}: duplicate columns {duplicated}")
    return header, rows


def _find_column(header: list[str], names: Sequence[str]) -> int | None:
    lowered = [h.lower() for h in header]
    for name in names:
        if name in lowered:
            return lowered.index(name)
    return None


@dataclass
class PoseTable:
    """A pose table read by :func:`read_pose_table`.

    ``times`` is None without a timestamp column, ``files`` None without a file column;
    ``lines[i]`` is the line number of row i in ``path``.
    """

    path: Path
    positions: np.ndarray
    times: np.ndarray | None
    files: list[str] | None
    lines: list[int]

    def label(self, i: int) -> str:
        return f"{self.path.name}, line {self.lines[i]}"


def read_pose_table(path: str | Path) -> PoseTable:
    """Read a pose table CSV.

    The file has a header row. Columns (case-insensitive): ``x`` and ``y``
    (required), ``timestamp`` (or ``time``) and/or ``file`` (or ``filename``) — at
    least one of those two unless the images are paired in sorted order. Other
    columns are ignored. Blank lines and lines starting with ``#`` are skipped.

    Raises
    ------
    InputError
        Missing file or column, a row with the wrong number of fields, an empty or
        non-numeric ``x``, ``y`` or ``timestamp``, or no rows.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> path = pathlib.Path(tempfile.mkdtemp()) / "poses.csv"
    >>> _ = path.write_text("file,x,y\\na.png,0.0,0.0\\nb.png,0.3,0.1\\n")
    >>> table = read_pose_table(path)
    >>> table.files, table.positions.tolist(), table.times
    (['a.png', 'b.png'], [[0.0, 0.0], [0.3, 0.1]], None)
    """
    path = Path(path)
    header, rows = _read_csv(path)
    ix, iy = _find_column(header, ["x"]), _find_column(header, ["y"])
    missing = [name for name, i in (("x", ix), ("y", iy)) if i is None]
    if missing:
        raise InputError(f"{path}: missing column(s) {missing}; header is {header}")
    it = _find_column(header, _TIMESTAMP_COLUMNS)
    i_file = _find_column(header, _FILE_COLUMNS)
    if not rows:
        raise InputError(f"{path}: no pose rows")
    positions = np.empty((len(rows), 2))
    times = np.empty(len(rows)) if it is not None else None
    files: list[str] | None = [] if i_file is not None else None
    lines = []
    for k, (line, fields) in enumerate(rows):
        where = f"{path}, line {line}"
        positions[k, 0] = _parse_number(fields[ix], where, header[ix])
        positions[k, 1] = _parse_number(fields[iy], where, header[iy])
        if times is not None:
            times[k] = _parse_number(fields[it], where, header[it])
        if files is not None:
            name = fields[i_file].strip()
            if not name:
                raise InputError(f"{where}: column '{header[i_file]}' is empty")
            files.append(name)
        lines.append(line)
    return PoseTable(path, positions, times, files, lines)


# --------------------------------------------------------------------------- image folder


def _natural_key(name: str) -> list:
    return [int(part) if part.isdigit() else part.lower() for part in re.split(r"(\d+)", name)]


_NUMBER = r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?"
_STAMP_NAME = re.compile(rf"^[tT]?({_NUMBER})(?:_.*)?$")


def timestamp_from_name(name: str) -> float | None:
    """The timestamp encoded in an image file name, or None.

    The stem must be a number, optionally prefixed with ``t`` and optionally followed
    by ``_`` and anything (the COLD naming ``t<time>_x<x>_y<y>_a<angle>``).

    Examples
    --------
    >>> timestamp_from_name("1170506396.170189.png")
    1170506396.170189
    >>> timestamp_from_name("t1170506396.170189_x0.016758_y0.005236_a-0.001084.jpeg")
    1170506396.170189
    >>> timestamp_from_name("frame_0001.png") is None
    True
    """
    match = _STAMP_NAME.match(Path(name).stem)
    return float(match.group(1)) if match else None


def _load_image(path: Path) -> np.ndarray:
    from PIL import Image

    with Image.open(path) as img:
        img.load()
        return np.asarray(img.convert("RGB"), dtype=np.uint8)


class ImageFolderSource(Source):
    """Images in a folder, each with a position from a pose table (CSV).

    Parameters
    ----------
    images : str or Path
        Folder of image files (extensions in :data:`IMAGE_EXTENSIONS`, not recursive;
        other files are ignored).
    poses : str or Path, optional
        Pose table, see :func:`read_pose_table`. Default: ``poses.csv`` in the folder.
    pair_by : {"auto", "file", "timestamp", "order"}
        How images and poses are paired:

        * ``"file"``: the table's ``file`` column names each image (its file name, or
          its name without extension). Every image needs a row and every row an image.
          Frame times come from the ``timestamp`` column when there is one (frames
          are sorted by it), else the row order.
        * ``"timestamp"``: image names are timestamps (see
          :func:`timestamp_from_name`); the pose is linearly interpolated at the
          image time between the two poses around it, if they are at most
          ``max_gap`` apart. The table is sorted by time; repeated timestamps with the
          same position are merged, with different positions they are an error.
        * ``"order"``: the i-th image in natural name order ("img2" before "img10")
          gets the i-th pose (table order, or time order with a ``timestamp`` column);
          the counts must be equal.
        * ``"auto"``: ``"file"`` with a file column, else ``"timestamp"`` when there is
          a timestamp column and every image name is a timestamp, else ``"order"``.
    max_gap : float
        Largest time between two poses across which a position is interpolated
        (``"timestamp"`` pairing), in the unit of the timestamp column.

    Raises
    ------
    InputError
        At construction: missing folder or table, no images, a bad table (see
        :func:`read_pose_table`), an image without a pose (no row, outside the
        table's time range, or inside a gap longer than ``max_gap``), a row naming
        an image that is not in the folder, two images with the same timestamp.

    Notes
    -----
    Images are read lazily during iteration. An image that cannot be decoded is
    skipped, logged and counted in :attr:`stats` (reason ``"unreadable image"``).

    Examples
    --------
    >>> import tempfile, pathlib
    >>> import numpy as np
    >>> from PIL import Image
    >>> folder = pathlib.Path(tempfile.mkdtemp())
    >>> for name in ("a.png", "b.png"):
    ...     Image.fromarray(np.zeros((8, 8, 3), np.uint8)).save(folder / name)
    >>> _ = (folder / "poses.csv").write_text("file,x,y\\na.png,0.0,0.0\\nb.png,0.3,0.1\\n")
    >>> [(f.origin, f.position.tolist(), f.image.shape) for f in ImageFolderSource(folder)]
    [('a.png', [0.0, 0.0], (8, 8, 3)), ('b.png', [0.3, 0.1], (8, 8, 3))]
    """

    kind = "images"

    def __init__(
        self,
        images: str | Path,
        poses: str | Path | None = None,
        *,
        pair_by: Literal["auto", "file", "timestamp", "order"] = "auto",
        max_gap: float = DEFAULT_MAX_GAP,
    ):
        super().__init__()
        folder = Path(images)
        if folder.is_file():
            raise InputError(f"{folder}: is a file, expected an image folder")
        if not folder.is_dir():
            raise InputError(f"{folder}: image folder not found")
        if poses is None:
            poses = folder / "poses.csv"
            if not Path(poses).is_file():
                raise InputError(f"{folder}: no pose table given and no poses.csv in the folder")
        if pair_by not in ("auto", "file", "timestamp", "order"):
            raise InputError(f"pair_by must be 'auto', 'file', 'timestamp' or 'order', got {pair_by!r}")
        if not (max_gap > 0):
            raise InputError(f"max_gap must be positive, got {max_gap!r}")
        self.folder = folder
        self.max_gap = float(max_gap)
        files = sorted(
            (p for p in folder.iterdir()
             if p.is_file() and not p.name.startswith(".") and p.suffix.lower() in IMAGE_EXTENSIONS),
            key=lambda p: _natural_key(p.name),
        )
        if not files:
            raise InputError(f"{folder}: no image files ({', '.join(sorted(IMAGE_EXTENSIONS))})")
        table = read_pose_table(poses)
        self.pose_table = table
        if pair_by == "auto":
            if table.files is not None:
                pair_by = "file"
            elif table.times is not None and all(timestamp_from_name(p.name) is not None for p in files):
                pair_by = "timestamp"
            else:
                pair_by = "order"
        self.pair_by = pair_by
        pairing = {"file": self._pair_by_file, "timestamp": self._pair_by_timestamp,
                   "order": self._pair_by_order}[pair_by]
        #: ``(timestamp, position, image path)`` per frame, in time order.
        self.entries: list[tuple[float, np.ndarray, Path]] = pairing(files, table)

    @property
    def description(self) -> str:
        return (f"{len(self.entries)} images in {self.folder} with poses from "
                f"{self.pose_table.path.name} (paired by {self.pair_by})")

    def __len__(self) -> int:
        return len(self.entries)

    def _pair_by_file(self, files: list[Path], table: PoseTable) -> list:
        if table.files is None:
            raise InputError(f"{table.path}: pairing by file needs a 'file' or 'filename' column")
        by_name = {p.name: p for p in files}
        by_stem: dict[str, list[Path]] = {}
        for p in files:
            by_stem.setdefault(p.stem, []).append(p)
        row_of: dict[Path, int] = {}
        for i, name in enumerate(table.files):
            base = Path(name).name
            image = by_name.get(base)
            if image is None and len(by_stem.get(base, [])) == 1:
                image = by_stem[base][0]
            if image is None:
                raise InputError(f"{table.label(i)}: image {name!r} is not in {self.folder}")
            if image in row_of:
                j = row_of[image]
                same = np.array_equal(table.positions[i], table.positions[j]) and (
                    table.times is None or table.times[i] == table.times[j])
                if not same:
                    raise InputError(
                        f"{table.label(i)}: image {image.name!r} already has a different pose "
                        f"at {table.label(j)}"
                    )
                continue
            row_of[image] = i
        unposed = [p.name for p in files if p not in row_of]
        if unposed:
            raise InputError(
                f"{len(unposed)} image(s) in {self.folder} without a pose in {table.path.name}: "
                f"{', '.join(unposed[:5])}{' ...' if len(unposed) > 5 else ''}"
            )
        rows = sorted(row_of.items(), key=lambda item: item[1])
        if table.times is not None:
            rows.sort(key=lambda item: table.times[item[1]])  # stable: ties keep table order
        return [
            (float(table.times[i]) if table.times is not None else float(k), table.positions[i].copy(), image)
            for k, (image, i) in enumerate(rows)
        ]

    def _pair_by_timestamp(self, files: list[Path], table: PoseTable) -> list:
        if table.times is None:
            raise InputError(f"{table.path}: pairing by timestamp needs a 'timestamp' column")
        labels = [table.label(i) for i in range(len(table.lines))]
        track, _ = PoseTrack.from_samples(table.times, table.positions, max_gap=self.max_gap,
                                          labels=labels, on_conflict="error")
        stamped = []
        for p in files:
            t = timestamp_from_name(p.name)
            if t is None:
                raise InputError(
                    f"{p}: file name is not a timestamp (pair_by='timestamp'); "
                    f"use pair_by='order' or a 'file' column in the pose table"
                )
            stamped.append((t, p))
        stamped.sort(key=lambda item: item[0])
        for (t0, p0), (t1, p1) in zip(stamped, stamped[1:]):
            if t0 == t1:
                raise InputError(f"{p0.name} and {p1.name} have the same timestamp {t0:.9g}")
        entries = []
        for t, p in stamped:
            try:
                position = track.at(t)
            except PoseLookupError as exc:
                raise InputError(f"{p}: image without a pose in {table.path.name}: {exc}") from None
            entries.append((t, position, p))
        return entries

    def _pair_by_order(self, files: list[Path], table: PoseTable) -> list:
        n_rows = len(table.lines)
        if n_rows != len(files):
            raise InputError(
                f"pairing images in sorted order needs one pose per image: {len(files)} images "
                f"in {self.folder}, {n_rows} rows in {table.path.name} (a 'file' column, or "
                f"image names that are timestamps, allow other pairings)"
            )
        order = list(range(n_rows))
        if table.times is not None:
            order.sort(key=lambda i: table.times[i])
            for a, b in zip(order, order[1:]):
                if table.times[a] == table.times[b]:
                    raise InputError(
                        f"{table.label(b)}: duplicate timestamp {table.times[b]:.9g} "
                        f"(also at line {table.lines[a]}); cannot pair in order"
                    )
        return [
            (float(table.times[i]) if table.times is not None else float(k), table.positions[i].copy(), image)
            for k, (i, image) in enumerate(zip(order, files))
        ]

    def _frames(self) -> Iterator[Frame]:
        for t, position, path in self.entries:
            try:
                image = _load_image(path)
            except FileNotFoundError:
                raise InputError(f"{path}: image disappeared from the folder") from None
            except Exception as exc:  # PIL raises several types for bad files
                self.stats.record_skip(SKIP_UNREADABLE_IMAGE, f"{path}: {exc}")
                continue
            yield Frame(t, position.copy(), image=image, origin=path.name)


# --------------------------------------------------------------------------- ROS bags


def _stamp_seconds(msg: Any, bag_time_ns: int) -> float:
    """Header stamp in seconds; the bag's receive time when the stamp is unset (zero)."""
    header = getattr(msg, "header", None)
    stamp = getattr(header, "stamp", None)
    if stamp is not None:
        sec, nsec = int(stamp.sec), int(stamp.nanosec)
        if sec or nsec:
            return sec + nsec * 1e-9
    return bag_time_ns * 1e-9


def _pose_xy(msg: Any, msgtype: str) -> tuple[float, float]:
    if msgtype == "geometry_msgs/msg/PoseStamped":
        position = msg.pose.position
    else:  # Odometry and PoseWithCovarianceStamped: pose is a PoseWithCovariance
        position = msg.pose.pose.position
    return float(position.x), float(position.y)


class _CorruptImage(Exception):
    pass


_RAW_ENCODINGS = {
    # encoding: (channels, channel order to get RGB)
    "rgb8": (3, [0, 1, 2]),
    "bgr8": (3, [2, 1, 0]),
    "8uc3": (3, [2, 1, 0]),  # OpenCV convention (cv_bridge)
    "rgba8": (4, [0, 1, 2]),
    "bgra8": (4, [2, 1, 0]),
    "8uc4": (4, [2, 1, 0]),
    "mono8": (1, [0, 0, 0]),
    "8uc1": (1, [0, 0, 0]),
}


def _decode_raw_image(msg: Any, topic: str) -> np.ndarray:
    encoding = str(msg.encoding).lower()
    if encoding not in _RAW_ENCODINGS:
        raise InputError(
            f"topic {topic}: image encoding {msg.encoding!r} is not supported "
            f"(supported: rgb8, bgr8, mono8, rgba8, bgra8, 8UC1, 8UC3, 8UC4)"
        )
    channels, order = _RAW_ENCODINGS[encoding]
    height, width, step = int(msg.height), int(msg.width), int(msg.step)
    data = np.asarray(msg.data, dtype=np.uint8).reshape(-1)
    if height <= 0 or width <= 0:
        raise _CorruptImage(f"size {width}x{height}")
    if step < width * channels or data.size < height * step:
        raise _CorruptImage(
            f"{data.size} bytes for {width}x{height} {msg.encoding} with step {step}"
        )
    rows = data[: height * step].reshape(height, step)[:, : width * channels]
    pixels = rows.reshape(height, width, channels)
    return np.ascontiguousarray(pixels[:, :, order])


def _decode_compressed_image(msg: Any) -> np.ndarray:
    from PIL import Image

    try:
        with Image.open(io.BytesIO(np.asarray(msg.data, dtype=np.uint8).tobytes())) as img:
            img.load()
            return np.asarray(img.convert("RGB"), dtype=np.uint8)
    except Exception as exc:
        raise _CorruptImage(f"cannot decode {getattr(msg, 'format', '')!r} data: {exc}") from None


class RosbagSource(Source):
    """Images from a ROS 1 or ROS 2 bag, each with the pose interpolated at its time.

    Read with ``rosbags`` (``pip install rosbags``); no ROS installation is needed.

    Parameters
    ----------
    path : str or Path, or a sequence of them
        A ROS 1 ``.bag`` file (or several, read as one), or a ROS 2 bag (its directory,
        or a single ``.db3`` or ``.mcap`` file).
    image_topic : str, optional
        Topic of type ``sensor_msgs/msg/Image`` (encodings rgb8, bgr8, mono8, rgba8,
        bgra8 and the OpenCV names 8UC1/8UC3/8UC4) or ``sensor_msgs/msg/CompressedImage``
        (any format PIL decodes). Default: the only topic of such a type.
    pose_topic : str, optional
        Topic of type ``nav_msgs/msg/Odometry``, ``geometry_msgs/msg/PoseStamped`` or
        ``geometry_msgs/msg/PoseWithCovarianceStamped``; the x and y of the position
        are used. Default: the only topic of such a type.
    max_gap : float
        Largest time (seconds) between two consecutive poses across which a position
        is interpolated.

    Raises
    ------
    InputError
        At construction: the bag is missing, truncated or unreadable; a named topic is
        not in the bag or has the wrong type; no topic, or several, of the needed type
        when the topic is not named (the message lists the candidates). During
        iteration: the bag cannot be read further, or an image encoding is not
        supported.

    Notes
    -----
    Times are header stamps in seconds (the bag's receive time when a stamp is zero).
    All poses are read first, sorted by time; for repeated stamps with different
    positions the last received pose is kept (counted in :attr:`stats`). Images are
    yielded in recording order, each at the position linearly interpolated at its
    stamp. Skipped and counted in :attr:`stats`: messages that cannot be deserialized
    (``"corrupt message"``), images whose data do not decode (``"corrupt image data"``),
    images before the first or after the last pose (``"image outside pose time
    range"``) or in a pose gap longer than ``max_gap``.

    Examples
    --------
    With a bag of your robot (``tests/test_sources.py`` and the tutorial
    ``docs/tutorials/bag.py`` write small ones with rosbags):

    >>> source = RosbagSource("tour.bag", image_topic="/camera/image/compressed")  # doctest: +SKIP
    >>> for frame in source:  # doctest: +SKIP
    ...     print(frame.timestamp, frame.position, frame.image.shape)
    """

    kind = "images"

    def __init__(
        self,
        path: str | Path | Sequence[str | Path],
        image_topic: str | None = None,
        pose_topic: str | None = None,
        *,
        max_gap: float = DEFAULT_MAX_GAP,
    ):
        super().__init__()
        try:
            import rosbags  # noqa: F401
        except ImportError:
            raise ImportError(
                "reading bag files needs the 'rosbags' package: pip install rosbags "
                "(or pip install semmap[ros])"
            ) from None
        paths = [Path(path)] if isinstance(path, (str, Path)) else [Path(p) for p in path]
        if not paths:
            raise InputError("no bag file given")
        for p in paths:
            if not p.exists():
                raise InputError(f"{p}: bag file not found")
        if not (max_gap > 0):
            raise InputError(f"max_gap must be positive, got {max_gap!r}")
        self.paths = paths
        self.max_gap = float(max_gap)
        self._name = ", ".join(str(p) for p in paths)
        with self._open() as reader:
            topics = {name: (info.msgtype, info.msgcount)
                      for name, info in self._call(lambda: reader.topics).items()}
        self.topics: dict[str, tuple[str | None, int]] = topics
        self.image_topic = self._choose_topic(image_topic, IMAGE_MESSAGE_TYPES, "image", "image_topic")
        self.pose_topic = self._choose_topic(pose_topic, POSE_MESSAGE_TYPES, "pose", "pose_topic")
        self.image_type = topics[self.image_topic][0]
        self.pose_type = topics[self.pose_topic][0]

    # ---- reader plumbing: every rosbags failure becomes an InputError naming the bag

    def _call(self, func):
        try:
            return func()
        except InputError:
            raise
        except Exception as exc:
            raise InputError(f"{self._name}: cannot read bag ({type(exc).__name__}: {exc})") from None

    def _open(self):
        from rosbags.highlevel import AnyReader
        from rosbags.typesys import Stores, get_typestore

        is_ros2 = any(p.suffix != ".bag" for p in self.paths)
        typestore = get_typestore(Stores.LATEST if is_ros2 else Stores.ROS1_NOETIC)

        def make():
            reader = AnyReader(self.paths, default_typestore=typestore)
            reader.open()
            return reader

        reader = self._call(make)
        return _ClosingReader(reader)

    def _messages(self, reader, connections) -> Iterator[tuple[Any, int, bytes]]:
        iterator = self._call(lambda: iter(reader.messages(connections=connections)))
        while True:
            try:
                item = next(iterator)
            except StopIteration:
                return
            except Exception as exc:
                raise InputError(
                    f"{self._name}: cannot read bag further, it may be truncated or corrupt "
                    f"({type(exc).__name__}: {exc})"
                ) from None
            yield item

    def _choose_topic(self, topic: str | None, types: Sequence[str], what: str, argument: str) -> str:
        listing = ", ".join(f"{name} ({msgtype})" for name, (msgtype, _) in sorted(self.topics.items())) or "none"
        if topic is not None:
            if topic not in self.topics:
                raise InputError(f"{self._name}: {what} topic {topic!r} is not in the bag; topics: {listing}")
            msgtype = self.topics[topic][0]
            if msgtype not in types:
                raise InputError(
                    f"{self._name}: topic {topic!r} has type {msgtype}, not a {what} type "
                    f"({', '.join(types)})"
                )
            return topic
        candidates = sorted(name for name, (msgtype, _) in self.topics.items() if msgtype in types)
        if not candidates:
            raise InputError(
                f"{self._name}: no {what} topic (types {', '.join(types)}); topics: {listing}"
            )
        if len(candidates) > 1:
            raise InputError(
                f"{self._name}: several {what} topics, choose one with {argument}=: "
                + ", ".join(f"{name} ({self.topics[name][0]})" for name in candidates)
            )
        return candidates[0]

    # ---- iteration

    @property
    def description(self) -> str:
        return (f"{self._name}: images from {self.image_topic} ({self.image_type}), "
                f"poses from {self.pose_topic} ({self.pose_type})")

    def __len__(self) -> int:
        return int(self.topics[self.image_topic][1])

    def _read_poses(self, reader) -> PoseTrack:
        connections = [c for c in reader.connections if c.topic == self.pose_topic]
        times, positions = [], []
        for index, (connection, bag_time, raw) in enumerate(self._messages(reader, connections)):
            try:
                msg = reader.deserialize(raw, connection.msgtype)
                stamp = _stamp_seconds(msg, bag_time)
                xy = _pose_xy(msg, connection.msgtype)
                if not all(math.isfinite(v) for v in (stamp, *xy)):
                    raise ValueError(f"non-finite pose: time {stamp!r}, position {xy!r}")
                times.append(stamp)
                positions.append(xy)
            except Exception as exc:
                self.stats.record_skip(
                    "corrupt pose message", f"{self.pose_topic}[{index}] at {bag_time * 1e-9:.9f} s: {exc}"
                )
        if not times:
            raise InputError(f"{self._name}: no readable pose message on {self.pose_topic}")
        track, conflicts = PoseTrack.from_samples(times, positions, max_gap=self.max_gap, on_conflict="last")
        for _ in range(conflicts):
            self.stats.skipped[SKIP_DUPLICATE_POSE] += 1
        if conflicts:
            log.warning("%s: %d pose(s) with a repeated stamp and a different position; kept the last",
                        self.pose_topic, conflicts)
        return track

    def _frames(self) -> Iterator[Frame]:
        with self._open() as reader:
            track = self._read_poses(reader)
            connections = [c for c in reader.connections if c.topic == self.image_topic]
            for index, (connection, bag_time, raw) in enumerate(self._messages(reader, connections)):
                origin = f"{self.image_topic}[{index}]"
                try:
                    msg = reader.deserialize(raw, connection.msgtype)
                    stamp = _stamp_seconds(msg, bag_time)
                except Exception as exc:
                    self.stats.record_skip(SKIP_CORRUPT_MESSAGE, f"{origin} at {bag_time * 1e-9:.9f} s: {exc}")
                    continue
                try:
                    position = track.at(stamp)
                except PoseLookupError as exc:
                    self.stats.record_skip(exc.reason, f"{origin}: {exc}")
                    continue
                try:
                    if connection.msgtype == "sensor_msgs/msg/CompressedImage":
                        image = _decode_compressed_image(msg)
                    else:
                        image = _decode_raw_image(msg, self.image_topic)
                except _CorruptImage as exc:
                    self.stats.record_skip(SKIP_CORRUPT_IMAGE, f"{origin} at {stamp:.9f} s: {exc}")
                    continue
                yield Frame(stamp, position, image=image, origin=origin)


class _ClosingReader:
    """Context manager closing an open AnyReader, whatever happens."""

    def __init__(self, reader):
        self.reader = reader

    def __enter__(self):
        return self.reader

    def __exit__(self, *exc_info):
        try:
            self.reader.close()
        except Exception:
            pass
        return False


# --------------------------------------------------------------------------- object vectors


def _as_category(values: list[str]) -> list[int | str]:
    """Category labels as ints when all are integers, else as stripped strings."""
    stripped = [v.strip() for v in values]
    try:
        return [int(v) for v in stripped]
    except ValueError:
        return stripped


class ObjectVectorSource(Source):
    """Positions with known object vectors, from an ARFF or CSV file.

    Columns (case-insensitive for the reserved names): ``x``, ``y``, then one numeric
    column per object (their names are the object names, in file order), an optional
    ``category`` (kept on each frame as an int when all values are integers, else a
    string) and an optional ``timestamp`` (or ``time``; otherwise the row index is the
    time). Rows are yielded in file order. The COLD-semCTG ``paths/*.arff`` files have
    this layout.

    Parameters
    ----------
    path : str or Path
        ``.arff`` file (read with :func:`scipy.io.arff.loadarff`) or ``.csv`` file with
        a header row.

    Raises
    ------
    InputError
        Missing or unreadable file, missing ``x``/``y``, no object column, a
        non-numeric column, or a missing, non-numeric or out-of-[0, 1] value (the
        message names the row and column).

    Examples
    --------
    >>> import tempfile, pathlib
    >>> table = pathlib.Path(tempfile.mkdtemp()) / "tour.csv"
    >>> _ = table.write_text("x,y,stove,desk\\n0.0,0.0,0.9,0.0\\n0.5,0.0,0.8,0.1\\n")
    >>> frames = list(ObjectVectorSource(table))
    >>> frames[1].position.tolist(), frames[1].objects.tolist()
    ([0.5, 0.0], [0.8, 0.1])
    """

    kind = "objects"

    def __init__(self, path: str | Path):
        super().__init__()
        self.path = existing_file(path)
        if self.path.suffix.lower() == ".arff":
            header, columns, lines = self._read_arff()
        else:
            header, columns, lines = self._read_csv()
        self._build(header, columns, lines)

    def _read_arff(self):
        from scipy.io import arff

        from .datasets import check_arff_rows

        try:
            data, meta = arff.loadarff(str(self.path))
        except Exception as exc:
            raise InputError(f"{self.path}: not a readable ARFF file ({exc})") from None
        header = list(meta.names())
        check_arff_rows(self.path, len(header), InputError)  # loadarff drops extra fields silently
        columns: dict[str, Any] = {}
        for name in header:
            kind = meta[name][0]
            if kind == "numeric":
                columns[name] = np.asarray(data[name], dtype=np.float64)
            else:
                columns[name] = [v.decode() if isinstance(v, bytes) else str(v) for v in data[name]]
        # loadarff gives no line numbers; report data rows 1-based.
        lines = [f"data row {i + 1}" for i in range(len(data))]
        return header, columns, lines

    def _read_csv(self):
        header, rows = _read_csv(self.path)
        columns: dict[str, Any] = {name: [fields[k] for _, fields in rows] for k, name in enumerate(header)}
        lines = [f"line {line}" for line, _ in rows]
        return header, columns, lines

    def _build(self, header: list[str], columns: dict[str, Any], lines: list[str]) -> None:
        lowered = {h.lower(): h for h in header}
        missing = [c for c in ("x", "y") if c not in lowered]
        if missing:
            raise InputError(f"{self.path}: missing column(s) {missing}; columns are {header}")
        if not lines:
            raise InputError(f"{self.path}: no rows")
        time_name = next((lowered[c] for c in _TIMESTAMP_COLUMNS if c in lowered), None)
        category_name = lowered.get(_CATEGORY_COLUMN)
        reserved = {lowered["x"], lowered["y"], time_name, category_name}
        object_columns = [h for h in header if h not in reserved]
        if not object_columns:
            raise InputError(f"{self.path}: no object columns besides {sorted(n for n in reserved if n)}")

        def numeric(name: str, check_unit: bool) -> np.ndarray:
            values = columns[name]
            if isinstance(values, np.ndarray):
                array = values
                bad = np.flatnonzero(~np.isfinite(array))
                if bad.size:
                    raise InputError(f"{self.path}, {lines[bad[0]]}: column '{name}' is missing or not finite")
            else:
                if all(isinstance(v, str) for v in values) and self.path.suffix.lower() == ".arff":
                    raise InputError(f"{self.path}: column '{name}' is not numeric")
                array = np.array([_parse_number(v, f"{self.path}, {line}", name)
                                  for v, line in zip(values, lines)])
            if check_unit:
                bad = np.flatnonzero((array < 0.0) | (array > 1.0))
                if bad.size:
                    raise InputError(
                        f"{self.path}, {lines[bad[0]]}: column '{name}' value {float(array[bad[0]])!r} "
                        f"is outside [0, 1] (object certainties)"
                    )
            return array

        self.object_names = tuple(object_columns)
        self.positions = np.column_stack([numeric(lowered["x"], False), numeric(lowered["y"], False)])
        self.objects = np.column_stack([numeric(name, True) for name in object_columns])
        self.times = (numeric(time_name, False) if time_name is not None
                      else np.arange(len(lines), dtype=np.float64))
        self.categories: list[int | str] | None = None
        if category_name is not None:
            values = columns[category_name]
            if isinstance(values, np.ndarray):
                values = [repr(float(v)) if not float(v).is_integer() else str(int(v)) for v in values]
            self.categories = _as_category(values)
        self._lines = lines

    @property
    def description(self) -> str:
        return f"{len(self)} object vectors ({len(self.object_names)} objects) from {self.path}"

    def __len__(self) -> int:
        return int(self.positions.shape[0])

    def _frames(self) -> Iterator[Frame]:
        for i in range(len(self)):
            yield Frame(
                float(self.times[i]),
                self.positions[i].copy(),
                objects=self.objects[i].copy(),
                category=None if self.categories is None else self.categories[i],
                origin=f"{self.path.name}, {self._lines[i]}",
            )


# --------------------------------------------------------------------------- recognize once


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
    last = None
    for frame in frames:
        if last is None or frame.timestamp >= last + every - 1e-6:
            last = frame.timestamp
            yield frame


class VectorWriter:
    """Writes recognized frames as a CSV table :class:`ObjectVectorSource` reads back.

    Columns ``timestamp, x, y`` and one per object; every number is written with
    ``repr`` (the shortest text that reads back as the same float64), so mapping
    from the file gives the very model mapping from the images gave. The table is
    written to ``PATH.part`` and renamed to ``path`` by :meth:`close`; after an
    error (:meth:`discard`) an existing ``path`` is left as it was.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> path = pathlib.Path(tempfile.mkdtemp()) / "recognized.csv"
    >>> with VectorWriter(path, ("desk", "stove")) as out:
    ...     out.write(Frame(0.5, np.array([1.0, 2.0]), objects=np.array([0.25, 1 / 3])))
    >>> print(path.read_text().strip())
    timestamp,x,y,desk,stove
    0.5,1.0,2.0,0.25,0.3333333333333333
    >>> bool(ObjectVectorSource(path).objects[0, 1] == 1 / 3)
    True
    """

    def __init__(self, path: str | Path, object_names: Sequence[str]):
        self.path = Path(path)
        reserved = {"x", "y", *_TIMESTAMP_COLUMNS, _CATEGORY_COLUMN}
        clash = [n for n in object_names if n.lower() in reserved or "," in n or '"' in n]
        if clash:
            raise InputError(f"object names {clash} cannot be columns of a vector table")
        self.object_names = tuple(object_names)
        self._part = self.path.with_name(self.path.name + ".part")
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self._file = open(self._part, "w", encoding="utf-8", newline="")
        except OSError as exc:
            raise InputError(f"{self.path}: cannot write ({exc})") from None
        self._file.write(",".join(("timestamp", "x", "y") + self.object_names) + "\n")
        self.rows = 0

    def write(self, frame: Frame) -> None:
        values = (frame.timestamp, *frame.position, *frame.objects)
        self._file.write(",".join(repr(float(v)) for v in values) + "\n")
        self.rows += 1

    def close(self) -> Path:
        """Finish the table: ``PATH.part`` becomes ``path``."""
        if not self._file.closed:
            self._file.close()
            os.replace(self._part, self.path)
        return self.path

    def discard(self) -> None:
        """Drop what was written; ``path`` stays as it was."""
        if not self._file.closed:
            self._file.close()
            self._part.unlink(missing_ok=True)

    def __enter__(self) -> "VectorWriter":
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if exc_type is None:
            self.close()
        else:
            self.discard()


# --------------------------------------------------------------------------- entry point


def open_source(
    bag: str | Path | Sequence[str | Path] | None = None,
    image_topic: str | None = None,
    pose_topic: str | None = None,
    images: str | Path | None = None,
    poses: str | Path | None = None,
    vectors: str | Path | None = None,
    *,
    max_gap: float = DEFAULT_MAX_GAP,
    pair_by: Literal["auto", "file", "timestamp", "order"] = "auto",
) -> Source:
    """Open one input as a :class:`Source`.

    Give exactly one of ``bag`` (with optional ``image_topic`` and ``pose_topic``,
    :class:`RosbagSource`), ``images`` (with optional ``poses`` and ``pair_by``,
    :class:`ImageFolderSource`) or ``vectors`` (:class:`ObjectVectorSource`).

    Raises
    ------
    InputError
        No input or more than one, an argument that does not apply to the chosen
        input, or any error of the chosen source.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> table = pathlib.Path(tempfile.mkdtemp()) / "tour.csv"
    >>> _ = table.write_text("x,y,stove,desk\\n0.0,0.0,0.9,0.0\\n0.5,0.0,0.8,0.1\\n")
    >>> source = open_source(vectors=table)
    >>> source.kind, source.object_names, len(list(source))
    ('objects', ('stove', 'desk'), 2)
    >>> open_source()
    Traceback (most recent call last):
    ...
    semmap.exceptions.InputError: no input: give a bag file, an image folder (with a pose table) or a vector file
    """
    given = [name for name, value in (("bag", bag), ("images", images), ("vectors", vectors))
             if value is not None]
    if not given:
        raise InputError("no input: give a bag file, an image folder (with a pose table) or a vector file")
    if len(given) > 1:
        raise InputError(f"give only one input, got {' and '.join(given)}")
    if bag is None and (image_topic is not None or pose_topic is not None):
        raise InputError("image_topic and pose_topic apply to bag files only")
    if images is None and poses is not None:
        raise InputError("a pose table goes with an image folder (images=...)")
    if bag is not None:
        return RosbagSource(bag, image_topic=image_topic, pose_topic=pose_topic, max_gap=max_gap)
    if images is not None:
        return ImageFolderSource(images, poses, pair_by=pair_by, max_gap=max_gap)
    return ObjectVectorSource(vectors)
