"""What every command shares: how it prints, and how long it waits for a model file."""
from __future__ import annotations

#: Seconds a command waits for another holder of a model file (e.g. a second `semmap label`).
LOCK_WAIT = 10.0


def echo(text: str = "") -> None:
    print(text, flush=True)
