"""semmap: incremental semantic mapping with unsupervised on-line learning.

* :class:`TopologicalMap` -- SEMMAP, the topological map with object memory (docs/method.md, eqs. (1)-(7));
* :class:`OLARFDSSOM` -- the on-line subspace-clustering SOM of place categories (eqs. (8)-(17));
* :class:`SemanticMapper` -- the pipeline joining them, with persistence (docs/method.md, section 1);
* :data:`CONFIGS` / :func:`get_config` -- the published configurations A and B (docs/method.md, section 6).
"""
from ._version import __version__
from .config import CONFIGS, Config, get_config
from .exceptions import InputError, ModelFileError, ModelLockedError, NotFittedError
from .mapper import SemanticMapper
from .place_clustering import OLARFDSSOM
from .topological_map import TopologicalMap
from .recognition import COLD_OBJECTS, ImageNetRecognizer  # torch is imported only when a recognizer is built
from .sources import Frame, open_source

__all__ = [
    "__version__", "CONFIGS", "Config", "get_config", "InputError", "ModelFileError", "ModelLockedError",
    "NotFittedError",
    "SemanticMapper", "OLARFDSSOM", "TopologicalMap", "COLD_OBJECTS", "ImageNetRecognizer", "Frame", "open_source",
]
