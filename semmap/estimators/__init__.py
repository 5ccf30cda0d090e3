"""OLARFDSSOM inside other ecosystems: optional adapters, imported on demand.

* :mod:`semmap.estimators.sklearn` -- a scikit-learn clusterer
  (``pip install 'semmap[sklearn]'``);
* :mod:`semmap.estimators.river` -- a river clusterer (``pip install 'semmap[river]'``).

Both wrap the one :class:`~semmap.OLARFDSSOM` (no second implementation) and
give its cluster ids: the same data in the same order gives the same clusters.
Importing this package imports neither library.
"""
from __future__ import annotations

import importlib


def require(module: str, extra: str):
    """Import ``module`` or fail with one line naming the extra that installs it."""
    try:
        return importlib.import_module(module)
    except ImportError:
        raise ImportError(f"this part of semmap needs {module.split('.')[0]}: pip install 'semmap[{extra}]'") from None
