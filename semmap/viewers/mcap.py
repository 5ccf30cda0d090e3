"""MCAP files for Foxglove: the semantic map over the input's own time.

:class:`McapRecorder` is a live output (:mod:`semmap.live`): given to
``semmap map --mcap FILE`` it records, at the input's time stamps, the robot
pose (``/semmap/pose``), the place it is at (``/semmap/place``), the growing
map (``/semmap/map``, at most once per ``interval`` seconds of input time and
always at the end) and, optionally, the camera images (``/semmap/image``).
:func:`export_mcap` writes the final map of a saved model (``semmap export``).
The file appears under its name only when it is complete (see
:mod:`semmap.viewers._partial`).

>>> import tempfile, pathlib
>>> from semmap import SemanticMapper
>>> sm = SemanticMapper("A")
>>> sm.new_environment("lab")
'lab'
>>> for x in range(5):
...     node = sm.observe([2.0 * x, 0.0], [0.9, 0.0, 0.0] if x < 3 else [0.0, 0.0, 0.8])
>>> path = pathlib.Path(tempfile.mkdtemp()) / "lab.mcap"
>>> export_mcap(sm, path, stamp=1.5) == path
True
"""
from __future__ import annotations

import math
from pathlib import Path

from ._extras import require
from ._foxglove import FoxgloveChannels
from ._partial import PartialOutput
from .scene import place_of, scene_of, stamp_ns
from ..exceptions import InputError

__all__ = ["McapRecorder", "export_mcap"]


def _check_stamp(stamp) -> float:
    stamp = float(stamp)
    if not math.isfinite(stamp) or stamp < 0:
        raise InputError(f"time stamp {stamp!r}: an MCAP file needs finite times from 0 s (the Unix epoch) on")
    return stamp


class McapRecorder:
    """Record the semmap topics to the MCAP file ``path`` (a live output).

    Parameters
    ----------
    path : path
        The file to write; it must not exist.
    environment : str, optional
        The environment to show (default: the one being observed at each update).
    images : bool
        Also record the frames' images as JPEG ``foxglove.CompressedImage``.
    interval : float
        Least input time (s) between two maps on ``/semmap/map``.
    """

    def __init__(self, path, *, environment: str | None = None, images: bool = False, interval: float = 1.0):
        fg = require("foxglove")
        if not interval >= 0:
            raise InputError(f"interval: expected a non-negative number of seconds, got {interval!r}")
        self.environment = environment
        self.interval = float(interval)
        self.output = PartialOutput(path, "MCAP file")
        self.path = self.output.path
        try:
            self.channels = FoxgloveChannels(images=images)
            self._writer = fg.open_mcap(self.output.temporary, context=self.channels.context)
        except BaseException:
            self.output.discard()
            raise
        self._mapper = None
        self._stamp = None        # last input time seen
        self._map_stamp = None    # input time of the last map written
        self._map_key = None
        self._place = None
        self.closed = False
        #: Messages written per topic kind.
        self.counts = {"map": 0, "pose": 0, "place": 0, "image": 0}

    # ------------------------------------------------------------ live output
    def frame(self, frame) -> None:
        """One observed sample: the robot pose (and its image) at its time stamp."""
        stamp = (self._stamp or 0.0) if frame.timestamp is None else _check_stamp(frame.timestamp)
        self._stamp = stamp
        self.channels.log_pose(frame.position, stamp)
        self.counts["pose"] += 1
        if self.channels.image is not None and getattr(frame, "image", None) is not None:
            self.channels.log_image(frame.image, stamp)
            self.counts["image"] += 1

    def update(self, mapper, stamp: float | None) -> None:
        if stamp is not None:
            self._stamp = _check_stamp(stamp)
        elif self._stamp is None:
            self._stamp = 0.0
        self._mapper = mapper
        place = place_of(mapper, self.environment)
        if place != self._place:
            self.channels.place.log(place, log_time=stamp_ns(self._stamp))
            self.counts["place"] += 1
            self._place = place
        if self._map_stamp is None or self._stamp - self._map_stamp >= self.interval:
            self._write_map()

    def _write_map(self) -> None:
        scene = scene_of(self._mapper, self.environment)
        if scene.key() != self._map_key:
            self.channels.log_scene(scene, self._stamp)
            self.counts["map"] += 1
            self._map_key = scene.key()
        self._map_stamp = self._stamp

    def close(self) -> None:
        """Write the final map, finish the file and move it into place (if anything
        fails, the partial file is removed and the error raised)."""
        if self.closed:
            return
        self.closed = True
        try:
            if self._mapper is not None:
                self._write_map()
            self.channels.close()
            self._writer.close()
            self.output.commit()
        except BaseException:
            self.output.discard()
            raise

    def abort(self) -> None:
        """Stop without keeping anything."""
        if not self.closed:
            self.closed = True
            try:
                self._writer.close()
            finally:
                self.output.discard()


def export_mcap(mapper, path, environment: str | None = None, stamp: float = 0.0) -> Path:
    """Write the map of ``environment`` (default: the current one) as one
    ``/semmap/map`` update and the robot's place, at time ``stamp`` (s)."""
    scene_of(mapper, environment)  # an unknown environment fails before the file is made
    recorder = McapRecorder(path, environment=environment)
    try:
        recorder.update(mapper, stamp)
    except BaseException:
        recorder.abort()
        raise
    recorder.close()
    return recorder.path
