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
a crash at any moment leaves either the previous save or the new one. A path
that is a symbolic link is saved to the file it points to (the link stays); a
read-only model file is refused, not replaced; the new file keeps the old one's
mode.

Reading trusts nothing in the file: every member must be stored (semmap never
compressed one), no member may claim more bytes than the file has, and each
array's header must describe exactly the bytes that follow it, so that a load
never allocates more than the file's own size.

One writer at a time: :func:`model_lock` holds a model file exclusively (an OS
lock on ``<path>.lock`` that names its holder); every semmap writer takes it, and
:meth:`SemanticMapper.save <semmap.SemanticMapper.save>` also refuses to overwrite
a file another process saved since the mapper read it (:func:`saved_checksum`).
"""
from __future__ import annotations

import contextlib
import errno
import glob
import hashlib
import io
import json
import os
import stat
import sys
import tempfile
import threading
import time
import zipfile
from pathlib import Path

import numpy as np

from .. import __version__
from ..exceptions import ModelFileError, ModelLockedError
from .validation import existing_file

__all__ = ["note_on_lock", "lock_note", "FORMAT_NAME", "FORMAT_VERSION", "write_archive", "read_archive", "checksum", "model_lock",
           "holds_lock", "lock_path", "saved_checksum"]

FORMAT_NAME = "semmap-model"
FORMAT_VERSION = 1


def checksum(arrays: dict[str, np.ndarray], meta: dict | None = None) -> str:
    """SHA-256 over the arrays (name, dtype, shape, bytes, in name order) and the
    meta data other than the checksum itself (canonical JSON).

    Examples
    --------
    >>> import numpy as np
    >>> a = checksum({"x": np.zeros(3)}, {"kind": "demo"})
    >>> len(a), a == checksum({"x": np.zeros(3)}, {"kind": "demo", "checksum": "ignored"})
    (64, True)
    >>> a == checksum({"x": np.ones(3)}, {"kind": "demo"})
    False
    """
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


def _umask() -> int:
    """The process umask, read without changing it where Linux shows it (os.umask
    can only be read by setting it, which would race with other threads' files)."""
    try:
        with open("/proc/self/status") as status:
            for line in status:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    except (OSError, ValueError):
        pass
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def write_archive(path, meta: dict, arrays: dict[str, np.ndarray]) -> Path:
    """Atomically write ``meta`` and ``arrays`` to ``path``; returns the path.

    Examples
    --------
    >>> import numpy as np, tempfile, pathlib
    >>> path = pathlib.Path(tempfile.mkdtemp()) / "demo.semmap"
    >>> write_archive(path, {"kind": "demo"}, {"x": np.arange(3)}) == path
    True
    >>> meta, arrays = read_archive(path)
    >>> meta["kind"], meta["format"], arrays["x"].tolist()
    ('demo', 'semmap-model', [0, 1, 2])
    """
    given = Path(path)
    # a symbolic link is saved through: renaming over the link itself would turn it into
    # a file of its own, and the file it points to (and its lock) would never see the save
    path = Path(os.path.realpath(given))
    meta = dict(meta)
    meta.update(format=FORMAT_NAME, version=FORMAT_VERSION, semmap_version=__version__)
    meta["checksum"] = checksum(arrays, meta)
    directory = path.parent if str(path.parent) else Path(".")
    directory.mkdir(parents=True, exist_ok=True)
    mode = _mode_to_keep(path)
    # the pid in the name lets a later save recognise the leftovers of a killed one
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.{os.getpid()}.", suffix=".tmp", dir=directory)
    try:
        os.fchmod(fd, mode)  # mkstemp makes 0600; a new model file is like any file the user writes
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
    return given


def _mode_to_keep(path: Path) -> int:
    """The permissions of the file a save replaces (a new file: the umask's). A file
    without write permission for its owner is refused: someone made it read-only, and
    renaming a new file over it would undo that silently (the folder allows it)."""
    try:
        st = os.stat(path)
    except FileNotFoundError:
        return 0o666 & ~_umask()
    mode = stat.S_IMODE(st.st_mode)
    if stat.S_ISREG(st.st_mode) and not mode & stat.S_IWUSR:
        raise PermissionError(errno.EACCES, f"model file is read-only (mode {mode:04o}); not replaced: make it "
                                            "writable (chmod u+w) or save to another file", str(path))
    return mode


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
    """Read and verify a model file; raises :class:`ModelFileError` on any problem.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> bad = pathlib.Path(tempfile.mkdtemp()) / "bad.semmap"
    >>> _ = bad.write_bytes(b"not a zip file")
    >>> try:
    ...     read_archive(bad)
    ... except ModelFileError as error:
    ...     print(str(error).split(": ", 1)[1][:33])
    unreadable, truncated or corrupte
    """
    path = existing_file(path, "model file", ModelFileError)
    try:
        # one open file for the size and the archive: a save replacing the file in
        # between would pair one file's size with another's members
        with open(path, "rb") as fh, zipfile.ZipFile(fh) as zf:
            _check_members(path, zf.infolist(), os.fstat(fh.fileno()).st_size)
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
                    arrays[name[:-4]] = _array(path, name, zf.read(name))
    except ModelFileError:
        raise
    except (zipfile.BadZipFile, zipfile.LargeZipFile, EOFError, OSError, ValueError, KeyError,
            NotImplementedError, RuntimeError, SyntaxError) as exc:
        # NotImplementedError, RuntimeError: flipped compression / encryption flags; RuntimeError
        # also covers a meta.json nested too deeply (RecursionError); SyntaxError: an array header
        raise ModelFileError(f"model file {path}: unreadable, truncated or corrupted "
                             f"({type(exc).__name__}: {str(exc)[:200]})") from None
    if checksum(arrays, meta) != meta.get("checksum"):
        raise ModelFileError(f"model file {path}: checksum mismatch (the file is corrupted)")
    return meta, arrays


def _check_members(path: Path, infos: list, size: int) -> None:
    """Refuse members that could make reading them cost more than the file's size:
    compressed ones (a few kB can inflate to GB before any check), and ones claiming
    more bytes than the file holds."""
    total = 0
    for info in infos:
        if info.compress_type != zipfile.ZIP_STORED:
            raise ModelFileError(f"model file {path}: member {info.filename[:80]!r} is compressed; semmap writes "
                                 "its members stored, never compressed, and reads no other")
        total += info.file_size
        if info.file_size != info.compress_size or total > size:
            raise ModelFileError(f"model file {path}: unreadable, truncated or corrupted (member "
                                 f"{info.filename[:80]!r} claims {info.file_size} bytes; the file has {size})")


def _array(path: Path, name: str, blob: bytes) -> np.ndarray:
    """The array of one ``.npy`` member, its header checked against the bytes that
    follow it before anything is allocated (numpy would allocate what the header says)."""
    fh = io.BytesIO(blob)
    version = np.lib.format.read_magic(fh)
    if version == (1, 0):
        shape, fortran, dtype = np.lib.format.read_array_header_1_0(fh)
    elif version == (2, 0):
        shape, fortran, dtype = np.lib.format.read_array_header_2_0(fh)
    else:
        raise ModelFileError(f"model file {path}: array {name[:80]!r} has an unknown format version {version}")
    if dtype.hasobject:
        raise ModelFileError(f"model file {path}: array {name[:80]!r} holds Python objects (never loaded)")
    count = 1
    for n in shape:
        count *= int(n)
    if count * dtype.itemsize != len(blob) - fh.tell():
        raise ModelFileError(f"model file {path}: unreadable, truncated or corrupted (array {name[:80]!r} "
                             f"claims shape {tuple(shape)} of {dtype}, {count * dtype.itemsize} bytes; the member "
                             f"holds {len(blob) - fh.tell()})")
    flat = np.frombuffer(blob, dtype=dtype, count=count, offset=fh.tell())
    return (flat.reshape(shape[::-1]).transpose() if fortran else flat.reshape(shape)).copy()


# ------------------------------------------------------------------------ one writer
#: Paths (resolved) this process holds with :func:`model_lock`, and their holders.
_HELD: dict[str, dict] = {}
_HELD_GUARD = threading.Lock()


def _key(path) -> str:
    return os.path.realpath(os.fspath(path))


def lock_path(path) -> Path:
    """The lock file of a model file: ``<path>.lock`` (left in place after use).

    Examples
    --------
    >>> lock_path("robot.semmap").name
    'robot.semmap.lock'
    """
    return Path(os.fspath(path) + ".lock")


def holds_lock(path) -> bool:
    """Whether this process holds ``path`` with :func:`model_lock` right now.

    Examples
    --------
    >>> import os, tempfile
    >>> path = os.path.join(tempfile.mkdtemp(), "m.semmap")
    >>> with model_lock(path):
    ...     holds_lock(path)
    True
    >>> holds_lock(path)
    False
    """
    with _HELD_GUARD:
        return _key(path) in _HELD


def _describe(holder: dict | None) -> str:
    if not holder:
        return "another process"
    since = time.strftime("%H:%M:%S", time.localtime(holder.get("since", 0)))
    who = f"{holder.get('owner', '?')} (pid {holder.get('pid', '?')}"
    if holder.get("command"):
        who += f": {holder['command']}"
    return who + f") since {since}"


def _read_holder(lock_file: Path) -> dict | None:
    try:
        holder = json.loads(lock_file.read_text())
    except (OSError, ValueError):  # gone, unreadable, or being written this instant
        return None
    return holder if isinstance(holder, dict) else None


@contextlib.contextmanager
def model_lock(path, owner: str = "semmap serve", timeout: float = 0.0):
    """Hold the model file ``path`` exclusively while changing it.

    Every semmap writer takes it (``semmap map --model``, ``semmap label``,
    :meth:`SemanticMapper.save <semmap.SemanticMapper.save>` and auto-saves, the
    web app), so no process can overwrite a save another made in between. The
    lock is an OS lock on ``<path>.lock`` (the ``filelock`` library), released
    when the block ends or the process dies; the lock file names the holder and
    is removed when the block ends. A second holder, in this or another process,
    waits up to ``timeout`` seconds, then gets :class:`~semmap.ModelLockedError`
    naming the holder (owner, pid, command line, since when).

    Examples
    --------
    >>> import tempfile, os
    >>> path = os.path.join(tempfile.mkdtemp(), "m.semmap")
    >>> with model_lock(path, owner="my robot"):
    ...     holds_lock(path)
    True
    """
    from filelock import FileLock, Timeout

    key = _key(path)
    lock_file = lock_path(key)
    with _HELD_GUARD:
        inside = _HELD.get(key)
    if inside is not None:  # flock would not stop a second holder in this process before it waits
        raise ModelLockedError(f"model file {path} is in use by {_describe(inside)}")
    lock_file.parent.mkdir(parents=True, exist_ok=True)
    lock = FileLock(str(lock_file))
    deadline = time.monotonic() + max(float(timeout), 0.0)
    while True:
        try:
            lock.acquire(timeout=max(deadline - time.monotonic(), 0.0))
        except Timeout:
            raise ModelLockedError(f"model file {path} is in use by {_describe(_read_holder(lock_file))}; "
                                   "try again when it has finished") from None
        checkable = getattr(getattr(lock, "_context", None), "lock_file_fd", None) is not None
        if not checkable or _still_the_lock_file(lock, lock_file):
            break
        lock.release()  # we locked a file its last holder had removed: lock the one there now
    holder = {"owner": str(owner), "pid": os.getpid(), "command": _command_line()[:300], "since": time.time()}
    try:
        with _HELD_GUARD:
            if key in _HELD:  # another thread of this process got here first
                raise ModelLockedError(f"model file {path} is in use by {_describe(_HELD[key])}")
            _HELD[key] = holder
        try:
            try:
                lock_file.write_text(json.dumps(holder))
            except OSError:
                pass  # the lock holds without the note; a waiter then says "another process"
            yield lock_file
        finally:
            with _HELD_GUARD:
                _HELD.pop(key, None)
            if checkable:  # removed while held; a waiter that opened it meanwhile sees that and retries
                try:
                    lock_file.unlink()
                except OSError:
                    pass
            else:  # without the check, waiters must all find the same file: leave it
                try:
                    lock_file.write_text("")
                except OSError:
                    pass
    finally:
        lock.release()


def note_on_lock(path, **fields) -> None:
    """Add ``fields`` (plain JSON values) to the note of the lock this process holds
    on ``path``: what another process that finds the file locked reads (``semmap
    serve`` adds the page's address, so that ``semmap label`` can point there).

    Examples
    --------
    >>> import tempfile, os
    >>> path = os.path.join(tempfile.mkdtemp(), "m.semmap")
    >>> with model_lock(path, owner="semmap serve"):
    ...     note_on_lock(path, url="http://127.0.0.1:8765/")
    ...     lock_note(path)["url"]
    'http://127.0.0.1:8765/'
    """
    key = _key(path)
    with _HELD_GUARD:
        holder = _HELD.get(key)
        if holder is None:
            raise ModelLockedError(f"model file {path}: this process does not hold its lock")
        holder.update(fields)
        note = dict(holder)
    try:
        lock_path(key).write_text(json.dumps(note))
    except OSError:
        pass  # the lock holds without the note


def lock_note(path) -> dict | None:
    """The note of whoever holds the lock on ``path`` now (None when nobody does):
    ``owner``, ``pid``, ``since`` and what the holder added (:func:`note_on_lock`).

    Examples
    --------
    >>> import tempfile, os
    >>> lock_note(os.path.join(tempfile.mkdtemp(), "m.semmap")) is None
    True
    """
    key = _key(path)
    with _HELD_GUARD:
        if key in _HELD:
            return dict(_HELD[key])
    from filelock import FileLock, Timeout

    lock_file = lock_path(key)
    if not lock_file.exists():
        return None
    probe = FileLock(str(lock_file))
    try:
        probe.acquire(timeout=0)
    except Timeout:  # held by another process: its note says who
        return _read_holder(lock_file) or {}
    except OSError:
        return None
    probe.release()
    return None


#: Options whose value is a secret: the lock file, readable by anyone who can read the
#: folder, and the messages of other writers show the command line without it.
_SECRET_OPTIONS = ("--token",)


def _command_line() -> str:
    """This process's command line as the lock file names it, secrets left out."""
    shown, hide = [], False
    for arg in sys.argv:
        if hide:
            shown.append("***")
            hide = False
        elif arg in _SECRET_OPTIONS:
            shown.append(arg)
            hide = True
        elif arg.startswith(tuple(f"{option}=" for option in _SECRET_OPTIONS)):
            shown.append(arg.split("=", 1)[0] + "=***")
        else:
            shown.append(arg)
    return " ".join(shown)


def _still_the_lock_file(lock, lock_file: Path) -> bool:
    """Whether the file ``lock`` holds is the one at ``lock_file`` now (its last
    holder removes it on release; a waiter may have opened it just before)."""
    fd = lock._context.lock_file_fd
    try:
        return os.path.samestat(os.fstat(fd), os.stat(lock_file))
    except OSError:
        return False


def saved_checksum(path) -> str | None:
    """The checksum recorded in the model file at ``path`` (None: no readable model
    file there). Reads only the file's meta data.

    Examples
    --------
    >>> import os, tempfile, numpy as np
    >>> path = os.path.join(tempfile.mkdtemp(), "m.semmap")
    >>> saved_checksum(path) is None
    True
    >>> _ = write_archive(path, {"kind": "demo"}, {"x": np.zeros(2)})
    >>> saved_checksum(path) == read_archive(path)[0]["checksum"]
    True
    """
    try:
        with open(path, "rb") as fh, zipfile.ZipFile(fh) as zf:
            _check_members(Path(path), zf.infolist(), os.fstat(fh.fileno()).st_size)
            meta = json.loads(zf.read("meta.json"))
    except (OSError, ValueError, KeyError, zipfile.BadZipFile, zipfile.LargeZipFile, EOFError,
            NotImplementedError, RuntimeError):  # ModelFileError is a ValueError
        return None
    value = meta.get("checksum") if isinstance(meta, dict) else None
    return value if isinstance(value, str) else None
