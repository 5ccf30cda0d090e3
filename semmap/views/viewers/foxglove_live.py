"""Live in Foxglove: the semantic map streamed over the Foxglove SDK's WebSocket server.

:class:`FoxgloveServer` is a live output (:mod:`semmap.views.live`) for
``semmap map --foxglove`` and ``semmap demo --foxglove``: it serves, on
127.0.0.1 only, the topics of the MCAP files (``/semmap/map``,
``/semmap/pose``, ``/semmap/place``) stamped with the wall-clock time, at
most ``rate`` maps a second. Open Foxglove, "Open connection", Foxglove
WebSocket, ``ws://127.0.0.1:8765``.

The Foxglove SDK's server speaks the WebSocket subprotocol ``foxglove.sdk.v1``
only; a relay (:mod:`semmap.views.viewers._relay`) on the port the user asked
for admits the clients that offer the same protocol by its older name,
``foxglove.websocket.v1`` (Foxglove Studio before the SDK, Lichtblick), too.
"""
from __future__ import annotations

import time

from ...exceptions import InputError
from ._extras import require
from ._foxglove import FoxgloveChannels
from ._relay import SubprotocolRelay
from .scene import FRAME, place_of, scene_of

__all__ = ["FoxgloveServer", "DEFAULT_PORT"]

DEFAULT_PORT = 8765


class FoxgloveServer:
    """Serve the semmap topics live (a live output).

    Parameters
    ----------
    port : int
        TCP port on 127.0.0.1 (0: any free port; see :attr:`port`).
    environment : str, optional
        The environment to show (default: the one being observed).
    rate : float
        Most maps per second sent to the viewers.
    frame : str
        The coordinate frame of the map and the poses (default ``map``).

    Examples
    --------
    What ``semmap map ... --foxglove`` starts (a WebSocket server on 127.0.0.1;
    port 0 here: any free port):

    >>> server = FoxgloveServer(port=0)
    >>> server.port > 0, server.url == f"ws://127.0.0.1:{server.port}"
    (True, True)
    >>> # ... semmap.views.live.feed(mapper, positions, objects, [server]) ...
    >>> server.close()
    """

    def __init__(self, port: int = DEFAULT_PORT, *, environment: str | None = None, rate: float = 5.0,
                 frame: str = FRAME):
        fg = require("foxglove")
        if isinstance(port, bool) or not isinstance(port, int) or not 0 <= port <= 65535:
            raise InputError(f"port: expected an integer in 0..65535, got {port!r}")
        if not rate > 0:
            raise InputError(f"rate: expected a positive number of maps per second, got {rate!r}")
        self.environment = environment
        self.period = 1.0 / float(rate)
        self.channels = FoxgloveChannels(frame=frame)
        try:
            # the SDK's server on a port of its own; the port asked for is the relay's (both names of the protocol)
            self.relay = SubprotocolRelay("127.0.0.1", port, upstream=0)
        except OSError as exc:
            self.channels.close()
            raise InputError(f"cannot serve Foxglove on 127.0.0.1:{port} ({exc.strerror or exc}); "
                             "choose another port with --port") from None
        try:
            self.server = fg.start_server(name="semmap", host="127.0.0.1", port=0, context=self.channels.context)
        except Exception as exc:  # the SDK raises a RuntimeError naming the OS error
            self.relay.stop()
            self.channels.close()
            raise InputError(f"cannot serve Foxglove on 127.0.0.1 ({exc})") from None
        self.relay.upstream = self.server.port
        self.port = self.relay.port
        self.url = f"ws://127.0.0.1:{self.port}"
        self._mapper = None
        self._sent = None     # monotonic time of the last map sent
        self._place = None
        self.closed = False

    def frame(self, frame) -> None:
        """One observed sample: the robot pose, now."""
        self.channels.log_pose(frame.position, time.time_ns())

    def update(self, mapper, stamp: float | None) -> None:
        self._mapper = mapper
        now = time.time_ns()
        place = place_of(mapper, self.environment)
        if place != self._place:
            self.channels.log_place(place, now)
            self._place = place
        if self._sent is None or time.monotonic() - self._sent >= self.period:
            self.publish()

    def publish(self) -> None:
        """Send the whole current map (a viewer that connects late gets it at the next one)."""
        if self._mapper is None:
            return
        self.channels.log_scene(scene_of(self._mapper, self.environment), time.time_ns())
        self._sent = time.monotonic()

    def hold(self, echo=print, period: float = 1.0) -> None:
        """Keep serving the final map (sent again every ``period`` s, for viewers that
        connect now) until Ctrl-C."""
        echo(f"serving the map on {self.url} (Foxglove: Open connection > Foxglove WebSocket); "
             "Ctrl-C to stop")
        try:
            while True:
                self.publish()
                time.sleep(period)
        except KeyboardInterrupt:
            return

    def close(self) -> None:
        if not self.closed:
            self.closed = True
            try:
                self.channels.close()
            finally:
                try:
                    self.server.stop()
                finally:
                    self.relay.stop()
