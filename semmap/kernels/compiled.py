"""The kernels compiled ahead of time: finding and loading numba's machine code.

With numba's just-in-time compiler, every fresh process pays for numba itself
before its first kernel runs: importing numba and building its typing and
lowering registries (which import scipy.linalg) take about 0.5 s, and freeing
them at exit more, while mapping the 18 COLD sequences takes 8 ms. ``semmap
compile`` (:mod:`semmap.tools.compile_kernels`) has numba compile every kernel
once more, ahead of time, into one extension module; a process that finds it
runs the kernels from it and never imports numba. This module is the loader:
it needs nothing of semmap above it, nor numba.

The module holds the very functions numba's JIT compiles, for the argument
types semmap's calls gave them, with the same options (no fastmath, no
reference-counting runtime, this machine's CPU): the results are bit-identical,
which tests/test_jit_paths.py checks on the COLD data. A call whose arguments match none of
the compiled types (numba's unboxing checks only item sizes, so
:class:`Signature` checks dtype, dimensions, layout and writability itself) and
every call when no module matches these sources, this Python, numpy and CPU goes
to numba's JIT as before. The module's name carries a digest of all of these,
so an edited kernel, another numpy or another machine never loads a stale one.

Where: ``$SEMMAP_KERNEL_CACHE`` if set, else ``__pycache__`` beside semmap's
own modules (like the ``.pyc`` files), else the user cache
(``~/.cache/semmap/kernels`` on Linux). ``SEMMAP_DISABLE_AOT=1`` ignores the
module (numba's JIT then, as without one).

Nobody has to remember ``semmap compile``: the first process that finds no
module for its sources (:func:`load` with ``compile_missing``) starts it as a
program of its own in the background (:func:`start_background_build`), says so
in one line on stderr, and goes on with numba's JIT; processes started after
the module is written run from it. A lock file in the folder the module goes to
lets one process compile while the others keep the JIT; a compile that failed
leaves a note there instead, so that it is not retried by every process
(``semmap compile`` retries it). ``SEMMAP_AUTO_COMPILE=0`` turns this off.
"""
from __future__ import annotations

import hashlib
import importlib.machinery
import importlib.util
import json
import os
import platform
import sys
import threading
import time
from pathlib import Path

from .sources import PACKAGE_ROOT, kernel_sources_stamp

__all__ = ["load", "status", "Signature", "start_background_build", "ENV_DIR", "ENV_DISABLE", "ENV_AUTO"]
ENV_DIR = "SEMMAP_KERNEL_CACHE"
ENV_DISABLE = "SEMMAP_DISABLE_AOT"
ENV_AUTO = "SEMMAP_AUTO_COMPILE"
PREFIX = "_semmap_kernels_"
FORMAT = 1  # of the module's manifest (how call signatures are described); part of the module's key


def _cpu_description() -> str:
    """What identifies this CPU's instruction set, read without numba or LLVM:
    the model and feature flags of /proc/cpuinfo where there is one."""
    try:
        with open("/proc/cpuinfo", encoding="ascii", errors="replace") as f:
            keep = [line.strip() for line in f
                    if line.startswith(("model name", "flags", "Features", "CPU part", "vendor_id"))]
        # one CPU's lines are enough (the first of each key)
        seen, lines = set(), []
        for line in keep:
            key = line.split(":", 1)[0].strip()
            if key not in seen:
                seen.add(key)
                lines.append(line)
        if lines:
            return "\n".join(lines)
    except OSError:
        pass
    return f"{platform.machine()} {platform.processor()}"


def module_key() -> str:
    """Digest of everything the compiled module depends on: the kernels' sources,
    the Python and numpy versions (the module is built against their C APIs) and
    the CPU (it is compiled for this one's instruction set)."""
    import numpy

    h = hashlib.sha256()
    for part in (kernel_sources_stamp(), str(FORMAT), sys.version, sys.platform, platform.machine(),
                 numpy.__version__, _cpu_description()):
        h.update(part.encode() + b"\0")
    return h.hexdigest()[:20]


