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
import re
import secrets
import socket
import threading
from pathlib import Path

import anyio
from starlette.applications import Starlette
from starlette.datastructures import MutableHeaders
from starlette.exceptions import HTTPException
from starlette.middleware import Middleware
from starlette.requests import Request
from starlette.responses import FileResponse, JSONResponse, StreamingResponse
from starlette.routing import Mount, Route
from starlette.staticfiles import StaticFiles

from ...core.naming import MAX_LABEL_LENGTH, label_text
from ...exceptions import InputError, ModelLockedError
from .views import map_view, snapshot, state_view

__all__ = ["create_app", "LiveHub", "LiveServer", "MAX_LABEL_LENGTH", "MAX_BODY_BYTES", "is_loopback",
           "resolve_token", "AllowedHosts"]

_log = logging.getLogger("semmap.app")  # the name docs/serve.md gives
STATIC = Path(__file__).with_name("static")
#: Largest request body (bytes); label text follows semmap.core.naming.label_text (at most
#: MAX_LABEL_LENGTH characters).
MAX_BODY_BYTES = 2048
#: The server's limits (docs/serve.md): seconds a connection may take to send a request's
#: headers (and a body), connections open at once (a live page holds one), seconds an idle
#: kept-alive connection stays open, and the size of a request's headers.
HEADER_TIMEOUT = 10.0
MAX_CONNECTIONS = 100
KEEP_ALIVE_TIMEOUT = 5.0
MAX_HEADER_BYTES = 16 * 1024
#: A number in a path or a query: ASCII digits only (str.isdigit() also says yes to "²" and
#: "١", which int() refuses or reads as another number), and few enough for any index.
_NUMBER = re.compile(r"[0-9]{1,18}")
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
    ``host`` is reachable from other machines, else None (loopback). A token is
    printable ASCII without spaces (what an HTTP header carries unchanged: any other
    character could never match), at most 200 characters.

    Examples
    --------
    >>> resolve_token("127.0.0.1", None) is None, len(resolve_token("0.0.0.0", None)) >= 24
    (True, True)
    """
    if token is None:
        return None if is_loopback(host) else secrets.token_urlsafe(18)
    if (not isinstance(token, str) or not token or len(token) > 200 or not token.isascii()
            or any(ch.isspace() or not ch.isprintable() for ch in token)):
        raise InputError("--token: expected a non-empty token of printable ASCII characters, without spaces, "
                         "at most 200")
    return token


#: A host name: labels of letters, digits and hyphens, joined by dots.
_HOST_NAME = re.compile(r"(?=.{1,253}$)[a-z0-9]([a-z0-9-]{0,61}[a-z0-9])?(\.[a-z0-9]([a-z0-9-]{0,61}[a-z0-9])?)*\.?")


class AllowedHosts:
    """The names a request's ``Host`` header may carry, so that no web page can reach
    the server through DNS rebinding (a page of evil.example whose name is made to
    point at this machine sends ``Host: evil.example``): ``localhost``, the address
    the server listens on, the names given (``--allowed-host``), and IP addresses:
    on loopback only loopback ones, elsewhere any (an address is not a name anyone
    can make point here).

    Examples
    --------
    >>> anywhere = AllowedHosts("0.0.0.0", ["robot.local"])
    >>> "robot.local" in anywhere, "192.168.1.5" in anywhere, "evil.example" in anywhere
    (True, True, False)
    >>> here = AllowedHosts("127.0.0.1")
    >>> "localhost" in here, "127.0.0.2" in here, "192.168.1.5" in here
    (True, True, False)
    """

    def __init__(self, bound: str, extra=()):
        names = {"localhost", bound.strip("[]").lower()}
        for name in extra:
            name = str(name).strip().strip("[]").lower()
            if not (_HOST_NAME.fullmatch(name) or _ip(name) is not None):
                raise InputError(f"--allowed-host {name[:60]!r}: expected a host name (robot.local) or an address")
            names.add(name)
        self.names = frozenset(names)
        self.loopback_only = is_loopback(bound)

    def __contains__(self, name) -> bool:
        name = str(name).strip("[]").lower()
        if name in self.names:
            return True
        ip = _ip(name)
        return ip is not None and (ip.is_loopback or not self.loopback_only)

    def __repr__(self) -> str:
        return f"AllowedHosts({sorted(self.names)}, {'loopback' if self.loopback_only else 'any'} addresses)"


def _ip(text: str):
    try:
        return ipaddress.ip_address(text)
    except ValueError:
        return None


class _Json(JSONResponse):
    """JSON with every non-ASCII character escaped: a string the rules let through from an
    older model file (an environment name holding a lone surrogate) still makes valid
    JSON, where UTF-8 has no bytes for it and the answer would fail."""

    def render(self, content) -> bytes:
        return json.dumps(content, ensure_ascii=True, allow_nan=False, separators=(",", ":")).encode("ascii")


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
            if not name or name not in self.hosts:
                response = _Json({"error": f"unexpected Host header {host[:60]!r}"}, status_code=400)
                return await response(scope, receive, send)

        async def send_with_headers(message):
            if message["type"] == "http.response.start":
                headers = MutableHeaders(scope=message)
                for key, value in _SECURITY_HEADERS.items():
                    headers.setdefault(key, value)
            await send(message)

        await self.app(scope, receive, send_with_headers)


def _integer(value, what: str) -> int:
    if isinstance(value, bool) or not isinstance(value, int):
        raise ApiError(400, f"{what}: expected an integer, got {json.dumps(value)[:40]}")
    return value


def _number(text: str, what: str) -> int:
    """A non-negative number given in a path or a query (ASCII digits)."""
    if not _NUMBER.fullmatch(text):
        raise ApiError(400, f"{what}: expected a non-negative integer (digits 0-9), got {text[:20]!r}")
    return int(text)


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
    allowed_hosts : AllowedHosts or list of str, optional
        Host names the ``Host`` header may carry (None: any), so that no other
        web site can reach the server through DNS rebinding;
        :class:`LiveServer` always gives an :class:`AllowedHosts`.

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
        # header values arrive as latin-1; the token is ASCII, compared as the bytes that were sent
        if scheme.lower() != "bearer" or not hmac.compare_digest(value.strip().encode("latin-1"), token.encode()):
            raise ApiError(401, "this server needs its token to change the model: "
                                "send 'Authorization: Bearer <token>' (printed when the server started)")

    def save(m) -> None:
        """Save, inside ``m.keeping_labels()``: a failure raises, and the labels go back exactly."""
        if model_path is None:
            return
        try:
            m.save(model_path)
        except OSError as exc:
            raise ApiError(503, f"could not save the model ({exc.strerror or exc}); the change was not kept") from None
        except ModelLockedError as exc:  # another process wrote or holds the file: its work stays
            raise ApiError(409, f"{exc}; the change was not kept") from None

    def environment_of(value) -> str:
        if not isinstance(value, str) or value not in current().maps_:
            raise ApiError(404, f"unknown environment {value!r}")
        return value

    async def read_json(request: Request):
        if request.headers.get("content-type", "").split(";")[0].strip().lower() != "application/json":
            raise ApiError(415, "expected a JSON body (Content-Type: application/json)")
        size = request.headers.get("content-length")
        if size is not None and (not _NUMBER.fullmatch(size) or int(size) > MAX_BODY_BYTES):
            raise ApiError(413, f"request body: at most {MAX_BODY_BYTES} bytes")
        body = b""
        try:
            with anyio.fail_after(HEADER_TIMEOUT):  # a body sent a byte at a time must not hold the connection
                async for chunk in request.stream():
                    body += chunk
                    if len(body) > MAX_BODY_BYTES:
                        raise ApiError(413, f"request body: at most {MAX_BODY_BYTES} bytes")
        except TimeoutError:
            raise ApiError(408, f"request body: not complete after {HEADER_TIMEOUT:g} s") from None
        try:
            return json.loads(body)
        except (ValueError, RecursionError):  # UnicodeDecodeError is a ValueError
            raise ApiError(400, "request body: not valid JSON (or nested too deeply)") from None

    # -- handlers -------------------------------------------------------------------
    async def index(request: Request):
        return FileResponse(STATIC / "index.html", media_type="text/html")

    def get_state(request: Request):
        return _Json(EMPTY_STATE if hub.mapper is None else state_view(hub.mapper))

    def get_map(request: Request):
        return _Json(map_view(current(), environment_of(request.path_params["environment"])))

    async def post_label(request: Request):
        check_token(request)
        body = await read_json(request)
        if not isinstance(body, dict):
            raise ApiError(400, "request body: expected a JSON object")
        keys = set(body)
        if keys == {"cluster", "text"}:
            args = (_integer(body["cluster"], "cluster"), label_text(body["text"]))
            method = "label"
        elif keys in ({"environment", "node", "text"}, {"environment", "node", "text", "kind"}):
            kind = body.get("kind", "place")
            if kind not in ("place", "room"):
                raise ApiError(400, f'kind: expected "place" or "room", got {json.dumps(kind)[:40]}')
            args = (environment_of(body["environment"]), _integer(body["node"], "node"),
                    label_text(body["text"]))
            method = "label_place" if kind == "place" else "label_room"
        else:
            raise ApiError(400, 'request body: expected {"cluster", "text"} or {"environment", "node", "text"} '
                                f'(and "kind": "room" to name the room around the place), got keys {sorted(keys)}')

        def apply():
            m = current()
            with write_lock, m.keeping_labels():  # a failed save takes the label back, number and all
                label = getattr(m, method)(*args)
                save(m)
                return label

        label = await anyio.to_thread.run_sync(apply)
        hub.mark()
        return _Json(label, status_code=201)

    def delete_label(request: Request):
        check_token(request)
        index = _number(request.path_params["index"], "label index")
        m = current()
        with write_lock, m.keeping_labels():  # a failed save puts the label back as it was
            removed = m.unlabel(index)
            save(m)
        hub.mark()
        return _Json(removed)

    def get_path(request: Request):
        env = environment_of(request.path_params["environment"])
        start, target = request.query_params.get("from"), request.query_params.get("to")
        if start is None or target is None:
            raise ApiError(400, "path: expected ?from=NODE&to=NAME")
        if not _NUMBER.fullmatch(start):
            raise ApiError(400, f"from: expected a node number (digits 0-9), got {start[:20]!r}")
        target = target.strip()
        m = current()
        if target not in m.place_names(env) and target not in m.names().values() and _NUMBER.fullmatch(target):
            target = int(target)  # a cluster id
        nodes, length = m.path(env, int(start), target)
        return _Json({"nodes": [int(n) for n in nodes], "length": float(length)})

    def get_suggestions(request: Request):
        env = request.query_params.get("environment")
        count = request.query_params.get("n", "5")
        if not _NUMBER.fullmatch(count) or not 1 <= int(count) <= 50:
            raise ApiError(400, f"n: expected a number of places from 1 to 50, got {count[:20]!r}")
        if hub.mapper is None:  # the mapping has not started: nothing to ask about yet
            return _Json({"questions": []})
        m = current()
        return _Json({"questions": m.suggest(None if env is None else environment_of(env), int(count))})

    async def events(request: Request):
        return StreamingResponse(hub.events(), media_type="text/event-stream",
                                 headers={"x-accel-buffering": "no"})

    # -- errors ---------------------------------------------------------------------
    def error(status: int, message: str) -> _Json:
        return _Json({"error": message}, status_code=status)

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
        Route("/api/suggestions", get_suggestions),
        Route("/api/events", events),
        Mount("/static", StaticFiles(directory=STATIC), name="static"),
    ]
    hosts = (allowed_hosts if allowed_hosts is None or isinstance(allowed_hosts, AllowedHosts)
             else frozenset(h.lower() for h in allowed_hosts))
    app = Starlette(routes=routes, lifespan=lifespan, middleware=[Middleware(_Guard, hosts=hosts)],
                    exception_handlers={
        ApiError: on_api_error, InputError: on_input_error, HTTPException: on_http_error, Exception: on_crash})
    app.state.hub = hub
    return app


# ------------------------------------------------------------------ server limits
def _limited_protocol(header_timeout: float, max_connections: int):
    """uvicorn's HTTP protocol with the two limits it lacks: a connection beyond
    ``max_connections`` is closed as it opens, and one that has not sent a request's
    headers ``header_timeout`` seconds after it opened (or after its last answer) is
    closed, so that idle and half-open sockets cannot pile up. A request being
    answered (a live page's event stream) is never cut off."""
    from uvicorn.protocols.http.h11_impl import H11Protocol

    class LimitedProtocol(H11Protocol):
        def connection_made(self, transport):
            super().connection_made(transport)
            self._semmap_timer = None
            if len(self.connections) > max_connections:
                transport.close()
                return
            self._semmap_arm()

        def _semmap_arm(self):
            self._semmap_timer = self.loop.call_later(header_timeout, self._semmap_expire, self.cycle)

        def _semmap_expire(self, cycle):
            self._semmap_timer = None
            # no request since the timer was set (the cycle is the same), and none being answered
            if self.cycle is cycle and (cycle is None or cycle.response_complete) \
                    and not self.transport.is_closing():
                self.transport.close()

        def _semmap_cancel(self):
            if getattr(self, "_semmap_timer", None) is not None:
                self._semmap_timer.cancel()
                self._semmap_timer = None

        def on_response_complete(self):
            super().on_response_complete()
            self._semmap_cancel()
            if not self.transport.is_closing():
                self._semmap_arm()

        def connection_lost(self, exc):
            self._semmap_cancel()
            super().connection_lost(exc)

        def send_400_response(self, msg: str) -> None:
            """A request HTTP itself refuses (a malformed header, say) gets the API's answer
            too, one line of JSON, not uvicorn's plain text."""
            import h11

            body = json.dumps({"error": f"not a valid HTTP request ({msg.rstrip('.').lower()})"}).encode()
            headers = [(b"content-type", b"application/json"), (b"content-length", b"%d" % len(body)),
                       (b"connection", b"close")] + [(k.encode(), v.encode()) for k, v in _SECURITY_HEADERS.items()]
            with contextlib.suppress(h11.LocalProtocolError):
                for event in (h11.Response(status_code=400, headers=headers, reason=b"Bad Request"),
                              h11.Data(data=body), h11.EndOfMessage()):
                    self.transport.write(self.conn.send(event))
            self.transport.close()

    return LimitedProtocol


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
    allowed_hosts : list of str, optional
        Host names (beyond ``localhost``, ``host`` and IP addresses, see
        :class:`AllowedHosts`) that requests may name in their ``Host`` header.
    header_timeout : float
        Seconds a connection may take to send a request's headers, or its body,
        before it is closed (:data:`HEADER_TIMEOUT`).
    max_connections : int
        Connections open at once (:data:`MAX_CONNECTIONS`); one more is closed at once.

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
                 token: str | None = None, allowed_hosts=(), header_timeout: float = HEADER_TIMEOUT,
                 max_connections: int = MAX_CONNECTIONS):
        import uvicorn

        self.token = token = resolve_token(host, token)
        self.host = host
        self.hub = LiveHub(mapper)
        if not isinstance(allowed_hosts, AllowedHosts):
            allowed_hosts = AllowedHosts(host, allowed_hosts)
        self.app = create_app(mapper, model_path, token=token, hub=self.hub, allowed_hosts=allowed_hosts)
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
                                access_log=False, http=_limited_protocol(float(header_timeout), int(max_connections)),
                                timeout_keep_alive=KEEP_ALIVE_TIMEOUT, h11_max_incomplete_event_size=MAX_HEADER_BYTES,
                                backlog=max(int(max_connections), 16))
        self.server = uvicorn.Server(config)
        self.thread = threading.Thread(target=self.server.run, kwargs={"sockets": [sock]},
                                       name="semmap-serve", daemon=True)
        self.thread.start()
        while not self.server.started and self.thread.is_alive():
            self.thread.join(0.02)
        if not self.server.started:
            raise InputError(f"the web server did not start on {host}:{self.port}")

    @property
    def address(self) -> str:
        """The page's address, without the token."""
        host = f"[{self.host.strip('[]')}]" if ":" in self.host else self.host
        return f"http://{host}:{self.port}/"

    @property
    def url(self) -> str:
        """The page's address, with the token (if any) after ``#``, which browsers never send."""
        return self.address + (f"#token={self.token}" if self.token else "")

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
