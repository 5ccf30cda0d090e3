"""Streams of robot observations: where the robot was and what it saw (positions and recognizer, docs/method.md, section 1).

A *source* is an iterable of :class:`Frame` records, in time order, each holding a
timestamp, a position ``(x, y)`` and either an image (to be passed through an object
recognizer, see :mod:`semmap.recognition`) or an object vector that is already known.
Three kinds of input are supported:

* a folder of images with a pose table (CSV): :class:`ImageFolderSource`;
* ROS 1 or ROS 2 bag files, read with the ``rosbags`` package (no ROS installation
  needed): :class:`RosbagSource`, with poses from a pose topic or from ``/tf``, in
  the frame of the poses or another one the recording's transforms reach;
* object-vector files (ARFF or CSV, e.g. the COLD-semCTG ``paths/*.arff`` files):
  :class:`ObjectVectorSource`.

:func:`open_source` picks the right one from its arguments. The modules: :mod:`.records`
(frames, statistics, the base class), :mod:`.poses` (interpolation), :mod:`.transforms` (frames
over time, tf2's way), :mod:`.stamps` (integer nanoseconds and readable times), :mod:`.tables` (CSV pose
tables), :mod:`.images`, :mod:`.encodings` (camera pixel encodings), :mod:`.rosbag`, :mod:`.vectors`
(vector tables in and out).

Every source has a :attr:`Source.stats` (:class:`SourceStats`) that counts the frames
it yielded and every input it had to skip, with the reason; skips are also logged on
the ``semmap.io.sources`` logger at WARNING level. Nothing is dropped silently. Sources
support ``len()`` (the number of frames they will try to yield, before skips), so
they can drive a progress bar.

Inputs that cannot be used at all (missing file or column, non-numeric value, image
without a pose, missing or ambiguous topic, unreadable bag) raise
:class:`~semmap.exceptions.InputError` with a message naming the file, row or topic.
"""
from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Literal

from ...exceptions import InputError
from .images import IMAGE_EXTENSIONS, ImageFolderSource, timestamp_from_name
from .poses import DEFAULT_MAX_GAP, PoseLookupError, PoseTrack
from .records import (SKIP_CORRUPT_IMAGE, SKIP_CORRUPT_MESSAGE, SKIP_DUPLICATE_POSE, SKIP_OUTSIDE_POSES, SKIP_POSE_GAP,
                      SKIP_UNREADABLE_IMAGE, Frame, Source, SourceStats, subsample)
from .rosbag import IMAGE_MESSAGE_TYPES, POSE_MESSAGE_TYPES, TF_MESSAGE_TYPES, RosbagSource
from .stamps import format_stamp
from .tables import PoseTable, read_pose_table  # noqa: F401  (PoseTable: importable from here, as before)
from .vectors import ObjectVectorSource, VectorWriter

__all__ = [
    "DEFAULT_MAX_GAP", "IMAGE_EXTENSIONS", "IMAGE_MESSAGE_TYPES", "POSE_MESSAGE_TYPES", "TF_MESSAGE_TYPES", "Frame",
    "SourceStats", "format_stamp",
    "PoseTrack", "PoseLookupError", "Source", "ImageFolderSource", "RosbagSource", "ObjectVectorSource",
    "open_source", "read_pose_table", "subsample", "VectorWriter", "timestamp_from_name",
    "SKIP_UNREADABLE_IMAGE", "SKIP_CORRUPT_MESSAGE", "SKIP_CORRUPT_IMAGE", "SKIP_OUTSIDE_POSES", "SKIP_POSE_GAP",
    "SKIP_DUPLICATE_POSE",
]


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
    frame: str | None = None,
    base_frame: str | None = None,
) -> Source:
    """Open one input as a :class:`Source`.

    Give exactly one of ``bag`` (with optional ``image_topic``, ``pose_topic``,
    ``frame`` and ``base_frame``, :class:`RosbagSource`), ``images`` (with optional ``poses`` and ``pair_by``,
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
    if bag is None and (frame is not None or base_frame is not None):
        raise InputError("frame and base_frame apply to bag files only (the frames of its /tf)")
    if images is None and poses is not None:
        raise InputError("a pose table goes with an image folder (images=...)")
    if bag is not None:
        return RosbagSource(bag, image_topic=image_topic, pose_topic=pose_topic, max_gap=max_gap, frame=frame,
                            base_frame=base_frame)
    if images is not None:
        return ImageFolderSource(images, poses, pair_by=pair_by, max_gap=max_gap)
    return ObjectVectorSource(vectors)
