"""MCAP files for Foxglove: the semantic map over the input's own time.

:class:`McapRecorder` is a live output (:mod:`semmap.views.live`): given to
``semmap map --mcap FILE`` it records, at the input's time stamps, the robot
pose (``/semmap/pose``), the place it is at (``/semmap/place``), the growing
map (``/semmap/map``, at most once per ``interval`` seconds of input time and
always at the end) and, optionally, the camera images (``/semmap/image``).
:func:`export_mcap` writes the final map of a saved model (``semmap export``).
The file appears under its name only when it is complete (see
:mod:`semmap.views.viewers._partial`).

Examples
--------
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

from pathlib import Path

from ._extras import require
from ._foxglove import FoxgloveChannels
from ._recorder import Recorder
from .scene import FRAME, scene_of

__all__ = ["McapRecorder", "export_mcap"]


class McapRecorder(Recorder):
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
        Least input time (s) between two maps on ``/semmap/map`` (see
        :class:`~semmap.views.viewers._recorder.Recorder` for when a map is written).
    frame : str
        The coordinate frame of the map and the poses: the frame of the positions
        the mapper is given (default ``map``).

    Examples
    --------
    >>> import numpy as np, semmap
    >>> mapper = semmap.SemanticMapper("A", object_names=["stove", "desk"])
    >>> _ = mapper.new_environment("lab")
    >>> x = np.arange(0.0, 8.0, 0.1)
    >>> _ = mapper.observe_many(np.column_stack([x, 0 * x]), np.column_stack([x < 4, x >= 4]) * 0.8)
    >>> import tempfile, pathlib
    >>> from semmap.views.live import close_all
    >>> path = pathlib.Path(tempfile.mkdtemp()) / "tour.mcap"
    >>> recorder = McapRecorder(path)
    >>> recorder.update(mapper, 1.0)
    >>> close_all([recorder])
    >>> path.stat().st_size > 0
    True
    """

    what = "MCAP file"

    def __init__(self, path, *, environment: str | None = None, images: bool = False, interval: float = 1.0,
                 frame: str = FRAME):
        self.images = images
        super().__init__(path, environment=environment, interval=interval, frame=frame)

    def _open(self, path) -> None:
        fg = require("foxglove")
        self.channels = FoxgloveChannels(images=self.images, frame=self.frame_id)
        self._writer = fg.open_mcap(path, context=self.channels.context)

    def _pose(self, position, ns: int) -> None:
        self.channels.log_pose(position, ns)

    def _image(self, rgb, ns: int, camera_frame: str | None) -> bool:
        if self.channels.image is None:
            return False
        self.channels.log_image(rgb, ns, camera_frame)
        return True

    def _place(self, place: dict, ns: int) -> None:
        self.channels.log_place(place, ns)

    def _map(self, scene, ns: int) -> None:
        self.channels.log_scene(scene, ns)

    def _finish(self) -> None:
        try:
            self.channels.close()
        finally:
            self._writer.close()


def export_mcap(mapper, path, environment: str | None = None, stamp: float = 0.0, *, frame: str = FRAME,
                stamp_ns: int | None = None) -> Path:
    """Write the map of ``environment`` (default: the current one) as one
    ``/semmap/map`` update and the robot's place, at time ``stamp`` (s) or exactly
    at ``stamp_ns`` (integer nanoseconds), in the coordinate frame ``frame``.

    Examples
    --------
    >>> import numpy as np, semmap
    >>> mapper = semmap.SemanticMapper("A", object_names=["stove", "desk"])
    >>> _ = mapper.new_environment("lab")
    >>> x = np.arange(0.0, 8.0, 0.1)
    >>> _ = mapper.observe_many(np.column_stack([x, 0 * x]), np.column_stack([x < 4, x >= 4]) * 0.8)
    >>> import tempfile, pathlib
    >>> path = export_mcap(mapper, pathlib.Path(tempfile.mkdtemp()) / "lab.mcap")
    >>> path.suffix, path.stat().st_size > 0
    ('.mcap', True)
    """
    scene_of(mapper, environment)  # an unknown environment fails before the file is made
    recorder = McapRecorder(path, environment=environment, frame=frame)
    try:
        recorder.record_final(mapper, stamp, stamp_ns=stamp_ns)
    except BaseException:
        recorder.abort()
        raise
    recorder.close()
    return recorder.path
