"""The web application of ``semmap serve``: a Starlette app over one SemanticMapper.

Handlers are small and call the mapper's public API; the state lives in the
mapper, never in the server. Every label that is accepted is saved (atomically)
before the answer is sent; a failed save takes the label back, so the file and
the page never disagree. The live stream sends one snapshot (state + the map
being built), made under the mapper's lock, to every client.
"""
from __future__ import annotations

import asyncio
import contextlib
import hmac
import ipaddress
import json
import logging
import secrets
import socket
import threading
import unicodedata
from pathlib import Path

from starlette.applications import Starlette
from starlette.datastructures import MutableHeaders
from starlette.exceptions import HTTPException
from starlette.middleware import Middleware
from starlette.requests import Request
from starlette.responses import FileResponse, JSONResponse, StreamingResponse
from starlette.routing import Mount, Route
from starlette.staticfiles import StaticFiles

from ...exceptions import InputError, ModelLockedError
from .views import map_view, snapshot, state_view

__all__ = ["create_app", "LiveHub", "LiveServer", "MAX_LABEL_LENGTH", "MAX_BODY_BYTES", "is_loopback",
           "resolve_token"]

_log = logging.getLogger("semmap.app")  # the name docs/serve.md gives
STATIC = Path(__file__).with_name("static")
#: Longest label text (characters), and largest request body (bytes).
MAX_LABEL_LENGTH = 60
MAX_BODY_BYTES = 2048
#: Seconds between live snapshots (at most; none while nothing changes).
EVENT_INTERVAL = 0.25
#: Seconds between keep-alive comments on an idle event stream.
KEEPALIVE = 15.0

#: The state before the mapping starts (``semmap demo --serve`` opens the page first).
EMPTY_STATE = {"environments": [], "current_environment": None, "n_transitions": 0, "clusters": [], "labels": []}

_SECURITY_HEADERS = {
    "content-security-policy": "default-src 'self'; img-src 'self' data:; frame-ancestors 'none'; base-uri 'none'",
    "x-content-type-options": "nosniff",
    "referrer-policy": "no-referrer",
    "cache-control": "no-store",
}


def is_loopback(host: str) -> bool:
    """True for addresses only this machine can reach (127.0.0.0/8, ::1, localhost).

    Examples
    --------
    >>> is_loopback("127.0.0.1"), is_loopback("localhost"), is_loopback("::1"), is_loopback("0.0.0.0")
    (True, True, True, False)
    """
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host.strip("[]")).is_loopback
    except ValueError:
        return False


def resolve_token(host: str, token: str | None) -> str | None:
    """The token changes need: the one given, else a new random one when
    ``host`` is reachable from other machines, else None (loopback).

    Examples
    --------
    >>> resolve_token("127.0.0.1", None) is None, len(resolve_token("0.0.0.0", None)) >= 24
    (True, True)
    """
    if token is None:
        return None if is_loopback(host) else secrets.token_urlsafe(18)
    if not token or any(ch.isspace() or not ch.isprintable() for ch in token) or len(token) > 200:
        raise InputError("--token: expected a non-empty token of printable characters, without spaces")
    return token


class ApiError(Exception):
    def __init__(self, status: int, message: str):
        super().__init__(message)
        self.status = status


