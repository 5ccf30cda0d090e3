"""OLARFDSSOM as a river clusterer (``pip install 'semmap[river]'``).

:class:`OLARFDSSOMClusterer` is a thin adapter over :class:`semmap.OLARFDSSOM`
with river's interface: ``learn_one(x)`` and ``predict_one(x)`` on feature
dicts. The features are those of the first dict learned, in its order; a
feature missing from a later dict counts as 0 (river's sparse convention), a
feature never seen before raises :class:`semmap.InputError` (OLARFDSSOM's
dimension is fixed once it has learned). Cluster numbers are OLARFDSSOM's
cluster ids, the same as :class:`semmap.OLARFDSSOM` and the scikit-learn
adapter give on the same data.

Examples
--------
>>> from semmap.estimators.river import OLARFDSSOMClusterer
>>> model = OLARFDSSOMClusterer(a_t=0.9)
>>> for x in [{"desk": 0.0, "sink": 1.0}, {"desk": 1.0, "sink": 0.0}]:
...     model.learn_one(x)
>>> model.predict_one({"desk": 0.9, "sink": 0.1}), model.n_clusters
(1, 2)
"""
from __future__ import annotations

import numpy as np

from . import require

require("river", "river")

from river import base  # noqa: E402

from ..core.config import CONFIGS  # noqa: E402
from ..core.place_clustering import OLARFDSSOM  # noqa: E402
from ..exceptions import InputError  # noqa: E402

__all__ = ["OLARFDSSOMClusterer"]

_A = CONFIGS["A"].olarfdssom


class OLARFDSSOMClusterer(base.Clusterer):
    """On-line subspace clustering (OLARFDSSOM) with river's interface.

    Parameters
    ----------
    a_t, lp, beta, maxcomp, e_b, e_n, s, c, n_max, epsilon
        Those of :class:`semmap.OLARFDSSOM`; the defaults are the published
        configuration A.

    Attributes
    ----------
    model
        The wrapped :class:`semmap.OLARFDSSOM` (``None`` before learning).
    features
        The feature names, in the order of the first dict learned.

    Examples
    --------
    >>> model = OLARFDSSOMClusterer(a_t=0.9)
    >>> for x in ({"stove": 0.9, "desk": 0.0}, {"stove": 0.0, "desk": 0.8}, {"stove": 0.85, "desk": 0.0}):
    ...     model.learn_one(x)
    >>> model.predict_one({"stove": 0.9, "desk": 0.05}) == model.predict_one({"stove": 0.8, "desk": 0.0})
    True
    """

    def __init__(self, a_t: float = _A["a_t"], lp: float = _A["lp"], beta: float = _A["beta"],
                 maxcomp: float = _A["maxcomp"], e_b: float = _A["e_b"], e_n: float = _A["e_n"],
                 s: float = _A["s"], c: float = _A["c"], n_max: int = 10000, epsilon: float = 1e-7):
        self.a_t = a_t
        self.lp = lp
        self.beta = beta
        self.maxcomp = maxcomp
        self.e_b = e_b
        self.e_n = e_n
        self.s = s
        self.c = c
        self.n_max = n_max
        self.epsilon = epsilon
        self.model: OLARFDSSOM | None = None
        self.features: tuple | None = None

    @classmethod
    def _unit_test_params(cls):
        yield {}
        yield {"a_t": 0.9, "lp": 0.05, "maxcomp": 50}

    def _vector(self, x: dict) -> np.ndarray:
        unknown = [k for k in x if k not in self._index]
        if unknown:
            raise InputError(f"x: feature(s) {unknown[:5]} not among the {len(self.features)} learned first")
        v = np.zeros(len(self.features))
        for k, value in x.items():
            v[self._index[k]] = value
        return v

    def learn_one(self, x: dict) -> None:
        if self.model is None:
            if not x:
                raise InputError("x: no features")
            model = OLARFDSSOM(self.a_t, self.lp, self.beta, self.maxcomp, self.e_b, self.e_n, self.s, self.c,
                               self.n_max, self.epsilon)
            features = tuple(x)
            model.learn_one(np.array([x[k] for k in features], dtype=float))  # bad input changes nothing
            self.model, self.features = model, features
            self._index = {k: i for i, k in enumerate(features)}
            return
        self.model.learn_one(self._vector(x))

    def predict_one(self, x: dict) -> int:
        """The cluster id of ``x``; 0 (the id the first cluster gets) before any learning."""
        if self.model is None:
            return 0
        return self.model.predict_one(self._vector(x))

    @property
    def n_clusters(self) -> int:
        return 0 if self.model is None else self.model.n_clusters_

    @property
    def centers(self) -> dict:
        """Center of every cluster, by id, as feature dicts."""
        if self.model is None:
            return {}
        return {int(i): dict(zip(self.features, row.tolist()))
                for i, row in zip(self.model.cluster_ids_, self.model.centers_)}
