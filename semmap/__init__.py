"""semmap: incremental semantic mapping with unsupervised on-line learning.

* :class:`TopologicalMap` -- SEMMAP, the topological map with object memory (SPEC §2);
* :class:`OLARFDSSOM` -- the on-line subspace-clustering SOM of place categories (SPEC §3);
* :class:`SemanticMapper` -- the pipeline joining them, with persistence (SPEC §1);
* :data:`CONFIGS` / :func:`get_config` -- the published configurations A and B (SPEC §6).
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
