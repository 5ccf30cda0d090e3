"""Optional numba compilation for the hot loops.

Every kernel in semmap is a plain Python function over numpy arrays, decorated
with :func:`njit`. Where numba is installed the function is compiled once
(``cache=True``, no fastmath, so IEEE operations happen exactly as written);
where it is absent, or ``SEMMAP_DISABLE_JIT=1`` (or numba's own
``NUMBA_DISABLE_JIT=1``) is set, the very same function runs as Python,
slowly but with bit-identical results: the kernels only use ``math`` functions
on scalars and explicit loops, never numpy reductions whose summation order
differs between the two paths.
"""
from __future__ import annotations

import functools
import importlib.util
import os
import threading

from .sources import KERNEL_MODULES, folder_stamp, kernel_sources_stamp

__all__ = ["njit", "njit_inline", "JIT_ENABLED"]


def _jit_wanted() -> bool:
    return os.environ.get("SEMMAP_DISABLE_JIT", "0") in ("", "0") and os.environ.get(
        "NUMBA_DISABLE_JIT", "0"
    ) in ("", "0")


JIT_ENABLED = _jit_wanted() and importlib.util.find_spec("numba") is not None

# numba is imported when the first kernel is called, not at ``import semmap``:
# importing it (with the scipy.linalg it loads) takes about 0.3 s, more than
# everything else a short command does. Until then each kernel is a
# :class:`_LazyKernel`; the first call of any of them compiles (or loads from
# numba's cache) every kernel defined so far and rebinds the module globals
# that name them, so compiled callers see real dispatchers to inline or call.
_pending: list["_LazyKernel"] = []
_numba = None  # the numba module once loaded
_compile_lock = threading.RLock()
_OPTIONS = {"cache": True, "nogil": True, "fastmath": False}


def _load_numba():
    global _numba
    if _numba is None:
        import numba

        # The kernels never allocate (buffers come from Python), so they run without
        # numba's reference-counting runtime: with it, every array passed to a
        # helper costs two atomic operations, which dominated the per-sample step
        # (about 400 ns of 550 ns on the COLD data). ``_nrt`` is an option of
        # numba's own; asked of its option table (compiling a probe took 0.15 s),
        # and without it only speed differs.
        try:
            from numba.core.cpu import CPUTargetOptions

            if hasattr(CPUTargetOptions, "_nrt"):
                _OPTIONS["_nrt"] = False
        except Exception:  # pragma: no cover - another numba's internals
            pass
        _numba = numba
    return _numba


def _stamped_cache(fn):
    """numba's function cache for ``fn``, its freshness stamp extended by
    :func:`semmap.kernels.sources.kernel_sources_stamp` (numba's caching classes are internal: if
    they change, :func:`_compile` falls back to plain ``cache=True``)."""
    from numba.core import caching

    class _StampedLocator:
        def __init__(self, inner):
            self._inner = inner

        def __getattr__(self, name):
            return getattr(self._inner, name)

        def get_source_stamp(self):
            theirs = (kernel_sources_stamp() if fn.__module__ in KERNEL_MODULES
                      else folder_stamp(os.path.dirname(os.path.abspath(fn.__code__.co_filename))))
            return (self._inner.get_source_stamp(), theirs)

    class _Impl(caching.CompileResultCacheImpl):
        def __init__(self, py_func):
            super().__init__(py_func)
            self._locator = _StampedLocator(self._locator)

    class _Cache(caching.FunctionCache):
        _impl_class = _Impl

    return _Cache(fn)


def _compile(fn, options):
    numba = _load_numba()
    opts = dict(_OPTIONS, **options)
    try:
        disp = numba.njit(**dict(opts, cache=False))(fn)
        disp._cache = _stamped_cache(fn)  # what cache=True does, with the wider stamp
        return disp
    except Exception:  # pragma: no cover - another numba's internals
        return numba.njit(**opts)(fn)


