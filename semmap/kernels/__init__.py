"""The machinery under the per-sample steps (the lowest layer; it imports nothing of semmap).

* :mod:`semmap.kernels.jit` -- :func:`~semmap.kernels.jit.njit`: a kernel is a plain
  Python function over numpy arrays, compiled by numba on first use where numba is
  installed, and run as Python (bit-identical, slowly) where it is not;
* :mod:`semmap.kernels.compiled` -- the loader of the kernels compiled ahead of time
  (``semmap compile``), which needs neither numba nor any other part of semmap;
* :mod:`semmap.kernels.sources` -- which modules hold kernels, and the digest of their
  sources that keeps every cache of machine code honest.

The kernels themselves live with the equations they implement, in :mod:`semmap.core`.
"""
