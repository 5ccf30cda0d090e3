"""The saved-model file format, written atomically.

A model file is a ZIP archive (stored, not compressed) holding

* ``meta.json`` -- ``{"format": "semmap-model", "version": 1, "semmap_version": ...,
  "checksum": "<sha256>", ...}`` plus whatever the model adds (configuration,
  environment names, labels);
* one ``.npy`` member per array (``numpy.lib.format``, never pickled).

``checksum`` is the SHA-256 over the rest of the meta data and every array's
name, dtype, shape and bytes in name order, so a file that was truncated, bit-flipped or edited fails to load
with :class:`~semmap.ModelFileError` instead of half-loading. A file written by
a newer format version is refused with a message saying so.

Saving writes a temporary file next to the target, flushes and fsyncs it, then
renames it over the target (``os.replace`` is atomic on POSIX and Windows), so
a crash at any moment leaves either the previous save or the new one.
"""
from __future__ import annotations

import glob
import hashlib
import io
import json
import os
import tempfile
import zipfile
from pathlib import Path

import numpy as np

from ._version import __version__
from .exceptions import ModelFileError
from .validation import existing_file

__all__ = ["FORMAT_NAME", "FORMAT_VERSION", "write_archive", "read_archive", "checksum"]

FORMAT_NAME = "semmap-model"
FORMAT_VERSION = 1


def checksum(arrays: dict[str, np.ndarray], meta: dict | None = None) -> str:
    """SHA-256 over the arrays (name, dtype, shape, bytes, in name order) and the
    meta data other than the checksum itself (canonical JSON)."""
    h = hashlib.sha256()
    if meta is not None:
        h.update(json.dumps({k: v for k, v in meta.items() if k != "checksum"}, sort_keys=True).encode())
    for name in sorted(arrays):
        a = np.ascontiguousarray(arrays[name])
        h.update(name.encode())
        h.update(str(a.dtype.str).encode())
        h.update(repr(a.shape).encode())
        h.update(a.tobytes())
    return h.hexdigest()


def write_archive(path, meta: dict, arrays: dict[str, np.ndarray]) -> Path:
    """Atomically write ``meta`` and ``arrays`` to ``path``; returns the path."""
    path = Path(path)
    meta = dict(meta)
    meta.update(format=FORMAT_NAME, version=FORMAT_VERSION, semmap_version=__version__)
    meta["checksum"] = checksum(arrays, meta)
    directory = path.parent if str(path.parent) else Path(".")
    directory.mkdir(parents=True, exist_ok=True)
    # the pid in the name lets a later save recognise the leftovers of a killed one
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.{os.getpid()}.", suffix=".tmp", dir=directory)
    try:
        with os.fdopen(fd, "wb") as fh:
            with zipfile.ZipFile(fh, "w", compression=zipfile.ZIP_STORED) as zf:
                zf.writestr("meta.json", json.dumps(meta, indent=1, sort_keys=True))
                for name in sorted(arrays):
                    buf = io.BytesIO()
                    np.lib.format.write_array(buf, np.ascontiguousarray(arrays[name]), allow_pickle=False)
                    zf.writestr(name + ".npy", buf.getvalue())
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise
    try:  # make the rename itself durable
        dfd = os.open(directory, os.O_RDONLY)
        try:
            os.fsync(dfd)
        finally:
            os.close(dfd)
    except OSError:
        pass
    _remove_stale_temporaries(path)
    return path


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except (PermissionError, OSError):
        return True
    return True


def _remove_stale_temporaries(path: Path) -> None:
    """Delete temporary files of saves to ``path`` whose process died before the rename."""
    prefix = f".{path.name}."
    for tmp in path.parent.glob(f"{glob.escape(prefix)}*.tmp"):
        pid_text = tmp.name[len(prefix):].split(".", 1)[0]
        if pid_text.isdigit() and int(pid_text) != os.getpid() and not _pid_alive(int(pid_text)):
            try:
                tmp.unlink()
            except OSError:
                pass



def read_archive(path) -> tuple[dict, dict[str, np.ndarray]]:
    """Read and verify a model file; raises :class:`ModelFileError` on any problem."""
    path = existing_file(path, "model file", ModelFileError)
    try:
        with zipfile.ZipFile(path) as zf:
            names = zf.namelist()
            if "meta.json" not in names:
                raise ModelFileError(f"model file {path}: not a semmap model (no meta.json)")
            meta = json.loads(zf.read("meta.json"))
            if not isinstance(meta, dict) or meta.get("format") != FORMAT_NAME:
                raise ModelFileError(f"model file {path}: not a semmap model file")
            version = meta.get("version")
            if not isinstance(version, int) or version < 1:
                raise ModelFileError(f"model file {path}: invalid format version {version!r}")
            if version > FORMAT_VERSION:
                raise ModelFileError(
                    f"model file {path}: format version {version} was written by a newer semmap "
                    f"({meta.get('semmap_version')}); this semmap {__version__} reads up to version {FORMAT_VERSION}"
                )
            arrays = {}
            for name in names:
                if name.endswith(".npy"):
                    with zf.open(name) as fh:
                        arrays[name[:-4]] = np.lib.format.read_array(io.BytesIO(fh.read()), allow_pickle=False)
    except ModelFileError:
        raise
    except (zipfile.BadZipFile, zipfile.LargeZipFile, EOFError, OSError, ValueError, KeyError,
            NotImplementedError, RuntimeError) as exc:  # the last two: flipped compression/encryption flags
        raise ModelFileError(f"model file {path}: unreadable, truncated or corrupted ({exc})") from None
    if checksum(arrays, meta) != meta.get("checksum"):
        raise ModelFileError(f"model file {path}: checksum mismatch (the file is corrupted)")
    return meta, arrays