# ------------------------------------------------------------------------ live hub
class LiveHub:
    """The latest snapshot of a mapper, shared by every event-stream client.

    ``mark()`` (cheap, from any thread: the mapping loop calls it after each
    chunk) says that something changed; at most every ``interval`` seconds a
    new snapshot is built (in a worker thread, under the mapper's lock) and
    sent to every client. A slow client skips to the newest snapshot instead
    of queueing old ones.

    Examples
    --------
    >>> import numpy as np, semmap
    >>> mapper = semmap.SemanticMapper("A", object_names=["stove", "desk"])
    >>> _ = mapper.new_environment("lab")
    >>> x = np.arange(0.0, 8.0, 0.1)
    >>> _ = mapper.observe_many(np.column_stack([x, 0 * x]), np.column_stack([x < 4, x >= 4]) * 0.8)
    >>> hub = LiveHub(mapper, interval=0.1)
    >>> hub.mark()                  # the mapping loop says that something changed
    """

    def __init__(self, mapper, interval: float = EVENT_INTERVAL):
        self.mapper = mapper
        self.interval = interval
        self.version = 0
        self.payload = b""
        self._changed = threading.Event()
        self._changed.set()
        self._closing = False
        self._cond: asyncio.Condition | None = None
        self._loop: asyncio.AbstractEventLoop | None = None

    def mark(self) -> None:
        if not self._changed.is_set():  # the mapping loop calls this after every chunk: stay cheap
            self._changed.set()

    def _build(self) -> bytes:
        data = dict(EMPTY_STATE, map=None) if self.mapper is None else snapshot(self.mapper)
        data["version"] = self.version + 1
        return json.dumps(data, separators=(",", ":")).encode()

    async def _snapshot(self) -> bytes:
        """Build a snapshot: right here when the mapper's lock is free (a snapshot
        takes about a millisecond; a hop to a worker thread can take far longer on a
        loaded machine), else in a worker thread, so the event loop never waits."""
        from anyio import to_thread

        lock = None if self.mapper is None else self.mapper.lock()
        if lock is None or lock.acquire(blocking=False):
            try:
                return self._build()
            finally:
                if lock is not None:
                    lock.release()
        return await to_thread.run_sync(self._build)

    async def run(self) -> None:
        """Publish snapshots until ``close``; started by the app's lifespan. Ticks
        keep to a fixed schedule, so a late wake-up does not lower the rate."""
        self._cond = asyncio.Condition()
        self._loop = asyncio.get_running_loop()
        tick = self._loop.time()
        while not self._closing:
            if self._changed.is_set():
                self._changed.clear()
                try:
                    payload = await self._snapshot()
                except Exception:  # noqa: BLE001 - a failed snapshot must not end the stream
                    _log.exception("semmap serve: could not build a live snapshot")
                    self._changed.set()
                    await asyncio.sleep(max(self.interval, 1.0))
                    continue
                async with self._cond:
                    self.payload, self.version = payload, self.version + 1
                    self._cond.notify_all()
            now = self._loop.time()
            tick += self.interval
            if tick < now - self.interval:  # after a long stall, restart the schedule
                tick = now
            await asyncio.sleep(max(tick - now, 0.0))

    async def close(self) -> None:
        self._closing = True
        if self._cond is not None:
            async with self._cond:
                self._cond.notify_all()

    async def events(self):
        """Server-sent events: each new snapshot, and keep-alive comments."""
        seen = -1
        yield b"retry: 2000\n\n"
        while not self._closing:
            if self._cond is None or self.version == seen:
                try:
                    if self._cond is None:
                        await asyncio.sleep(self.interval)
                        continue
                    async with self._cond:
                        await asyncio.wait_for(
                            self._cond.wait_for(lambda: self.version != seen or self._closing), KEEPALIVE)
                except asyncio.TimeoutError:
                    yield b": keep-alive\n\n"
                    continue
            if self._closing:
                break
            seen, payload = self.version, self.payload
            yield b"id: %d\ndata: %s\n\n" % (seen, payload)


# ----------------------------------------------------------------------------- app
class _Guard:
    """ASGI middleware: refuse unexpected Host headers (DNS rebinding) and add the
    security headers (no inline script, no framing, no sniffing) to every answer."""

    def __init__(self, app, hosts: frozenset | None):
        self.app = app
        self.hosts = hosts

    async def __call__(self, scope, receive, send):
        if scope["type"] != "http":
            return await self.app(scope, receive, send)
        if self.hosts is not None:
            host = dict(scope["headers"]).get(b"host", b"").decode("latin-1").lower()
            name = host if host.endswith("]") else host.rsplit(":", 1)[0]
            if name not in self.hosts:
                response = JSONResponse({"error": f"unexpected Host header {host[:60]!r}"}, status_code=400)
                return await response(scope, receive, send)

        async def send_with_headers(message):
            if message["type"] == "http.response.start":
                headers = MutableHeaders(scope=message)
                for key, value in _SECURITY_HEADERS.items():
                    headers.setdefault(key, value)
            await send(message)

        await self.app(scope, receive, send_with_headers)


