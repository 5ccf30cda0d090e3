"""The module paths of semmap before its modules were laid out in layers.

``import semmap.mapper``, ``from semmap.datasets import load_cold`` and the like
keep working, quietly: each old path is the very module object of its new one
(so a patch of ``semmap.mapper.X`` is a patch of ``semmap.core.mapper.X``), made
on first import by a finder at the front of :data:`sys.meta_path`.
"""
from __future__ import annotations

import importlib
import sys
from importlib.machinery import ModuleSpec

#: old module path -> new module path (a package maps its submodules too)
MOVED = {
    "semmap.config": "semmap.core.config",
    "semmap.validation": "semmap.core.validation",
    "semmap.topological_map": "semmap.core.topological_map",
    "semmap.place_clustering": "semmap.core.place_clustering",
    "semmap.categorizers": "semmap.core.categorizers",
    "semmap.mapper": "semmap.core.mapper",
    "semmap.naming": "semmap.core.naming",
    "semmap.persistence": "semmap.core.persistence",
    "semmap.metrics": "semmap.core.metrics",
    "semmap.palette": "semmap.core.palette",
    "semmap.datasets": "semmap.io.cold",
    "semmap.sources": "semmap.io.sources",
    "semmap.runtimes": "semmap.recognition.runtimes",
    "semmap.search": "semmap.experiments.search",
    "semmap.baselines": "semmap.experiments.baselines",
    "semmap.research": "semmap.experiments.research",
    "semmap.report": "semmap.reporting.report",
    "semmap.plot": "semmap.reporting.plots",
    "semmap.summary": "semmap.views.summary",
    "semmap.live": "semmap.views.live",
    "semmap.app": "semmap.views.app",
    "semmap.viewers": "semmap.views.viewers",
    "semmap.demo": "semmap.tools.demo",
}


def new_path(name: str) -> str | None:
    """The new path of an old module path, or None if ``name`` did not move.

    >>> new_path("semmap.app.server"), new_path("semmap.core.mapper")
    ('semmap.views.app.server', None)
    """
    head = name
    while head:
        if head in MOVED:
            return MOVED[head] + name[len(head):]
        head = head.rpartition(".")[0]
    return None


# plain classes, not importlib.abc's: that module imports importlib.resources, which
# would be most of what `import semmap` costs
class _Alias:
    def __init__(self, target: str):
        self.target = target

    def create_module(self, spec):
        module = importlib.import_module(self.target)
        self.own_spec = module.__spec__
        return module

    def exec_module(self, module):
        # the import system gave the module the old path's spec: give it its own back
        module.__spec__ = self.own_spec


class MovedFinder:
    """Finds each old module path as its new module."""

    def find_spec(self, fullname, path=None, target=None):
        target_name = new_path(fullname)
        if target_name is None:
            return None
        return ModuleSpec(fullname, _Alias(target_name))


def install() -> None:
    if not any(isinstance(f, MovedFinder) for f in sys.meta_path):
        sys.meta_path.insert(0, MovedFinder())
