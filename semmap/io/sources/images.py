"""A folder of images with a pose table (:class:`ImageFolderSource`)."""
from __future__ import annotations

import re
from collections.abc import Iterator
from pathlib import Path
from typing import Literal

import numpy as np

from ...exceptions import InputError
from .poses import DEFAULT_MAX_GAP, PoseLookupError, PoseTrack
from .records import SKIP_UNREADABLE_IMAGE, Frame, Source
from .tables import PoseTable, read_pose_table

#: File name extensions (lower case) recognised as images in an image folder.
IMAGE_EXTENSIONS = frozenset(
    {".png", ".jpg", ".jpeg", ".bmp", ".gif", ".ppm", ".pgm", ".pnm", ".tif", ".tiff", ".webp"}
)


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


def load_image(path: Path) -> np.ndarray:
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
                image = load_image(path)
            except FileNotFoundError:
                raise InputError(f"{path}: image disappeared from the folder") from None
            except Exception as exc:  # PIL raises several types for bad files
                self.stats.record_skip(SKIP_UNREADABLE_IMAGE, f"{path}: {exc}")
                continue
            yield Frame(t, position.copy(), image=image, origin=path.name)