def _label_text(value) -> str:
    if not isinstance(value, str):
        raise ApiError(400, f"text: expected a string, got {type(value).__name__}")
    text = value.strip()
    if not text:
        raise ApiError(400, "text: empty")
    if len(text) > MAX_LABEL_LENGTH:
        raise ApiError(400, f"text: at most {MAX_LABEL_LENGTH} characters, got {len(text)}")
    if any(unicodedata.category(ch) in ("Cc", "Cf", "Zl", "Zp") for ch in text):
        raise ApiError(400, "text: control characters are not allowed")
    return text


def _integer(value, what: str) -> int:
    if isinstance(value, bool) or not isinstance(value, int):
        raise ApiError(400, f"{what}: expected an integer, got {json.dumps(value)[:40]}")
    return value


def create_app(mapper, model_path=None, *, token: str | None = None, hub: LiveHub | None = None,
               allowed_hosts=None) -> Starlette:
    """The Starlette app serving ``mapper``.

    Parameters
    ----------
    mapper : SemanticMapper or None
        None: the mapper comes with the first live update (``hub.mapper``).
    model_path : path or None
        Where every accepted label is saved (atomically) before the answer.
        None keeps labels in memory only (the caller saves).
    token : str or None
        When set, every request that changes the model must carry
        ``Authorization: Bearer <token>``.
    hub : LiveHub, optional
        The live snapshots (a new one when None).
    allowed_hosts : list of str, optional
        Host names the ``Host`` header may carry (None: any). A server on
        loopback allows only loopback names, so that no other web site can
        reach it through DNS rebinding.

    Examples
    --------
    >>> import numpy as np, semmap
    >>> mapper = semmap.SemanticMapper("A", object_names=["stove", "desk"])
    >>> _ = mapper.new_environment("lab")
    >>> x = np.arange(0.0, 8.0, 0.1)
    >>> _ = mapper.observe_many(np.column_stack([x, 0 * x]), np.column_stack([x < 4, x >= 4]) * 0.8)
    >>> from starlette.testclient import TestClient
    >>> client = TestClient(create_app(mapper), base_url="http://127.0.0.1")
    >>> state = client.get("/api/state").json()
    >>> state["environments"], state["current_environment"]
    (['lab'], 'lab')
    """
    hub = hub or LiveHub(mapper)
    write_lock = threading.Lock()

    def current():
        if hub.mapper is None:
            raise ApiError(503, "no model yet: the mapping has not started")
        return hub.mapper
    model_path = None if model_path is None else Path(model_path)

    def check_token(request: Request) -> None:
        if token is None:
            return
        given = request.headers.get("authorization", "")
        scheme, _, value = given.partition(" ")
        if scheme.lower() != "bearer" or not hmac.compare_digest(value.strip().encode(), token.encode()):
            raise ApiError(401, "this server needs its token to change the model: "
                                "send 'Authorization: Bearer <token>' (printed when the server started)")

    def save_or_undo(undo) -> None:
        if model_path is None:
            return
        try:
            current().save(model_path)
        except OSError as exc:
            undo()
            raise ApiError(503, f"could not save the model ({exc.strerror or exc}); the change was not kept")
        except ModelLockedError as exc:  # another process wrote or holds the file: its work stays
            undo()
            raise ApiError(409, f"{exc}; the change was not kept") from None

    def environment_of(value) -> str:
        if not isinstance(value, str) or value not in current().maps_:
            raise ApiError(404, f"unknown environment {value!r}")
        return value

    async def read_json(request: Request):
        if request.headers.get("content-type", "").split(";")[0].strip().lower() != "application/json":
            raise ApiError(415, "expected a JSON body (Content-Type: application/json)")
        size = request.headers.get("content-length")
        if size is not None and (not size.isdigit() or int(size) > MAX_BODY_BYTES):
            raise ApiError(413, f"request body: at most {MAX_BODY_BYTES} bytes")
        body = b""
        async for chunk in request.stream():
            body += chunk
            if len(body) > MAX_BODY_BYTES:
                raise ApiError(413, f"request body: at most {MAX_BODY_BYTES} bytes")
        try:
            return json.loads(body)
        except (ValueError, UnicodeDecodeError):
            raise ApiError(400, "request body: not valid JSON") from None

    # -- handlers -------------------------------------------------------------------
    async def index(request: Request):
        return FileResponse(STATIC / "index.html", media_type="text/html")

    def get_state(request: Request):
        return JSONResponse(EMPTY_STATE if hub.mapper is None else state_view(hub.mapper))

    def get_map(request: Request):
        return JSONResponse(map_view(current(), environment_of(request.path_params["environment"])))

    async def post_label(request: Request):
        check_token(request)
        body = await read_json(request)
        if not isinstance(body, dict):
            raise ApiError(400, "request body: expected a JSON object")
        keys = set(body)
        if keys == {"cluster", "text"}:
            args = (_integer(body["cluster"], "cluster"), _label_text(body["text"]))
            method = "label"
        elif keys == {"environment", "node", "text"}:
            args = (environment_of(body["environment"]), _integer(body["node"], "node"),
                    _label_text(body["text"]))
            method = "label_place"
        else:
            raise ApiError(400, 'request body: expected {"cluster", "text"} or {"environment", "node", "text"}, '
                                f"got keys {sorted(keys)}")

        def apply():
            with write_lock:
                m = current()
                label = getattr(m, method)(*args)
                save_or_undo(lambda: m.unlabel(label["index"]))
                return label

        from anyio import to_thread

        label = await to_thread.run_sync(apply)
        hub.mark()
        return JSONResponse(label, status_code=201)

    def delete_label(request: Request):
        check_token(request)
        text = request.path_params["index"]
        if not text.isdigit():
            raise ApiError(400, f"label index: expected a non-negative integer, got {text[:20]!r}")
        with write_lock:
            m = current()
            removed = m.unlabel(int(text))

            def undo():
                if removed["kind"] == "place":
                    m.label_place(removed["environment"], removed["node"], removed["text"])
                else:
                    m.label(removed["cluster"], removed["text"])

            save_or_undo(undo)
        hub.mark()
        return JSONResponse(removed)

    def get_path(request: Request):
        env = environment_of(request.path_params["environment"])
        start, target = request.query_params.get("from"), request.query_params.get("to")
        if start is None or target is None:
            raise ApiError(400, "path: expected ?from=NODE&to=NAME")
        if not start.isdigit():
            raise ApiError(400, f"from: expected a node number, got {start[:20]!r}")
        target = target.strip()
        m = current()
        if target not in m.names().values() and target.isdigit():
            target = int(target)  # a cluster id
        nodes, length = m.path(env, int(start), target)
        return JSONResponse({"nodes": [int(n) for n in nodes], "length": float(length)})

    async def events(request: Request):
        return StreamingResponse(hub.events(), media_type="text/event-stream",
                                 headers={"x-accel-buffering": "no"})

    # -- errors ---------------------------------------------------------------------
    def error(status: int, message: str) -> JSONResponse:
        return JSONResponse({"error": message}, status_code=status)

    async def on_api_error(request, exc: ApiError):
        return error(exc.status, str(exc))

    async def on_input_error(request, exc: InputError):
        return error(400, str(exc))

    async def on_http_error(request, exc: HTTPException):
        return error(exc.status_code, exc.detail if isinstance(exc.detail, str) else "bad request")

    async def on_crash(request, exc: Exception):
        return error(500, f"internal error ({type(exc).__name__}); the model was not changed")

    # -- the app ---------------------------------------------------------------------
    @contextlib.asynccontextmanager
    async def lifespan(app):
        task = asyncio.create_task(hub.run())
        try:
            yield
        finally:
            await hub.close()
            task.cancel()

    routes = [
        Route("/", index),
        Route("/api/state", get_state),
        Route("/api/map/{environment:path}", get_map),
        Route("/api/labels", post_label, methods=["POST"]),
        Route("/api/labels/{index}", delete_label, methods=["DELETE"]),
        Route("/api/path/{environment:path}", get_path),
        Route("/api/events", events),
        Mount("/static", StaticFiles(directory=STATIC), name="static"),
    ]
    hosts = None if allowed_hosts is None else frozenset(h.lower() for h in allowed_hosts)
    app = Starlette(routes=routes, lifespan=lifespan, middleware=[Middleware(_Guard, hosts=hosts)],
                    exception_handlers={
        ApiError: on_api_error, InputError: on_input_error, HTTPException: on_http_error, Exception: on_crash})
    app.state.hub = hub
    return app


