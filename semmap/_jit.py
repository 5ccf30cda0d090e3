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

import os

__all__ = ["njit", "njit_inline", "JIT_ENABLED"]


def _jit_wanted() -> bool:
    return os.environ.get("SEMMAP_DISABLE_JIT", "0") in ("", "0") and os.environ.get(
        "NUMBA_DISABLE_JIT", "0"
    ) in ("", "0")


try:  # pragma: no cover - exercised by the two CI paths
    if not _jit_wanted():
        raise ImportError("jit disabled by environment")
    import numba as _numba

    JIT_ENABLED = True

    # The kernels never allocate (buffers come from Python), so they run without
    # numba's reference-counting runtime: with it, every array passed to a
    # helper costs two atomic operations, which dominated the per-sample step
    # (about 400 ns of 550 ns on the COLD data).
    _OPTIONS = {"cache": True, "nogil": True, "fastmath": False}
    try:
        _numba.njit(_nrt=False)(lambda: 0)()
        _OPTIONS["_nrt"] = False
    except Exception:  # an option of numba's own; without it only speed differs
        pass

    def njit(fn):
        """Compile ``fn`` with numba (nopython, cached, no fastmath)."""
        return _numba.njit(**_OPTIONS)(fn)

    def njit_inline(fn):
        """Like :func:`njit`, and inlined into compiled callers at numba-IR level.

        Used for the small helpers of the per-sample step: a real call passes
        every array argument with an atomic reference-count increment and
        decrement, which would cost more than the arithmetic itself.
        """
        return _numba.njit(inline="always", **_OPTIONS)(fn)

except ImportError:  # pragma: no cover
    JIT_ENABLED = False

    def njit(fn):
        """numba is absent or disabled: run ``fn`` as plain Python."""
        return fn

    njit_inline = njit
