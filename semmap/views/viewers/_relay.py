"""A loopback relay in front of the Foxglove SDK's WebSocket server that also admits
clients speaking the protocol by its older name.

The Foxglove SDK's server accepts the WebSocket subprotocol ``foxglove.sdk.v1``
only and answers HTTP 400 to a client offering ``foxglove.websocket.v1`` (Foxglove
Studio before the SDK, Lichtblick, the ``@foxglove/ws-protocol`` clients). The two
are the same protocol under two names (the SDK's maintainers say so, and the
clients that learned the new name did nothing else), so the relay only renames
it in the opening handshake: a client offering ``foxglove.websocket.v1`` (and not
``foxglove.sdk.v1``) is passed on offering ``foxglove.sdk.v1``, and the server's
answer is passed back naming ``foxglove.websocket.v1``. Every byte after the
handshake is relayed unchanged, both ways.
"""
from __future__ import annotations

import asyncio
import re
import socket
import threading

__all__ = ["SubprotocolRelay", "SDK_PROTOCOL", "OLD_PROTOCOL"]

SDK_PROTOCOL = "foxglove.sdk.v1"
OLD_PROTOCOL = "foxglove.websocket.v1"
_HEADER = re.compile(rb"^(sec-websocket-protocol:[ \t]*)([^\r\n]*)", re.IGNORECASE | re.MULTILINE)
_HEAD_LIMIT = 64 * 1024


async def _head(reader: asyncio.StreamReader) -> bytes:
    """An HTTP head, up to and with its blank line."""
    return await reader.readuntil(b"\r\n\r\n")


def _offered(head: bytes) -> list[str]:
    return [p.strip().decode("latin-1") for m in _HEADER.finditer(head) for p in m.group(2).split(b",")]


async def _pump(reader: asyncio.StreamReader, writer: asyncio.StreamWriter) -> None:
    try:
        while data := await reader.read(65536):
            writer.write(data)
            await writer.drain()
    except (ConnectionError, asyncio.CancelledError):
        pass
    finally:
        try:
            writer.close()
        except Exception:  # noqa: BLE001 - the other side is gone already
            pass


class SubprotocolRelay:
    """Listen on ``host:port`` (0: any free port) and relay every connection to the
    WebSocket server on ``127.0.0.1:upstream``, renaming the old subprotocol.

    The port is bound when the relay is made (a taken port raises ``OSError``
    then); the relay runs in a thread of its own until :meth:`stop`.
    """

    def __init__(self, host: str, port: int, upstream: int):
        self.upstream = upstream
        self._socket = socket.create_server((host, port), reuse_port=False)
        self.port = self._socket.getsockname()[1]
        self._loop = asyncio.new_event_loop()
        self._ready = threading.Event()
        self._thread = threading.Thread(target=self._run, name="semmap-foxglove-relay", daemon=True)
        self._thread.start()
        self._ready.wait(10)

    def _run(self) -> None:
        asyncio.set_event_loop(self._loop)

        async def serve():
            self._server = await asyncio.start_server(self._client, sock=self._socket, limit=_HEAD_LIMIT)
            self._ready.set()

        self._loop.run_until_complete(serve())
        self._loop.run_forever()
        self._loop.run_until_complete(self._loop.shutdown_asyncgens())
        self._loop.close()

    async def _client(self, reader: asyncio.StreamReader, writer: asyncio.StreamWriter) -> None:
        try:
            head = await _head(reader)
            offered = _offered(head)
            renamed = OLD_PROTOCOL in offered and SDK_PROTOCOL not in offered
            if renamed:
                head = _HEADER.sub(lambda m: m.group(1) + SDK_PROTOCOL.encode(), head, count=1)
            up_reader, up_writer = await asyncio.open_connection("127.0.0.1", self.upstream, limit=_HEAD_LIMIT)
            up_writer.write(head)
            await up_writer.drain()
            answer = await _head(up_reader)
            if renamed:
                answer = _HEADER.sub(lambda m: m.group(1) + OLD_PROTOCOL.encode(), answer, count=1)
            writer.write(answer)
            await writer.drain()
        except (asyncio.IncompleteReadError, asyncio.LimitOverrunError, ConnectionError, OSError,
                asyncio.CancelledError):
            writer.close()
            return
        try:
            await asyncio.gather(_pump(reader, up_writer), _pump(up_reader, writer))
        except asyncio.CancelledError:  # the relay stops: the pumps have closed both sides
            pass

    def stop(self) -> None:
        """Close the listening socket and every relayed connection."""
        if self._loop.is_closed():
            return

        async def close():
            self._server.close()
            tasks = [t for t in asyncio.all_tasks() if t is not asyncio.current_task()]
            for task in tasks:
                task.cancel()
            await asyncio.gather(*tasks, return_exceptions=True)

        if self._thread.is_alive():
            asyncio.run_coroutine_threadsafe(close(), self._loop).result(10)
            self._loop.call_soon_threadsafe(self._loop.stop)
            self._thread.join(10)
        self._socket.close()
