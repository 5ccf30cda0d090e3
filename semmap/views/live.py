"""Live outputs: views that follow a mapper while it learns (the web page of
``semmap serve``, Foxglove's WebSocket, MCAP and ROS 2 bag recorders).

An output gets ``update(mapper, stamp)`` after new samples were observed
(``stamp``: the input's time stamp in seconds, or None) and ``close()`` at the
end, also after Ctrl-C. Outputs throttle themselves (a page needs a few
updates a second, not one per sample) and read the mapper only through its
public, locked queries, so they never see a half-made state.

An output that also shows where the robot is (or what it saw) defines
``frame(frame)``: it gets each observed :class:`~semmap.io.sources.Frame`
(time stamp, position, image or None) before the ``update`` that follows it;
:func:`notify` calls both.
"""
from __future__ import annotations

import time
from typing import Iterable, Protocol, Sequence

import numpy as np

from ..io.sources import Frame

__all__ = ["LiveOutput", "feed", "notify", "close_all"]


class LiveOutput(Protocol):
    """What follows a mapper live (a web page, a viewer, a log): :func:`feed` calls
    ``update(mapper, stamp)`` after each chunk of samples (``stamp``: the time of the
    chunk's last sample, or None) and the owner calls ``close()`` at the end.

    Examples
    --------
    Any object with these two methods is one:

    >>> class Printer:
    ...     def update(self, mapper, stamp):
    ...         print(f"t={stamp}: {mapper.n_transitions_} transitions")
    ...     def close(self):
    ...         print("closed")
    >>> import semmap
    >>> mapper = semmap.SemanticMapper("A")
    >>> mapper.new_environment("lab")
    'lab'
    >>> feed(mapper, [[0.0, 0.0], [3.0, 0.0]], [[0.0], [1.0]], [Printer()], stamps=[0.0, 1.0])
    t=1.0: 1 transitions
    1
    >>> Printer().close()
    closed
    """

    def update(self, mapper, stamp: float | None) -> None: ...

    def close(self) -> None: ...


def notify(outputs: Sequence[LiveOutput], mapper, frame) -> None:
    """Tell every output that ``frame`` was observed: ``frame(frame)`` where an
    output has it, then ``update(mapper, frame.timestamp)``.

    Examples
    --------
    >>> import numpy as np, semmap
    >>> mapper = semmap.SemanticMapper("A", object_names=["stove", "desk"])
    >>> _ = mapper.new_environment("lab")
    >>> x = np.arange(0.0, 8.0, 0.1)
    >>> _ = mapper.observe_many(np.column_stack([x, 0 * x]), np.column_stack([x < 4, x >= 4]) * 0.8)
    >>> from semmap.io.sources import Frame
    >>> class Printer:
    ...     def frame(self, frame):
    ...         print("saw", frame.position.tolist())
    ...     def update(self, mapper, stamp):
    ...         print("t =", stamp)
    ...     def close(self):
    ...         pass
    >>> notify([Printer()], mapper, Frame(2.5, np.array([8.0, 0.0])))
    saw [8.0, 0.0]
    t = 2.5
    """
    for out in outputs:
        see = getattr(out, "frame", None)
        if see is not None:
            see(frame)
        out.update(mapper, frame.timestamp)


#: Seconds a paced replay may fall behind its schedule before the schedule moves.
_MAX_LAG = 0.2


def feed(mapper, positions, objects, outputs: Sequence[LiveOutput], *, stamps=None,
         rate: float | None = None, chunk: int = 32) -> int:
    """Observe ``positions``/``objects`` in chunks of ``chunk`` samples, updating
    every output after each chunk (:func:`notify`, with the chunk's last sample
    and its stamp, None without ``stamps``); with ``rate`` (samples per second) the
    samples are replayed at that pace, as a robot would stream them (after a
    stall the replay goes on at the pace instead of rushing to catch up). Returns
    the number of transitions (as ``observe_many``).

    Examples
    --------
    >>> import numpy as np
    >>> import semmap
    >>> class Printer:
    ...     def update(self, mapper, stamp):
    ...         print(f"t={stamp:g}: {mapper.maps_[mapper.environment_].n_nodes} nodes")
    ...     def close(self):
    ...         pass
    >>> mapper = semmap.SemanticMapper("A")
    >>> mapper.new_environment("lab")
    'lab'
    >>> positions = np.column_stack([np.arange(0.0, 4.0, 0.5), np.zeros(8)])
    >>> feed(mapper, positions, np.zeros((8, 2)), [Printer()], stamps=np.arange(8) * 0.5, chunk=4)
    t=1.5: 2 nodes
    t=3.5: 4 nodes
    3
    """
    P = np.asarray(positions)
    R = np.asarray(objects)
    total = 0
    t0 = time.monotonic()
    for start in range(0, len(P), chunk):
        stop = min(start + chunk, len(P))
        total += mapper.observe_many(P[start:stop], R[start:stop])
        stamp = None if stamps is None else float(stamps[stop - 1])
        notify(outputs, mapper, Frame(stamp, P[stop - 1]))
        if rate:
            ahead = t0 + stop / rate - time.monotonic()
            if ahead > 0:
                time.sleep(ahead)
            elif ahead < -_MAX_LAG:  # after a stall (kernels loading, a save) go on at the pace, not in a rush
                t0 -= ahead
    return total


def close_all(outputs: Iterable[LiveOutput]) -> None:
    """Close every output, even when one of them fails (the first error is raised).

    Examples
    --------
    >>> class Output:
    ...     def __init__(self, name):
    ...         self.name = name
    ...     def update(self, mapper, stamp):
    ...         pass
    ...     def close(self):
    ...         print("closing", self.name)
    >>> close_all([Output("web page"), Output("viewer")])
    closing web page
    closing viewer
    """
    error = None
    for out in outputs:
        try:
            out.close()
        except BaseException as exc:  # noqa: BLE001 - close the others first
            error = error or exc
    if error is not None:
        raise error
