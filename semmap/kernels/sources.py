"""Which modules hold semmap's kernels, and one digest of their sources.

The list is written out rather than found (by importing, or by searching files
for ``njit``): the digest must be computable without importing any of these
modules, since they import this package, and a module must not become a kernel
module by mentioning the word. A test checks that the list holds exactly the
modules that define kernels.
"""
from __future__ import annotations

import functools
import hashlib
from pathlib import Path

__all__ = ["KERNEL_MODULES", "kernel_sources_stamp"]

#: The folder of the ``semmap`` package.
PACKAGE_ROOT = Path(__file__).resolve().parents[1]

#: Every module that defines kernels (``@njit``), callers after the helpers they inline.
KERNEL_MODULES = (
    "semmap.core.topological_map",
    "semmap.core.place_clustering",
    "semmap.core.metrics",
    "semmap.core.mapper",
)


def kernel_files() -> list[Path]:
    """The source files of :data:`KERNEL_MODULES`, in that order."""
    return [PACKAGE_ROOT.joinpath(*name.split(".")[1:]).with_suffix(".py") for name in KERNEL_MODULES]


@functools.lru_cache(maxsize=None)
def kernel_sources_stamp() -> str:
    """SHA-256 over the sources of every kernel module.

    numba's on-disk cache checks only the file of the cached function itself,
    but a kernel inlines helpers from other modules (the mapper's fused loop
    inlines the SEMMAP step of the topological map): after an edit or a partial
    update of one module, another module's cache would silently keep the old
    machine code. Every semmap kernel's cache entry, and the compiled kernels'
    module, are therefore stamped with this digest too.

    Examples
    --------
    >>> len(kernel_sources_stamp()), kernel_sources_stamp() == kernel_sources_stamp()
    (64, True)
    """
    return _digest(kernel_files())


@functools.lru_cache(maxsize=None)
def folder_stamp(folder: str) -> str:
    """SHA-256 over every module of ``folder``: the stamp of kernels that a package
    other than semmap builds with :func:`semmap.kernels.jit.njit` (semmap cannot
    know which of its modules they inline, so it takes all of them).

    Examples
    --------
    >>> folder_stamp(str(PACKAGE_ROOT / "kernels")) == folder_stamp(str(PACKAGE_ROOT / "kernels"))
    True
    """
    return _digest(sorted(Path(folder).glob("*.py")))


def _digest(files) -> str:
    h = hashlib.sha256()
    for f in files:
        h.update(f.name.encode() + b"\0" + f.read_bytes() + b"\0")
    return h.hexdigest()