def cache_folders() -> list[Path]:
    """Where compiled kernels are looked for and written, in that order."""
    if os.environ.get(ENV_DIR):
        return [Path(os.environ[ENV_DIR]).expanduser()]
    if sys.platform == "darwin":
        user = Path.home() / "Library" / "Caches" / "semmap" / "kernels"
    elif os.name == "nt":
        user = Path(os.environ.get("LOCALAPPDATA", Path.home())) / "semmap" / "Cache" / "kernels"
    else:
        user = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "semmap" / "kernels"
    return [PACKAGE_ROOT / "__pycache__", user]


def extension_suffix() -> str:
    """The file ending of this Python's extension modules."""
    return importlib.machinery.EXTENSION_SUFFIXES[0]


def module_path(key: str | None = None) -> Path | None:
    """The compiled module for these sources on this machine, if one exists."""
    name = PREFIX + (key or module_key())
    for folder in cache_folders():
        path = folder / (name + extension_suffix())
        if path.is_file() and path.with_suffix("").with_suffix(".json").is_file():
            return path
    return None


def manifest_path(path: Path) -> Path:
    """The manifest (kernel name -> compiled signatures) of the compiled module at ``path``."""
    # "x.cpython-311-x86_64-linux-gnu.so" -> "x.json"
    return path.parent / (path.name.split(".", 1)[0] + ".json")


# -- argument types -------------------------------------------------------------


# numpy's array flag bits (NPY_ARRAY_C_CONTIGUOUS, ... of its C API; tested against
# the flags' properties)
_C, _F, _ALIGNED, _WRITEABLE = 0x0001, 0x0002, 0x0100, 0x0400


class Signature:
    """Whether call arguments have exactly the numba types a function was compiled
    for, as numba's ``typeof`` would give them (an array is 'C' when C-contiguous,
    else 'F' when Fortran-contiguous, else 'A'; a read-only array needs a read-only
    signature; Python ``int``, ``float`` and ``bool`` are int64, float64 and
    boolean).

    Tuples are semmap's state (the same tuple object on every call of a model), so
    the last tuple that matched at each position is remembered and not checked again.

    Examples
    --------
    >>> import numpy as np
    >>> s = Signature([["array", "<f8", 2, "C", True, True], ["int64"]])
    >>> s.matches((np.zeros((2, 3)), 1)), s.matches((np.zeros((3, 2)).T, 1)), s.matches((np.zeros((2, 3)), 1.0))
    (True, False, False)
    """

    def __init__(self, specs):
        self.specs = specs
        self._checks = [self._check(s) for s in specs]

    def matches(self, args) -> bool:
        if len(args) != len(self._checks):
            return False
        for check, value in zip(self._checks, args):
            if not check(value):
                return False
        return True

    @classmethod
    def _check(cls, spec):
        import numpy as np

        kind = spec[0]
        if kind == "array":
            _, dtype, ndim, layout, readonly, aligned = spec
            dtype = np.dtype(dtype)
            # one test of numpy's flag bits (ndarray.flags.num) instead of a
            # property per flag: this runs on every kernel call, 4 arrays a sample
            # for the one-sample observe()
            mask, want = {"C": (_C, _C), "F": (_C | _F, _F), "A": (_C | _F, 0)}[layout]
            if aligned:  # code for unaligned arrays reads aligned ones the same
                mask, want = mask | _ALIGNED, want | _ALIGNED
            if not readonly:  # code that does not write reads a writable array the same
                mask, want = mask | _WRITEABLE, want | _WRITEABLE
            ndarray = np.ndarray

            def check(a):
                return (type(a) is ndarray and a.ndim == ndim and (a.dtype is dtype or a.dtype == dtype)
                        and a.flags.num & mask == want)
            return check
        if kind == "tuple":
            inner = [cls._check(s) for s in spec[1]]
            last = [None]

            def check(t):
                if t is last[0]:
                    return True
                if type(t) is not tuple or len(t) != len(inner):
                    return False
                for c, v in zip(inner, t):
                    if not c(v):
                        return False
                last[0] = t
                return True
            return check
        if kind == "int64":
            return lambda v: type(v) is int or type(v) is np.int64
        if kind == "float64":
            return lambda v: type(v) is float or type(v) is np.float64
        if kind == "bool":
            return lambda v: type(v) is bool or type(v) is np.bool_
        raise ValueError(f"unknown argument type {spec!r}")