class _LazyKernel:
    """A kernel whose numba dispatcher is made on first use (see above).

    Until then, a call whose arguments match a type the kernel was compiled for
    ahead of time (``semmap compile``, :mod:`semmap.kernels.compiled`) runs that
    machine code and numba is never imported; any other call compiles (or loads)
    the dispatchers.
    """

    def __init__(self, fn, options):
        functools.update_wrapper(self, fn)
        self.py_func = fn
        self.key = f"{fn.__module__}.{fn.__qualname__}"
        self._options = options
        self._dispatcher = None
        self._aot = None  # [(matches, compiled function)] once looked up

    def _compiled(self):
        if self._dispatcher is None:
            compile_pending()
        return self._dispatcher

    def __call__(self, *args):
        if self._dispatcher is None:
            if _recording is not None:
                return _record_call(self, args)
            aot = self._aot
            if aot is None:
                from . import compiled

                # no module yet: the first call starts compiling one for the processes to come
                aot = self._aot = compiled.load(compile_missing=True).get(self.key, ())
            for matches, machine_code in aot:
                if matches(args):
                    return machine_code(*args)
        return self._compiled()(*args)

    def __getattr__(self, name):  # dispatcher attributes: stats, signatures, ...
        if name.startswith("__"):
            raise AttributeError(name)
        return getattr(self._compiled(), name)

    def __repr__(self):
        return f"<lazily compiled kernel {self.__qualname__}>"


def compile_pending() -> None:
    """Make the numba dispatcher of every kernel defined so far (compiled, or
    loaded from numba's cache) and rebind the module globals that name them."""
    global _pending
    with _compile_lock:  # a second thread's first call waits for these dispatchers
        kernels, _pending = _pending, []
        try:
            _load_numba()

            def make(kernel):
                return _compile(kernel.py_func, kernel._options)
        except ImportError:  # pragma: no cover - numba present but broken: run as Python
            def make(kernel):
                return kernel.py_func
        for kernel in kernels:
            kernel._dispatcher = make(kernel)
        for kernel in kernels:
            namespace = kernel.py_func.__globals__
            for name, value in list(namespace.items()):
                if type(value) is _LazyKernel and value._dispatcher is not None:
                    namespace[name] = value._dispatcher


_all: list["_LazyKernel"] = []  # every kernel made lazily, for the kernel compiler (semmap.tools.compile_kernels)

# While the kernel compiler learns which argument types semmap's calls give each kernel,
# kernels run as Python and the numba types of each call from outside a kernel are
# kept here (no compiling needed to learn them).
_recording: dict | None = None
_depth = threading.local()


def _record_call(kernel: "_LazyKernel", args):
    depth = getattr(_depth, "value", 0)
    if depth == 0:
        import numba

        _recording.setdefault(kernel, set()).add(tuple(numba.typeof(a) for a in args))
    _depth.value = depth + 1
    try:
        return kernel.py_func(*args)
    finally:
        _depth.value = depth


def record_calls(fn) -> dict:
    """Run ``fn()`` with every kernel as plain Python; returns ``{kernel: {argument
    types, ...}}`` of the calls made from outside kernels (what the kernel
    compiler, :mod:`semmap.tools.compile_kernels`, compiles them for)."""
    global _recording
    with _compile_lock:
        if _numba is not None:
            raise RuntimeError("the kernels are already compiled in this process")
        _recording = {}
        try:
            fn()
            return _recording
        finally:
            _recording = None


def all_kernels() -> list["_LazyKernel"]:
    """Every kernel defined so far that numba had not loaded before (in order)."""
    return list(_all)


def _kernel(fn, **options):
    with _compile_lock:
        if _numba is not None:  # numba already loaded: a module imported late
            return _compile(fn, options)
        kernel = _LazyKernel(fn, options)
        _pending.append(kernel)
        _all.append(kernel)
        return kernel


if JIT_ENABLED:

    def njit(fn):
        """Compile ``fn`` with numba (nopython, cached, no fastmath) on first use.

        Examples
        --------
        >>> from semmap.core.place_clustering import som_predict  # a kernel: @njit def som_predict(...)
        >>> som_predict.__name__
        'som_predict'
        """
        return _kernel(fn)

    def njit_inline(fn):
        """Like :func:`njit`, and inlined into compiled callers at numba-IR level.

        Used for the small helpers of the per-sample step: a real call passes
        every array argument with an atomic reference-count increment and
        decrement, which would cost more than the arithmetic itself.

        Examples
        --------
        >>> from semmap.core.topological_map import semmap_step  # inlined into the mapper's loop
        >>> semmap_step.__name__
        'semmap_step'
        """
        return _kernel(fn, inline="always")

else:  # pragma: no cover

    def njit(fn):
        """numba is absent or disabled: run ``fn`` as plain Python."""
        return fn

    njit_inline = njit
