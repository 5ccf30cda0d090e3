"""What every command shares: how it prints, how long it waits for a model file, where a
token comes from, how it names the library's parameters, and the steps a Ctrl-C must not
cut in half."""
from __future__ import annotations

import contextlib
import os
import re
import sys
from pathlib import Path

from ..exceptions import InputError

#: Seconds a command waits for another holder of a model file (e.g. a second `semmap label`).
LOCK_WAIT = 10.0
#: The environment variable a token for the page's changes may come from (not shown by `ps`).
TOKEN_ENV = "SEMMAP_TOKEN"


class OutputClosed(Exception):
    """The reader of the command's output went away (``semmap show | head``): not an error."""


#: The library's parameters, as the command line spells them (messages of the library
#: name the Python parameter; a person typed the option).
OPTIONS = {"image_topic": "--image-topic", "pose_topic": "--pose-topic", "max_gap": "--max-gap",
           "base_frame": "--base-frame", "frame": "--frame", "every": "--every"}
_PARAMETER = re.compile(r"\b(" + "|".join(sorted(OPTIONS, key=len, reverse=True)) + r")(=|\b)")


def echo(text: str = "") -> None:
    try:
        try:
            print(text, flush=True)
        except UnicodeEncodeError:  # a name from an older file that the terminal cannot show: escaped
            encoding = getattr(sys.stdout, "encoding", None) or "utf-8"
            print(text.encode(encoding, "backslashreplace").decode(encoding), flush=True)
    except BrokenPipeError:
        raise OutputClosed() from None


def token_of(args) -> str | None:
    """The token changes made in the page need: ``--token``, else the first line of
    ``--token-file``, else ``$SEMMAP_TOKEN``, else None (generated off loopback)."""
    if getattr(args, "token", None) is not None:
        return args.token
    path = getattr(args, "token_file", None)
    if path is not None:
        path = Path(path)
        if path.is_dir() or not path.is_file():
            raise InputError(f"--token-file {path}: {'is a folder' if path.is_dir() else 'not found'}, expected "
                             "a file holding the token")
        try:
            lines = path.read_text(encoding="utf-8").splitlines()
        except (OSError, UnicodeDecodeError) as exc:
            raise InputError(f"--token-file {path}: cannot be read as text ({getattr(exc, 'strerror', None) or exc})"
                             ) from None
        if not lines or not lines[0].strip() or any(line.strip() for line in lines[1:]):
            raise InputError(f"--token-file {path}: expected the token alone on the first line")
        return lines[0].strip()
    return os.environ.get(TOKEN_ENV) or None


def cli_words(text) -> str:
    """A message of the library in the words of the command line: ``max_gap=1``
    becomes ``--max-gap 1``, ``choose one with pose_topic=:`` ``choose one with
    --pose-topic:``, ``max_gap`` ``--max-gap`` (``frame`` and ``every`` only where an
    ``=`` follows them: elsewhere they are ordinary words).

    Examples
    --------
    >>> cli_words("a gap of 3 s (max_gap=1 s); several pose topics, choose one with pose_topic=: /odom")
    'a gap of 3 s (--max-gap 1 s); several pose topics, choose one with --pose-topic: /odom'
    """

    def option(match) -> str:
        name, sign = match.group(1), match.group(2)
        if name in ("frame", "every") and not sign:
            return match.group(0)  # an ordinary word
        rest = match.string[match.end():match.end() + 1]
        value_follows = bool(sign) and rest not in ("", " ", ":", ";", ",", ")")
        return OPTIONS[name] + (" " if value_follows else "")

    return _PARAMETER.sub(option, str(text))


class _Held:
    depth = 0
    pending = False


@contextlib.contextmanager
def uninterrupted():
    """A step that Ctrl-C must not cut in half (observing one frame and writing its
    vector): a Ctrl-C pressed inside is raised when the step ends."""
    _Held.depth += 1
    try:
        yield
    finally:
        _Held.depth -= 1
        pending = _Held.pending and _Held.depth == 0
        if _Held.depth == 0:
            _Held.pending = False
    if pending:
        raise KeyboardInterrupt


def hold_interrupt() -> bool:
    """For the Ctrl-C handler: inside :func:`uninterrupted`, remember the press and
    say so (True); outside, False (raise it now)."""
    if _Held.depth:
        _Held.pending = True
        return True
    return False
