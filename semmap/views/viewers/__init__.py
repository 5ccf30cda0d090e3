"""The semantic map in the viewers roboticists use: Foxglove and RViz.

* :mod:`semmap.views.viewers.scene` -- the one scene description every viewer draws;
* :mod:`semmap.views.viewers.mcap` -- MCAP files for Foxglove (``semmap map --mcap``,
  ``semmap export --mcap``);
* :mod:`semmap.views.viewers.foxglove_live` -- live in Foxglove over its WebSocket
  (``--foxglove``);
* :mod:`semmap.views.viewers.ros2` -- ROS 2 bags of MarkerArrays for RViz
  (``--ros2-bag``).

Nothing here imports foxglove-sdk or rosbags until an output is made
(``pip install 'semmap[foxglove]'``, ``'semmap[ros]'``). The frame convention
and how to open the files are in docs/viewers.md.
"""
from __future__ import annotations

import sys

from .scene import Scene, place_of, scene_of

__all__ = ["Scene", "scene_of", "place_of", "open_outputs", "finish_outputs"]


def open_outputs(*, mcap=None, mcap_images: bool = False, ros2_bag=None, foxglove_port: int | None = None,
                 environment: str | None = None, interval: float = 1.0, frame: str = "map",
                 ros2_distro: str = "jazzy") -> list:
    """The live outputs asked for (recorders first, the server last), in the
    coordinate frame ``frame``; if one cannot be made, those made already are
    removed and the error raised.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> folder = pathlib.Path(tempfile.mkdtemp())
    >>> outputs = open_outputs(mcap=folder / "tour.mcap")
    >>> [type(o).__name__ for o in outputs]
    ['McapRecorder']
    >>> finish_outputs(outputs, echo=lambda line: None)
    """
    made: list = []
    try:
        if mcap is not None:
            from .mcap import McapRecorder

            made.append(McapRecorder(mcap, environment=environment, images=mcap_images, interval=interval,
                                     frame=frame))
        if ros2_bag is not None:
            from .ros2 import Ros2BagRecorder

            made.append(Ros2BagRecorder(ros2_bag, environment=environment, interval=interval, frame=frame,
                                        distro=ros2_distro))
        if foxglove_port is not None:
            from .foxglove_live import FoxgloveServer

            made.append(FoxgloveServer(foxglove_port, environment=environment, frame=frame))
    except BaseException:
        for out in made:
            getattr(out, "abort", out.close)()
        raise
    return made


def finish_outputs(outputs, error: BaseException | None = None, echo=print) -> None:
    """End every output and say what became of its file.

    Without ``error`` (the input was read to its end) or after Ctrl-C
    (``KeyboardInterrupt``), recorders write their last map and close: the file
    is complete, holding what was mapped so far. After any other error their
    partial files are removed. A server that is still up keeps serving until
    Ctrl-C when the input ended normally.

    Examples
    --------
    >>> finish_outputs([], echo=print)     # nothing was asked for: nothing to say
    """
    interrupted = isinstance(error, KeyboardInterrupt)
    first = None
    for out in outputs:
        path = getattr(out, "path", None)
        try:
            if error is not None and not interrupted and hasattr(out, "abort"):
                out.abort()
                if any(getattr(out, "counts", {"?": 1}).values()):  # nothing written: nothing to tell of
                    print(f"semmap: removed the partial {path}", file=sys.stderr)
                continue
            if error is None and hasattr(out, "hold"):
                out.hold(echo=echo)
            out.close()
            if path is not None:
                counts = ", ".join(f"{v} {k}" for k, v in out.counts.items() if v)
                note = " (interrupted: it holds what was mapped until then)" if interrupted else ""
                echo(f"wrote {path}: {counts}{note}")
        except BaseException as exc:  # noqa: BLE001 - end the others first
            first = first or exc
            if path is not None:
                print(f"semmap: could not finish {path} ({exc}); the partial file was removed", file=sys.stderr)
    if first is not None and error is None:
        raise first
