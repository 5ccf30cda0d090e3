"""What every command shares: how it prints, how long it waits for a model file, where a token comes from."""
from __future__ import annotations

import os
import sys
from pathlib import Path

from ..exceptions import InputError

#: Seconds a command waits for another holder of a model file (e.g. a second `semmap label`).
LOCK_WAIT = 10.0
#: The environment variable a token for the page's changes may come from (not shown by `ps`).
TOKEN_ENV = "SEMMAP_TOKEN"


class OutputClosed(Exception):
    """The reader of the command's output went away (``semmap show | head``): not an error."""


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
