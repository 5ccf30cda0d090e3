"""The kernels compiled ahead of time: numba's machine code in an extension module.

With numba's just-in-time compiler, every fresh process pays for numba itself
before its first kernel runs: importing numba and building its typing and
lowering registries (which import scipy.linalg) take about 0.5 s, and freeing
them at exit more, while mapping the 18 COLD sequences takes 8 ms. ``semmap
compile`` (:func:`build`) has numba compile every kernel once more, ahead of
time (``numba.pycc``), into one extension module; a process that finds it runs
the kernels from it and never imports numba.

The module holds the very functions numba's JIT compiles, for the argument
types semmap's calls gave them while :func:`exercise` ran every kernel (as
Python) through semmap's public API, with the same options (no fastmath, no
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
"""
from __future__ import annotations

import hashlib
import importlib.machinery
import importlib.util
import json
import os
import platform
import shutil
import sys
import tempfile
import threading
import time
from pathlib import Path

__all__ = ["build", "load", "module_path", "module_key", "Signature", "exercise", "status"]

PACKAGE = Path(__file__).resolve().parent
ENV_DIR = "SEMMAP_KERNEL_CACHE"
ENV_DISABLE = "SEMMAP_DISABLE_AOT"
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
    from ._jit import kernel_sources_stamp
    import numpy

    h = hashlib.sha256()
    for part in (kernel_sources_stamp(str(PACKAGE)), str(FORMAT), sys.version, sys.platform, platform.machine(),
                 numpy.__version__, _cpu_description()):
        h.update(part.encode() + b"\0")
    return h.hexdigest()[:20]


def _folders() -> list[Path]:
    if os.environ.get(ENV_DIR):
        return [Path(os.environ[ENV_DIR]).expanduser()]
    if sys.platform == "darwin":
        user = Path.home() / "Library" / "Caches" / "semmap" / "kernels"
    elif os.name == "nt":
        user = Path(os.environ.get("LOCALAPPDATA", Path.home())) / "semmap" / "Cache" / "kernels"
    else:
        user = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "semmap" / "kernels"
    return [PACKAGE / "__pycache__", user]


def _suffix() -> str:
    return importlib.machinery.EXTENSION_SUFFIXES[0]


def module_path(key: str | None = None) -> Path | None:
    """The compiled module for these sources on this machine, if one exists."""
    name = PREFIX + (key or module_key())
    for folder in _folders():
        path = folder / (name + _suffix())
        if path.is_file() and path.with_suffix("").with_suffix(".json").is_file():
            return path
    return None


def _manifest_path(path: Path) -> Path:
    # "x.cpython-311-x86_64-linux-gnu.so" -> "x.json"
    return path.parent / (path.name.split(".", 1)[0] + ".json")


# -- argument types -------------------------------------------------------------


def _spec_of(t):
    """A JSON description of numba type ``t`` that :class:`Signature` can check
    without numba, or None for a type it does not check (that call stays JIT)."""
    from numba.core import types
    from numba.np.numpy_support import as_dtype

    if isinstance(t, types.Array):
        return ["array", as_dtype(t.dtype).str, t.ndim, t.layout, not t.mutable, bool(t.aligned)]
    if isinstance(t, types.BaseTuple):
        inner = [_spec_of(u) for u in t.types]
        return None if any(s is None for s in inner) else ["tuple", inner]
    if t == types.int64:
        return ["int64"]
    if t == types.float64:
        return ["float64"]
    if t == types.boolean:
        return ["bool"]
    return None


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


def _disabled() -> bool:
    return os.environ.get(ENV_DISABLE, "0") not in ("", "0")


def load() -> dict:
    """``{kernel name: [(Signature, compiled function), ...]}`` from the compiled
    module for these sources on this machine; empty when there is none, it is
    disabled, or it cannot be loaded (numba's JIT is then used)."""
    global _table
    if _table is not None:
        return _table
    with _table_lock:
        if _table is not None:
            return _table
        table = {}
        path = None if _disabled() else module_path()
        if path is not None:
            try:
                manifest = json.loads(_manifest_path(path).read_text())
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
    """Where the compiled kernels are, or why there are none (``semmap compile --status``)."""
    key = module_key()
    path = None if _disabled() else module_path(key)
    return {"key": key, "module": str(path) if path else None, "disabled": _disabled(),
            "folders": [str(f) for f in _folders()]}


# -- building -------------------------------------------------------------------