# -- loading --------------------------------------------------------------------

_table: dict | None = None
_table_lock = threading.Lock()


def disabled() -> bool:
    """Whether ``SEMMAP_DISABLE_AOT`` asks to ignore compiled kernels."""
    return os.environ.get(ENV_DISABLE, "0") not in ("", "0")


def load(compile_missing: bool = False) -> dict:
    """``{kernel name: [(Signature, compiled function), ...]}`` from the compiled
    module for these sources on this machine; empty when there is none, it is
    disabled, or it cannot be loaded (numba's JIT is then used).

    ``compile_missing``: when there is no module, start compiling one in the
    background (:func:`start_background_build`) for the processes to come; the
    kernels' first call asks for that.

    Examples
    --------
    >>> table = load()
    >>> all(callable(run) for entries in table.values() for _, run in entries)
    True
    """
    global _table
    if _table is not None:
        return _table
    with _table_lock:
        if _table is not None:
            return _table
        table = {}
        key = module_key()
        path = None if disabled() else module_path(key)
        if path is None and compile_missing and not disabled():
            start_background_build(key)
        if path is not None:
            try:
                manifest = json.loads(manifest_path(path).read_text())
                spec = importlib.util.spec_from_file_location(path.name.split(".", 1)[0], path)
                module = importlib.util.module_from_spec(spec)
                spec.loader.exec_module(module)
                for kernel, entries in manifest["kernels"].items():
                    table[kernel] = [(Signature(specs).matches, getattr(module, name)) for name, specs in entries]
            except Exception:  # a broken or foreign file: the JIT it is, as without one
                table = {}
        _table = table
        return table


def status() -> dict:
    """Where the compiled kernels are, whether they are current, or why there are
    none (``semmap compile --status``).

    ``state`` is ``"current"`` (``module`` is for these sources on this machine),
    ``"compiling"`` (a process, ``pid``, is compiling them), ``"failed"`` (the last
    compile failed: ``error``), ``"none"`` or ``"disabled"``; ``stale`` lists modules
    of other sources or machines found in the folders (never loaded).

    Examples
    --------
    >>> sorted(status())
    ['disabled', 'error', 'folders', 'key', 'module', 'pid', 'stale', 'state']
    """
    key = module_key()
    path = None if disabled() else module_path(key)
    folders = cache_folders()
    pid = error = None
    for folder in folders:
        pid = pid or holder(folder, key)
        if error is None and failure_path(folder, key).is_file():
            error = failure_path(folder, key).read_text(errors="replace").strip() or "(no message)"
    stale = sorted(str(f) for folder in folders if folder.is_dir()
                   for f in folder.glob(PREFIX + "*" + extension_suffix()) if key not in f.name)
    state = ("disabled" if disabled() else "current" if path else "compiling" if pid else
             "failed" if error else "none")
    return {"key": key, "module": str(path) if path else None, "disabled": disabled(),
            "folders": [str(f) for f in folders], "state": state, "pid": pid, "error": error, "stale": stale}


# -- compiling in the background ----------------------------------------------

#: a lock older than this is taken for one left by a machine's crash (a compile takes minutes)
LOCK_STALE_SECONDS = 3 * 3600

#: the one line a process says when it starts the compile
STARTED = ("semmap: compiling the kernels ahead of time in the background, once (a few minutes); meanwhile "
           "numba's JIT runs them. `semmap compile --status` tells where they are.")


