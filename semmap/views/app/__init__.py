"""``semmap serve``: the semantic map in a web page, live while the robot maps,
where a person names places (see docs/serve.md).

Needs the ``app`` extra (Starlette, uvicorn, filelock): ``pip install 'semmap[app]'``.
:mod:`semmap.views.app.views` (the JSON the page gets) needs nothing beyond semmap.
"""
from __future__ import annotations

__all__ = ["create_app", "LiveServer", "require_app", "parse_address", "start_page", "wait_for_interrupt"]


def require_app() -> None:
    """Raise a one-line InputError naming the extra when the web stack is missing.

    Examples
    --------
    >>> require_app()          # nothing happens when Starlette and uvicorn are installed
    """
    from ...exceptions import InputError

    missing = []
    for module in ("starlette", "uvicorn", "filelock"):
        try:
            __import__(module)
        except ImportError:
            missing.append(module)
    if missing:
        raise InputError(f"the web page needs {', '.join(missing)}: pip install 'semmap[app]'")


def __getattr__(name):
    if name in ("create_app", "LiveServer"):
        require_app()
        from . import server

        return getattr(server, name)
    raise AttributeError(name)


def parse_address(text: str, default_port: int = 8765) -> tuple[str, int]:
    """``"HOST:PORT"``, ``"HOST"``, ``":PORT"`` or ``"PORT"`` as (host, port).

    Examples
    --------
    >>> parse_address("0.0.0.0:9000"), parse_address("9000"), parse_address("[::1]:80")
    (('0.0.0.0', 9000), ('127.0.0.1', 9000), ('::1', 80))
    """
    from ...exceptions import InputError

    host, port = "127.0.0.1", default_port
    text = text.strip()
    if text.isdigit():
        port = int(text)
    elif text.startswith("["):
        end = text.find("]")
        host, rest = text[1:end], text[end + 1:]
        if rest:
            port = int(rest[1:]) if rest.startswith(":") and rest[1:].isdigit() else -1
    elif ":" in text:
        head, _, tail = text.rpartition(":")
        host = head or host
        port = int(tail) if tail.isdigit() else -1
    elif text:
        host = text
    if not 0 <= port <= 65535:
        raise InputError(f"address {text!r}: expected HOST:PORT with a port in 0..65535")
    return host, port


def start_page(mapper, model_path, host: str, port: int, token: str | None, echo, allowed_hosts=()):
    """Start a :class:`LiveServer` and tell the person where the page is, and its
    token when one was generated (a token the person gave is never printed: the
    page asks for it).

    Examples
    --------
    What ``semmap serve`` and ``--serve`` do (then :func:`wait_for_interrupt`); port 0
    here: any free port:

    >>> import semmap
    >>> mapper = semmap.SemanticMapper("A")
    >>> server = start_page(mapper, None, "127.0.0.1", 0, None, print)  # doctest: +ELLIPSIS
    semantic map page: http://127.0.0.1:.../
    >>> server.url == f"http://127.0.0.1:{server.port}/"
    True
    >>> server.close()
    """
    require_app()
    from .server import LiveServer

    server = LiveServer(mapper, model_path, host=host, port=port, token=token, allowed_hosts=allowed_hosts)
    if server.token and token is None:  # generated: this link is the only way the person gets it
        echo(f"semantic map page: {server.url}")
        echo(f"token for changes (also in the link above): {server.token}")
    else:
        echo(f"semantic map page: {server.address}")
        if server.token:
            echo("changes need the token you gave: the page asks for it (or add #token=... to the address)")
    return server


def wait_for_interrupt(echo, stop=None) -> None:
    """Keep serving until Ctrl-C (``semmap serve`` calls it after :func:`start_page`),
    or until ``stop``, a :class:`threading.Event`, is set (by another thread of a
    program that serves the page itself).

    Examples
    --------
    >>> import threading
    >>> stop = threading.Event()
    >>> threading.Timer(0.05, stop.set).start()
    >>> wait_for_interrupt(print, stop)
    serving until Ctrl-C
    stopped
    """
    import threading

    echo("serving until Ctrl-C")
    try:
        (stop if stop is not None else threading.Event()).wait()
    except KeyboardInterrupt:
        pass
    echo("stopped")
