"""``semmap data download``: the COLD-semCTG files into the user cache."""
from __future__ import annotations

from pathlib import Path

from .common import echo


def cmd_data(args) -> int:
    import os

    from ..io.cold import DATA_ENV, download_cold

    path = download_cold(dest=args.dest, base_url=args.url, progress=not args.quiet, echo=echo)
    echo(f"COLD-semCTG is in {path} (every file's SHA-256 checked)")
    data_env = os.environ.get(DATA_ENV)
    if data_env and Path(data_env).expanduser().resolve() != path.resolve():
        echo(f"note: ${DATA_ENV} is set to {data_env}, which semmap reads first; "
               f"unset it, or use --data {path}")
    return 0
