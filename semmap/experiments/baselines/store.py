"""Trained baselines' categories kept on disk across commands.

``semmap reproduce baselines`` and ``semmap reproduce categorizer`` train the very
same baseline runs (the same methods, parameters, orders and seeds), and a person
iterating on the categorizer runs the second one again and again with the baselines
unchanged. Each trained run's categories of every node it was asked about are kept
in one small file named by a hash of everything the run depends on:

- the method, its parameters and the run's seed;
- the training vectors themselves, in their training order, and the vectors predicted;
- the versions of the clusterer's library, of numpy and of semmap.

A change to any of them (other data, another map configuration, a new river) is
another key, so a stored run is never stale; a file that cannot be read is trained
again and written anew. The folder is ``$SEMMAP_RUN_CACHE``, or
``semmap/baseline-runs`` in the user cache (``$XDG_CACHE_HOME``, default
``~/.cache``); deleting it costs only the time to train again.
"""
from __future__ import annotations

import hashlib
import io
import json
import os
import tempfile
import zipfile
from importlib import metadata
from pathlib import Path

import numpy as np

__all__ = ["STORE_ENV", "RunStore", "run_key"]

#: the environment variable naming the folder
STORE_ENV = "SEMMAP_RUN_CACHE"
#: bumped when what a file holds changes meaning
FORMAT = 1


def _default_folder() -> Path:
    """``$SEMMAP_RUN_CACHE``, else ``semmap/baseline-runs`` in the user cache."""
    if os.environ.get(STORE_ENV):
        return Path(os.environ[STORE_ENV]).expanduser()
    return Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "semmap" / "baseline-runs"


def _version(distribution: str) -> str:
    try:
        return metadata.version(distribution)
    except metadata.PackageNotFoundError:
        return "none"


def run_key(method: str, library: str, params: dict, seed: int, training: list[np.ndarray],
            predicted: dict[str, np.ndarray]) -> str:
    """The name of one trained run: a SHA-256 of everything its categories depend on.

    Examples
    --------
    >>> x = [np.zeros((3, 2))]
    >>> a = run_key("Birch", "scikit-learn", {"threshold": 0.5}, 0, x, {"s": np.ones((2, 2))})
    >>> a == run_key("Birch", "scikit-learn", {"threshold": 0.5}, 0, x, {"s": np.ones((2, 2))})
    True
    >>> a == run_key("Birch", "scikit-learn", {"threshold": 0.6}, 0, x, {"s": np.ones((2, 2))})
    False
    """
    from ... import __version__

    head = {"format": FORMAT, "method": method, "params": params, "seed": int(seed),
            "versions": {library: _version(library), "numpy": np.__version__, "semmap": __version__}}
    h = hashlib.sha256(json.dumps(head, sort_keys=True, default=repr).encode())
    for part, arrays in (("train", list(enumerate(training))), ("predict", sorted(predicted.items()))):
        for name, array in arrays:
            array = np.ascontiguousarray(array)
            h.update(f"|{part}|{name}|{array.dtype.str}|{array.shape}|".encode())
            h.update(array.data)
    return h.hexdigest()[:40]


class RunStore:
    """The trained runs kept in ``folder`` (default: ``$SEMMAP_RUN_CACHE``, else ``semmap/baseline-runs`` in the user cache), by :func:`run_key`.

    Examples
    --------
    >>> store = RunStore("runs")  # a temporary folder of the example
    >>> store.get("k") is None
    True
    >>> store.put("k", {"a": np.array([1, 2, 2])})
    >>> store.get("k")["a"].tolist(), len(store)
    ([1, 2, 2], 1)
    """

    def __init__(self, folder: str | os.PathLike | None = None):
        self.folder = Path(folder) if folder is not None else _default_folder()

    def __len__(self) -> int:
        """How many runs are stored."""
        try:
            return sum(1 for _ in self.folder.glob("*.npz"))
        except OSError:
            return 0

    def _path(self, key: str) -> Path:
        return self.folder / f"{key}.npz"

    def get(self, key: str, names=None) -> dict[str, np.ndarray] | None:
        """The categories stored under ``key`` (every one of ``names``, if given), or None."""
        try:
            with np.load(self._path(key), allow_pickle=False) as f:
                found = {name: f[name].astype(np.int64) for name in f.files}
        except (OSError, ValueError, EOFError, KeyError, zipfile.BadZipFile):
            return None  # missing, truncated or not ours: trained again
        if names is not None and not set(names) <= set(found):
            return None
        return found

    def put(self, key: str, categories: dict[str, np.ndarray]) -> None:
        """Keep ``categories`` under ``key``: written whole or not at all (a temporary
        file renamed over it). A folder that cannot be written loses nothing but the
        time to train again, so that is not an error."""
        buffer = io.BytesIO()
        np.savez_compressed(buffer, **{name: np.asarray(v, dtype=np.int32) for name, v in categories.items()})
        try:
            self.folder.mkdir(parents=True, exist_ok=True)
            fd, tmp = tempfile.mkstemp(prefix=".run-", suffix=".tmp", dir=self.folder)
            try:
                with os.fdopen(fd, "wb") as f:
                    f.write(buffer.getvalue())
                os.replace(tmp, self._path(key))
            except BaseException:
                Path(tmp).unlink(missing_ok=True)
                raise
        except OSError:
            pass