def auto_compile_wanted() -> bool:
    """Whether a process that finds no compiled kernels starts compiling them
    (``SEMMAP_AUTO_COMPILE``, on unless ``0``)."""
    return os.environ.get(ENV_AUTO, "1") not in ("", "0")


def lock_path(folder: Path, key: str) -> Path:
    """The lock of the compile of module ``key`` into ``folder``."""
    return Path(folder) / f".semmap-compile-{key}.lock"


def failure_path(folder: Path, key: str) -> Path:
    """The note a failed compile of module ``key`` leaves in ``folder`` (its error)."""
    return Path(folder) / f".semmap-compile-{key}.failed"


def log_path(folder: Path, key: str) -> Path:
    """What the background compile of module ``key`` printed."""
    return Path(folder) / f".semmap-compile-{key}.log"


def writable_folder() -> Path | None:
    """The first folder of :func:`cache_folders` this process can write into
    (semmap's ``__pycache__`` of a read-only install is not: the user cache then)."""
    for folder in cache_folders():
        try:
            folder.mkdir(parents=True, exist_ok=True)
        except OSError:
            continue
        if os.access(folder, os.W_OK | os.X_OK):
            return folder
    return None


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except (PermissionError, OSError):
        return True  # exists, another user's
    return True


def holder(folder: Path, key: str) -> int | None:
    """The process compiling module ``key`` into ``folder`` now, or None (no lock,
    or a lock whose process has ended or that is older than :data:`LOCK_STALE_SECONDS`)."""
    try:
        info = json.loads(lock_path(folder, key).read_text())
        pid, since = int(info["pid"]), float(info["time"])
    except (OSError, ValueError, KeyError, TypeError):
        return None
    if time.time() - since > LOCK_STALE_SECONDS or not _alive(pid):
        return None
    return pid


def _write_lock(path: Path, pid: int) -> None:
    tmp = path.with_name(f"{path.name}.{os.getpid()}.tmp")
    tmp.write_text(json.dumps({"pid": pid, "time": time.time()}))
    os.replace(tmp, path)


def claim(folder: Path, key: str, pid: int | None = None) -> bool:
    """Take the lock of the compile of module ``key`` into ``folder`` for ``pid``
    (default: this process). Exactly one of several processes claiming at once
    gets it (the file is created exclusively); a stale lock is taken over."""
    path = lock_path(folder, key)
    # The lock appears with its content or not at all (a hard link of a complete file):
    # a lock created empty and written after would look stale, for a moment, to another
    # process, which would take it over and start a second compile.
    tmp = path.with_name(f"{path.name}.{os.getpid()}.claim")
    try:
        tmp.write_text(json.dumps({"pid": pid or os.getpid(), "time": time.time()}))
    except OSError:
        return False
    try:
        for _ in range(2):
            try:
                os.link(tmp, path)
                return True
            except FileExistsError:
                if holder(folder, key) is not None:
                    return False
                try:  # stale (its process ended without releasing it): take it over
                    os.unlink(path)
                except OSError:
                    pass
            except OSError:
                return False
        return False
    finally:
        try:
            tmp.unlink()
        except OSError:
            pass


def hand_over(folder: Path, key: str, pid: int) -> None:
    """Give the lock this process claimed to the process ``pid`` that compiles."""
    _write_lock(lock_path(folder, key), pid)


def release(folder: Path, key: str) -> None:
    """Drop the lock of module ``key`` in ``folder`` if this process holds it."""
    path = lock_path(folder, key)
    try:
        if int(json.loads(path.read_text())["pid"]) == os.getpid():
            path.unlink()
    except (OSError, ValueError, KeyError, TypeError):
        pass


