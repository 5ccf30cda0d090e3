"""``semmap compile``: numba's machine code for every kernel, ahead of time, in one extension module.

:func:`exercise` runs every kernel (as Python) through semmap's public API and
:func:`semmap.kernels.jit.record_calls` keeps the argument types each got;
:func:`build` has ``numba.pycc`` compile each kernel for those types, with the
options of the JIT (no fastmath, no reference-counting runtime, this machine's
CPU), and writes the module where :mod:`semmap.kernels.compiled` finds it.
:func:`background` is the same, started by the first process that finds no
module (:func:`semmap.kernels.compiled.start_background_build`), and
:func:`wait` waits for such a compile.
"""
from __future__ import annotations

import json
import os
import shutil
import tempfile
import time
from pathlib import Path

from ..kernels import compiled, jit
from ..kernels.compiled import PREFIX, cache_folders, extension_suffix, manifest_path, module_key
from ..kernels.sources import KERNEL_MODULES

__all__ = ["build", "exercise", "background", "wait"]


def spec_of(t):
    """A JSON description of numba type ``t`` that :class:`~semmap.kernels.compiled.Signature` can check
    without numba, or None for a type it does not check (that call stays JIT)."""
    from numba.core import types
    from numba.np.numpy_support import as_dtype

    if isinstance(t, types.Array):
        return ["array", as_dtype(t.dtype).str, t.ndim, t.layout, not t.mutable, bool(t.aligned)]
    if isinstance(t, types.BaseTuple):
        inner = [spec_of(u) for u in t.types]
        return None if any(s is None for s in inner) else ["tuple", inner]
    if t == types.int64:
        return ["int64"]
    if t == types.float64:
        return ["float64"]
    if t == types.boolean:
        return ["bool"]
    return None


def exercise() -> None:
    """Call every kernel through semmap's public API, as semmap's commands and a
    user's code do (read-only and writable inputs, one sample and many, both
    published configurations, the map-context categorizer, save and load, the
    grid search of large maps, the clustering error), so that :func:`build`
    learns the argument types each kernel gets in use.

    :func:`build` runs it through ``jit.record_calls(exercise)``, which needs a
    process whose kernels have not been compiled yet; on its own it is a plain run
    of the public API (from a second to a minute, depending on what numba still
    has to compile in the process):

    Examples
    --------
    >>> exercise() is None
    True
    """
    import numpy as np

    from ..core import topological_map
    from ..core.categorizers import MapContext
    from ..core.config import get_config
    from ..core.mapper import SemanticMapper
    from ..core.metrics import clustering_error_all_dims
    from ..core.place_clustering import OLARFDSSOM
    from ..core.topological_map import TopologicalMap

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


def kernels() -> list:
    """Every semmap kernel (imports each module of :data:`~semmap.kernels.sources.KERNEL_MODULES`)."""
    import importlib

    for name in KERNEL_MODULES:
        importlib.import_module(name)
    return jit.all_kernels()


def build(progress=None, folder=None) -> Path:
    """Compile every kernel ahead of time into this machine's kernel module.

    Needs numba (with its ``numba.pycc``) and a C compiler; takes a minute or two.
    Returns the module's path; writes into ``folder``, else the first folder of
    ``$SEMMAP_KERNEL_CACHE``, semmap's ``__pycache__`` and the user cache that can
    be written, replacing other versions there (a module appears complete or not
    at all).

    ``python -m semmap.tools.compile_kernels`` calls ``build(progress=print)``, which
    replaces the kernel module the other examples use and takes minutes
    (tests/conftest.py's ``kernel_folder`` builds one into a folder of its own). A
    ``folder`` that cannot hold the module is refused first, before any work:

    Examples
    --------
    >>> open("kernels", "w").close()
    >>> build(folder="kernels")
    Traceback (most recent call last):
    ...
    semmap.exceptions.InputError: kernels: is a file, expected a folder to write the compiled kernels into
    """
    from ..exceptions import InputError

    if folder is not None and Path(folder).exists() and not Path(folder).is_dir():
        raise InputError(f"{folder}: is a file, expected a folder to write the compiled kernels into")
    say = progress or (lambda text: None)
    if not jit.JIT_ENABLED:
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
    key = module_key()
    name = PREFIX + key
    t0 = time.perf_counter()
    every = kernels()
    say("running every kernel once, as Python, to learn the argument types semmap's calls give them")
    calls = jit.record_calls(exercise)
    jit.compile_pending()  # numba dispatchers in the kernels' globals, for the compiled callers
    cc = CC(name)
    cc.use_nrt = False  # as the JIT kernels (semmap.kernels.jit): they never allocate
    cc.target_cpu = "host"
    manifest = {"key": key, "kernels": {}}
    n = 0
    for kernel in every:
        entries = []
        for args in sorted(calls.get(kernel, ()), key=str):
            specs = [spec_of(t) for t in args]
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
    for folder in [Path(folder)] if folder is not None else cache_folders():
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
            target = folder / (name + extension_suffix())
            (tmp / (name + ".json")).write_text(json.dumps(manifest))
            os.replace(tmp / (name + ".json"), manifest_path(target))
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


def background(folder) -> int:
    """``semmap compile --background``: what the first process without compiled
    kernels starts (:func:`semmap.kernels.compiled.start_background_build`).

    Runs at the idle priority its starter gave it, holds the folder's lock (claimed for it by the
    process that started it, or claimed here), and on failure leaves the error
    in the folder's note so that processes do not start it again (``semmap
    compile`` in the foreground retries). Returns the exit status.

    A compile takes a minute or more; tests/test_aot.py starts this one as the first
    process without kernels does
    (``test_the_first_processes_without_kernels_start_one_compile_and_say_it_once``).
    The example shows the case that returns at once: another process (here this
    one's parent) holds the folder's lock, so this one leaves the compile to it.

    Examples
    --------
    >>> folder = Path("kernels")
    >>> folder.mkdir()
    >>> compiled.claim(folder, module_key(), pid=os.getppid())
    True
    >>> background(folder)
    0
    >>> compiled.holder(folder, module_key()) == os.getppid()
    True
    """
    folder = Path(folder)
    key = module_key()
    if compiled.holder(folder, key) != os.getpid() and not compiled.claim(folder, key):
        return 0  # another process compiles them
    try:
        if compiled.module_path(key) is None:
            build(progress=lambda text: print(text, flush=True), folder=folder)
        compiled.log_path(folder, key).unlink(missing_ok=True)  # done: nothing to tell
        return 0
    except BaseException as exc:
        try:
            compiled.failure_path(folder, key).write_text(f"{type(exc).__name__}: {exc}\n")
        except OSError:
            pass
        print(f"compiling the kernels failed: {exc}", flush=True)
        return 1
    finally:
        compiled.release(folder, key)


def wait(progress=None, poll: float = 1.0, timeout: float | None = None) -> int | None:
    """Wait while another process compiles the kernels for these sources;
    returns its process id (None: none was compiling).

    Examples
    --------
    >>> wait(timeout=0) is None  # nothing compiles here: it returns at once
    True
    """
    key = module_key()
    waited = None
    t0 = time.monotonic()
    while True:
        pid = next((p for p in (compiled.holder(f, key) for f in cache_folders()) if p), None)
        if pid is None or pid == os.getpid() or (timeout is not None and time.monotonic() - t0 > timeout):
            return waited
        if waited is None and progress is not None:
            progress(f"the kernels are being compiled by process {pid}; waiting for it")
        waited = pid
        time.sleep(poll)
