"""What the MCAP and ROS 2 bag recorders share: time stamps, throttling, and a
file that is complete or absent (:mod:`semmap.views.viewers._partial`)."""
from __future__ import annotations

import math

from ...exceptions import InputError
from ._partial import PartialOutput
from .scene import FRAME, QUESTIONS_SHOWN, Scene, place_of, scene_of, stamp_ns

__all__ = ["Recorder", "MOVES_EVERY"]

#: While only node positions drift (no node, edge, category or name changed), the
#: map is written every MOVES_EVERY intervals instead of every interval.
MOVES_EVERY = 10


class Recorder:
    """A live output (:mod:`semmap.views.live`) that records to a new file or folder.

    Subclasses open the writer (``_open``) and write the messages (``_pose``,
    ``_image``, ``_place``, ``_map``, ``_finish``). The map of ``environment``
    (default: the one being observed) is looked at after at least ``interval``
    seconds of input time; it is written when a node, an edge, a category or a
    name changed, or when only positions changed and ``MOVES_EVERY`` intervals
    passed, and always at the end if it differs from the last one written.

    Every message is in the coordinate frame ``frame`` and stamped in integer
    nanoseconds: a frame's own :attr:`~semmap.io.sources.Frame.stamp_ns` where it
    has one, so that the recording's stamps come out exactly as they went in.
    """

    #: How the output is named in messages ("MCAP file", "ROS 2 bag").
    what = "recording"

    def __init__(self, path, *, environment: str | None = None, interval: float = 1.0, frame: str = FRAME):
        if isinstance(interval, bool) or not isinstance(interval, (int, float)) or not interval >= 0:
            raise InputError(f"interval: expected a non-negative number of seconds, got {interval!r}")
        if not isinstance(frame, str) or not frame:
            raise InputError(f"frame: expected a frame name, got {frame!r}")
        self.environment = environment
        self.frame_id = frame  # the coordinate frame (frame() is the live-output method)
        self.interval = float(interval)
        self._interval_ns = stamp_ns(self.interval)
        self.output = PartialOutput(path, self.what)
        self.path = self.output.path
        try:
            self._open(self.output.temporary)
        except BaseException:
            self.output.discard()
            raise
        self._mapper = None
        self._stamp: int | None = None         # last input time seen (ns)
        self._frame_time = None                # (the float stamp, its exact ns) of the last frame
        self._looked: int | None = None        # input time the map was last looked at
        self._written: int | None = None       # input time of the last map written
        self._written_scene: Scene | None = None
        self._last_place = None
        self.closed = False
        #: Messages written, per kind.
        self.counts = {"map": 0, "pose": 0, "place": 0}

    # -- to implement ------------------------------------------------------------
    def _open(self, path) -> None:
        raise NotImplementedError

    # stamps are integer nanoseconds
    def _pose(self, position, ns: int) -> None:
        raise NotImplementedError

    def _image(self, rgb, ns: int, camera_frame: str | None) -> bool:
        """Write an image; False when this recorder keeps no images."""
        return False

    def _place(self, place: dict, ns: int) -> None:
        raise NotImplementedError

    def _map(self, scene: Scene, ns: int) -> None:
        raise NotImplementedError

    def _finish(self) -> None:
        """Close the writer (the file is then complete)."""
        raise NotImplementedError

    # -- live output ---------------------------------------------------------------
    def _check_stamp(self, stamp, exact: bool = False) -> int:
        """A time in seconds, or in exact integer nanoseconds (``exact``) -> nanoseconds."""
        if exact:
            ns = int(stamp)
        else:
            seconds = float(stamp)
            ns = stamp_ns(seconds) if math.isfinite(seconds) else -1
        if ns < 0:
            raise InputError(f"time stamp {stamp!r}: a {self.what} needs finite times from 0 s "
                             "(the Unix epoch) on")
        return ns

    def frame(self, frame) -> None:
        """One observed sample: the robot pose (and image) at its time stamp."""
        given = getattr(frame, "stamp_ns", None)
        if given is not None:
            ns = self._check_stamp(given, exact=True)
        elif frame.timestamp is None:
            ns = self._stamp or 0
        else:
            ns = self._check_stamp(frame.timestamp)
        self._stamp = ns
        self._frame_time = (frame.timestamp, ns)
        self._pose(frame.position, ns)
        self.counts["pose"] += 1
        if getattr(frame, "image", None) is not None and \
                self._image(frame.image, ns, getattr(frame, "camera_frame", None)):
            self.counts["image"] = self.counts.get("image", 0) + 1

    def update(self, mapper, stamp: float | None, *, stamp_ns: int | None = None) -> None:
        """The map after new samples, at ``stamp`` (s) or exactly at ``stamp_ns``;
        the stamp of the frame just seen (:meth:`frame`) is taken exactly."""
        if stamp_ns is not None:
            self._stamp = self._check_stamp(stamp_ns, exact=True)
        elif stamp is not None:
            seen = self._frame_time
            self._stamp = seen[1] if seen is not None and seen[0] == stamp else self._check_stamp(stamp)
        elif self._stamp is None:
            self._stamp = 0
        self._mapper = mapper
        place = place_of(mapper, self.environment)
        if place != self._last_place:
            self._place(place, self._stamp)
            self.counts["place"] += 1
            self._last_place = place
        if self._looked is None or self._stamp - self._looked >= self._interval_ns:
            self._looked = self._stamp
            self._look(final=False)

    def record_final(self, mapper, stamp: float | None, *, stamp_ns: int | None = None) -> None:
        """Record the map of ``mapper`` as it is now, once, as the final map (with the
        places to name next), at ``stamp`` (s) or exactly at ``stamp_ns``: what an
        export writes."""
        if stamp_ns is not None:
            self._stamp = self._check_stamp(stamp_ns, exact=True)
        elif stamp is not None:
            self._stamp = self._check_stamp(stamp)
        elif self._stamp is None:
            self._stamp = 0
        self._mapper = mapper
        place = place_of(mapper, self.environment)
        self._place(place, self._stamp)
        self.counts["place"] += 1
        self._last_place = place
        self._look(final=True)

    def _look(self, final: bool) -> None:
        # the places to name next are marked in the final map (weighing them takes too long for every look)
        scene = scene_of(self._mapper, self.environment, QUESTIONS_SHOWN if final else 0)
        last = self._written_scene
        if last is not None and scene.key() == last.key():
            return
        moved_only = last is not None and scene.structure() == last.structure()
        if not final and moved_only and self._stamp - self._written < MOVES_EVERY * self._interval_ns:
            return
        self._map(scene, self._stamp)
        self.counts["map"] += 1
        self._written, self._written_scene = self._stamp, scene

    def close(self) -> None:
        """Write the final map, finish the file and move it into place (if anything
        fails, the partial output is removed and the error raised)."""
        if self.closed:
            return
        self.closed = True
        try:
            if self._mapper is not None:
                self._look(final=True)
            self._finish()
            self.output.commit()
        except BaseException:
            self.output.discard()
            raise

    def abort(self) -> None:
        """Stop and keep nothing."""
        if not self.closed:
            self.closed = True
            try:
                self._finish()
            finally:
                self.output.discard()