# The compiling program: `semmap compile --background` of this very semmap, wherever this
# process found it (-P: not whatever `semmap` the working folder holds; the folder above
# the package is added only where it is not on the path already, as for an editable install).
# Its first act: the idle scheduling class (Linux; it runs only on a processor nothing else
# wants), else the lowest priority; then it lets the process that started it finish first,
# for up to START_DELAY seconds (a short command is not slowed even by its imports).
START_DELAY = 10.0
_CHILD = """import os, sys, time
try:
    os.sched_setscheduler(0, os.SCHED_IDLE, os.sched_param(0))
except (AttributeError, OSError):
    try:
        os.nice(19)
    except (AttributeError, OSError):
        pass
root, folder, starter, delay = sys.argv[1], sys.argv[2], int(sys.argv[3]), float(sys.argv[4])
end = time.monotonic() + delay
while time.monotonic() < end:
    try:
        os.kill(starter, 0)
    except ProcessLookupError:
        break
    except OSError:
        pass
    time.sleep(0.1)
if root not in sys.path:
    sys.path.insert(0, root)
from semmap.cli import main
sys.exit(main(["compile", "--background", "--folder", folder]))
"""


def _spawn(argv, env, log: Path) -> int:
    """Start ``argv`` detached (a session of its own), its output into ``log``;
    returns its process id. ``posix_spawn`` where there is one: this process's
    memory is not copied to start it."""
    if hasattr(os, "posix_spawn") and hasattr(os, "POSIX_SPAWN_OPEN"):
        actions = [(os.POSIX_SPAWN_OPEN, 0, os.devnull, os.O_RDONLY, 0),
                   (os.POSIX_SPAWN_OPEN, 1, str(log), os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644),
                   (os.POSIX_SPAWN_DUP2, 1, 2)]
        try:
            return os.posix_spawn(argv[0], argv, env, file_actions=actions, setsid=True)
        except (OSError, TypeError, ValueError, NotImplementedError):
            pass  # as elsewhere
    import subprocess

    kwargs = {"start_new_session": True} if os.name == "posix" else {
        "creationflags": getattr(subprocess, "DETACHED_PROCESS", 0) | getattr(subprocess, "CREATE_NEW_PROCESS_GROUP", 0)}
    with open(log, "wb") as out:
        return subprocess.Popen(argv, stdin=subprocess.DEVNULL, stdout=out, stderr=subprocess.STDOUT, env=env,
                                close_fds=True, **kwargs).pid


def start_background_build(key: str | None = None, say=None) -> int | None:
    """Start ``semmap compile --background`` as a process of its own, unless a
    module exists, another process compiles it, the last compile failed, or no
    folder can be written. Says :data:`STARTED` on stderr (or through ``say``);
    returns the compiling process's id, or None.

    The compile runs detached (its own session: Ctrl-C or the end of this
    process leave it alone), at the lowest priority (:func:`_spawn`), with its
    output in :func:`log_path`; it writes the module atomically and drops the lock.
    (A compile that is killed leaves its lock to a process id that no longer runs,
    so the next process takes it over; only while the process that started it still
    runs, its unreaped id counts as running, for at most :data:`LOCK_STALE_SECONDS`.)

    Examples
    --------
    >>> import os
    >>> os.environ["SEMMAP_AUTO_COMPILE"] = "0"  # turned off (as the test suite does): nothing starts
    >>> start_background_build() is None
    True
    """
    if not auto_compile_wanted() or disabled():
        return None
    key = key or module_key()
    if module_path(key) is not None:
        return None
    folder = writable_folder()
    if folder is None or failure_path(folder, key).exists() or not claim(folder, key):
        return None
    env = dict(os.environ, **{ENV_AUTO: "0"})
    argv = [sys.executable, "-P", "-c", _CHILD, str(PACKAGE_ROOT.parent), str(folder), str(os.getpid()),
            str(START_DELAY)]
    try:
        pid = _spawn(argv, env, log_path(folder, key))
    except OSError:
        release(folder, key)
        return None
    hand_over(folder, key, pid)
    (say or (lambda text: print(text, file=sys.stderr, flush=True)))(STARTED)
    return pid