# --------------------------------------------------------------------- live server
class LiveServer:
    """Serve a mapper's page from a background thread; a :class:`semmap.views.live.LiveOutput`.

    ``update`` only marks the snapshot as stale (the mapping loop pays almost
    nothing); the server thread builds and sends snapshots a few times a second.

    Parameters
    ----------
    mapper : SemanticMapper or None
        None: the mapper given to the first ``update``.
    model_path : path or None
        Where accepted labels are saved (see :func:`create_app`).
    host, port : where to listen (port 0: any free port; see ``url``).
    token : str or None
        Required for changes; generated when None and ``host`` is not loopback.

    Examples
    --------
    >>> import numpy as np, semmap
    >>> mapper = semmap.SemanticMapper("A", object_names=["stove", "desk"])
    >>> _ = mapper.new_environment("lab")
    >>> x = np.arange(0.0, 8.0, 0.1)
    >>> _ = mapper.observe_many(np.column_stack([x, 0 * x]), np.column_stack([x < 4, x >= 4]) * 0.8)
    >>> server = LiveServer(mapper, port=0)          # port 0: any free port
    >>> server.url == f"http://127.0.0.1:{server.port}/", server.port > 0
    (True, True)
    >>> server.close()
    """

    def __init__(self, mapper, model_path=None, host: str = "127.0.0.1", port: int = 8765,
                 token: str | None = None):
        import uvicorn

        self.token = token = resolve_token(host, token)
        self.host = host
        self.hub = LiveHub(mapper)
        allowed = ["127.0.0.1", "localhost", "[::1]", "::1"] if is_loopback(host) else None
        self.app = create_app(mapper, model_path, token=token, hub=self.hub, allowed_hosts=allowed)
        try:
            family = socket.AF_INET6 if ":" in host else socket.AF_INET
            sock = socket.socket(family, socket.SOCK_STREAM)
            sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
            sock.bind((host.strip("[]"), port))
        except (OSError, OverflowError) as exc:
            raise InputError(f"cannot listen on {host}:{port} ({getattr(exc, 'strerror', None) or exc}); "
                             "choose another --port or --host") from None
        self.port = sock.getsockname()[1]
        config = uvicorn.Config(self.app, log_level="warning", lifespan="on", timeout_graceful_shutdown=2,
                                access_log=False)
        self.server = uvicorn.Server(config)
        self.thread = threading.Thread(target=self.server.run, kwargs={"sockets": [sock]},
                                       name="semmap-serve", daemon=True)
        self.thread.start()
        while not self.server.started and self.thread.is_alive():
            self.thread.join(0.02)
        if not self.server.started:
            raise InputError(f"the web server did not start on {host}:{self.port}")

    @property
    def url(self) -> str:
        host = f"[{self.host.strip('[]')}]" if ":" in self.host else self.host
        base = f"http://{host}:{self.port}/"
        return base + (f"#token={self.token}" if self.token else "")

    def update(self, mapper, stamp) -> None:
        self.hub.mapper = mapper
        self.hub.mark()

    def close(self) -> None:
        loop = self.hub._loop
        if loop is not None and self.thread.is_alive():
            try:  # end the event streams first, so that the shutdown need not wait for them
                asyncio.run_coroutine_threadsafe(self.hub.close(), loop).result(2)
            except Exception:  # noqa: BLE001 - the loop may be gone already
                pass
        self.server.should_exit = True
        self.thread.join(10)