def exercise() -> None:
    """Call every kernel through semmap's public API, as semmap's commands and a
    user's code do (read-only and writable inputs, one sample and many, both
    published configurations, the map-context categorizer, save and load, the
    grid search of large maps, the clustering error), so that :func:`build`
    learns the argument types each kernel gets in use."""
    import numpy as np

    from . import topological_map
    from .categorizers import MapContext
    from .config import get_config
    from .mapper import SemanticMapper
    from .metrics import clustering_error_all_dims
    from .place_clustering import OLARFDSSOM
    from .topological_map import TopologicalMap

    rng = np.random.default_rng(0)
    steps = rng.normal(scale=0.3, size=(400, 2))
    P = np.cumsum(steps, axis=0)
    R = (rng.random((400, 10)) < 0.2) * rng.random((400, 10))
    frozen_P, frozen_R = P.copy(), R.copy()
    frozen_P.setflags(write=False)
    frozen_R.setflags(write=False)
    with tempfile.TemporaryDirectory() as tmp:
        for config in ("A", "B"):
            for categorizer in ("olarfdssom", "mapcontext", MapContext(alpha=0.5)):
                for positions, objects in ((P, R), (frozen_P, frozen_R)):
                    mapper = SemanticMapper(config, categorizer=categorizer)
                    mapper.new_environment("a")
                    mapper.observe_many(positions[:300], objects[:300])
                    for t in range(300, 320):
                        mapper.observe(positions[t], objects[t])
                    mapper.categories("a")
                    path = mapper.save(Path(tmp) / "m.semmap")
                    again = SemanticMapper.load(path)
                    again.new_environment("b")
                    again.observe_many(positions[320:], objects[320:])
                    again.categories("b")
            cfg = get_config(config)
            som = OLARFDSSOM(**cfg.olarfdssom)
            for X in (R, frozen_R):
                som.partial_fit(X[:200])
                for x in X[200:210]:
                    som.learn_one(x)
                som.predict(X)
                som.predict_one(X[0])
            topo = TopologicalMap(**cfg.semmap)
            topo.learn_many(P[:200], R[:200])
            for t in range(200, 210):
                topo.learn_one(P[t], R[t])
            topo.learn_many(frozen_P, frozen_R)
            TopologicalMap(**cfg.semmap).set_state(topo.get_state())
            linear = topological_map.LINEAR_SEARCH_MAX_NODES
            topological_map.LINEAR_SEARCH_MAX_NODES = 0  # the grid search of large maps, from the first node
            try:
                for positions, objects in ((P, R), (frozen_P, frozen_R)):
                    TopologicalMap(**cfg.semmap).learn_many(positions, objects)
                    mapper = SemanticMapper(config)
                    mapper.new_environment("a")
                    mapper.observe_many(positions, objects)
            finally:
                topological_map.LINEAR_SEARCH_MAX_NODES = linear
    truth = rng.integers(0, 4, 50)
    for found in (rng.integers(0, 6, 50), rng.integers(0, 3, 50)):  # more and fewer clusters than categories
        clustering_error_all_dims(truth, found)


def _kernels():
    """Every semmap kernel (imports each module that defines kernels)."""
    import importlib

    from . import _jit

    for f in _jit.kernel_modules(PACKAGE):
        if f.stem != "_jit":
            importlib.import_module(f"{__package__}.{f.stem}")
    return list(_jit.all_kernels())


def build(progress=None) -> Path:
    """Compile every kernel ahead of time into this machine's kernel module.

    Needs numba (with its ``numba.pycc``) and a C compiler; takes a minute or two.
    Returns the module's path; writes into the first folder of ``$SEMMAP_KERNEL_CACHE``,
    semmap's ``__pycache__`` and the user cache that can be written, replacing
    other versions there (a module appears complete or not at all).
    """
    from ._jit import JIT_ENABLED
    from .exceptions import InputError

    say = progress or (lambda text: None)
    if not JIT_ENABLED:
        raise InputError("numba is not installed or is disabled (SEMMAP_DISABLE_JIT / NUMBA_DISABLE_JIT): "
                         "nothing to compile")
    import warnings

    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            from numba.pycc import CC
    except ImportError as exc:
        if exc.name == "setuptools":
            raise InputError("compiling the kernels needs setuptools: pip install setuptools") from None
        raise InputError(f"this numba has no ahead-of-time compiler (numba.pycc): {exc}") from None
    from . import _jit

    key = module_key()
    name = PREFIX + key
    t0 = time.perf_counter()
    kernels = _kernels()
    say("running every kernel once, as Python, to learn the argument types semmap's calls give them")
    calls = _jit.record_calls(exercise)
    _jit._compile_pending()  # numba dispatchers in the kernels' globals, for the compiled callers
    cc = CC(name)
    cc.use_nrt = False  # as the JIT kernels (semmap/_jit.py): they never allocate
    cc.target_cpu = "host"
    manifest = {"key": key, "kernels": {}}
    n = 0
    for kernel in kernels:
        entries = []
        for args in sorted(calls.get(kernel, ()), key=str):
            specs = [_spec_of(t) for t in args]
            if any(s is None for s in specs):
                continue
            export = f"k{n}"
            n += 1
            cc.export(export, args)(kernel.py_func)  # the return type is inferred
            entries.append([export, specs])
        if entries:
            manifest["kernels"][kernel.key] = entries
    if not n:
        raise InputError("no kernel was called while exercising them; nothing to compile")
    errors = []
    for folder in _folders():
        try:
            folder.mkdir(parents=True, exist_ok=True)
            tmp = Path(tempfile.mkdtemp(prefix=".semmap-compile-", dir=folder))
        except OSError as exc:
            errors.append(f"{folder}: {exc.strerror or exc}")
            continue
        try:
            cc.output_dir = str(tmp)
            say(f"compiling {n} kernel signatures of {len(manifest['kernels'])} kernels ahead of time")
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                cc.compile()
            built = next(tmp.glob(name + ".*"))
            target = folder / (name + _suffix())
            (tmp / (name + ".json")).write_text(json.dumps(manifest))
            os.replace(tmp / (name + ".json"), _manifest_path(target))
            os.replace(built, target)
            for old in folder.glob(PREFIX + "*"):
                if not old.name.startswith(name):
                    old.unlink(missing_ok=True)
        except Exception as exc:
            raise InputError(f"compiling the kernels failed (a C compiler is needed): {exc}") from None
        finally:
            shutil.rmtree(tmp, ignore_errors=True)
        say(f"wrote {target} ({time.perf_counter() - t0:.0f} s)")
        return target
    raise InputError("no folder to write the compiled kernels into: " + "; ".join(errors))
