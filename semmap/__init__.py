"""semmap: incremental semantic mapping with unsupervised on-line learning.

* :class:`TopologicalMap` -- SEMMAP, the topological map with object memory (docs/method.md, eqs. (1)-(7));
* :class:`OLARFDSSOM` -- the on-line subspace-clustering SOM of place categories (eqs. (8)-(17));
* :class:`SemanticMapper` -- the pipeline joining them, with persistence (docs/method.md, section 1);
* :data:`CONFIGS` / :func:`get_config` -- the published configurations A and B (docs/method.md, section 6).

The sub-packages are layers, each importing only from those below it
(docs/architecture.md): ``kernels`` < ``core`` < ``io``, ``recognition``,
``estimators``, ``sim`` < ``experiments`` < ``reporting`` < ``views`` < ``tools`` < ``cli``.
"""
from . import _moved
from ._version import __version__
from .exceptions import InputError, ModelFileError, ModelLockedError, NotFittedError

_moved.install()  # the module paths of earlier versions (semmap.mapper, semmap.datasets, ...)

# The rest loads on first use (PEP 562): `import semmap`, and so the start of the
# `semmap` command, imports no numpy, scipy or numba, and a Ctrl-C while a command
# loads them reaches the command's handler (one line, exit 130), not a traceback.
_LAZY = {
    "CONFIGS": "core.config", "Config": "core.config", "get_config": "core.config",
    "SemanticMapper": "core.mapper", "OLARFDSSOM": "core.place_clustering", "TopologicalMap": "core.topological_map",
    "COLD_OBJECTS": "recognition.networks", "ImageNetRecognizer": "recognition.networks",  # torch only when built
    "Frame": "io.sources", "open_source": "io.sources",
}


def __getattr__(name):
    if name not in _LAZY:
        raise AttributeError(f"module 'semmap' has no attribute {name!r}")
    import importlib

    value = getattr(importlib.import_module(f".{_LAZY[name]}", __name__), name)
    globals()[name] = value
    return value


def __dir__():
    return sorted(set(globals()) | set(_LAZY))


__all__ = [
    "__version__", "CONFIGS", "Config", "get_config", "InputError", "ModelFileError", "ModelLockedError",
    "NotFittedError",
    "SemanticMapper", "OLARFDSSOM", "TopologicalMap", "COLD_OBJECTS", "ImageNetRecognizer", "Frame", "open_source",
]
