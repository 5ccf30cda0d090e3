"""The clusterers compared with OLARFDSSOM, and the ranges their parameters are tuned over.

Every method is used through the protocol's interface of
:func:`semmap.experiments.train_condition`: ``partial_fit(X)`` once per
training sequence (its emitted object vectors, in order) and ``predict(X)``
on the nodes to score. river's clusterers learn one vector at a time
(``learn_one``, ``predict_one`` on ``{dimension: value}`` dicts);
scikit-learn's ``MiniBatchKMeans`` and ``Birch`` take each sequence as one
``partial_fit`` batch. Stochastic methods get a seed drawn from (seed,
condition, repetition), so every run is reproducible.

A range is ``(low, high, kind)``: ``"float"`` uniform, ``"log"`` uniform in
the logarithm, ``"int"`` an integer uniform over ``low..high``. DenStream's
``mu`` is sampled through the product ``beta * mu`` in (1, 5], since river
requires ``beta * mu > 1``.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from ...core.config import CONFIGS, LHS_RANGES
from ...estimators import require
from ..sampling import e_n_of, lhs_unit, scale

__all__ = ["Method", "METHODS", "BASELINES", "sample_params", "build"]


@dataclass(frozen=True)
class Method:
    """A clusterer of the comparison: its library, parameter ranges and constructor.

    Examples
    --------
    >>> method = METHODS["MiniBatchKMeans"]
    >>> method.library, sorted(method.ranges)[:1] != []
    ('scikit-learn', True)
    """

    name: str
    library: str                      # "semmap", "river" or "scikit-learn"
    ranges: dict                      # sampled name -> (low, high, kind)
    make: Callable[[dict, int], object]  # (parameters, seed) -> a fresh clusterer
    derive: Callable[[dict], dict] = staticmethod(lambda v: v)  # sampled values -> constructor parameters


class RiverStream:
    """A river clusterer behind ``partial_fit`` / ``predict`` on arrays."""

    def __init__(self, model):
        self.model = model

    def partial_fit(self, X):
        learn = self.model.learn_one
        for row in np.asarray(X).tolist():
            learn(dict(enumerate(row)))
        return self

    def predict(self, X):
        predict = self.model.predict_one
        return np.array([predict(dict(enumerate(row))) for row in np.asarray(X).tolist()], dtype=np.int64)


def _river(cls_name: str, seeded: bool = False):
    def make(params: dict, seed: int):
        cluster = require("river.cluster", "river")
        extra = {"seed": seed} if seeded else {}
        return RiverStream(getattr(cluster, cls_name)(**params, **extra))
    return make


def _sklearn(cls_name: str, seeded: bool = False):
    def make(params: dict, seed: int):
        cluster = require("sklearn.cluster", "sklearn")
        extra = {"random_state": seed} if seeded else {}
        return getattr(cluster, cls_name)(**params, **extra)
    return make


def _olarfdssom(params: dict, seed: int):
    from ...core.place_clustering import OLARFDSSOM

    return OLARFDSSOM.from_config(params)


def _olarfdssom_derive(v: dict) -> dict:
    # as `semmap search` samples it: e_n a fraction of the way from its minimum to e_b
    v = dict(v)
    v["e_n"] = e_n_of(v.pop("e_n_fraction"), v["e_b"])
    return v


def _denstream_derive(v: dict) -> dict:
    v = dict(v)
    v["mu"] = v.pop("beta_mu") / v["beta"]
    return v


_OLARFDSSOM_RANGES = {k: (*LHS_RANGES[k], "float") for k in ("a_t", "lp", "beta", "maxcomp", "e_b", "s", "c")}
_OLARFDSSOM_RANGES["e_n_fraction"] = (0.0, 1.0, "float")

METHODS: dict[str, Method] = {m.name: m for m in [
    Method("OLARFDSSOM", "semmap", _OLARFDSSOM_RANGES, _olarfdssom, _olarfdssom_derive),
    Method("DBSTREAM", "river", {
        "clustering_threshold": (0.05, 2.0, "log"), "fading_factor": (1e-4, 0.1, "log"),
        "cleanup_interval": (1.0, 100.0, "log"), "intersection_factor": (0.05, 0.9, "float"),
        "minimum_weight": (0.1, 5.0, "log")}, _river("DBSTREAM")),
    Method("DenStream", "river", {
        "decaying_factor": (0.01, 1.0, "log"), "beta": (0.2, 1.0, "float"), "beta_mu": (1.1, 5.0, "float"),
        "epsilon": (0.05, 2.0, "log"), "n_samples_init": (10, 200, "int"), "stream_speed": (10, 200, "int")},
        _river("DenStream"), _denstream_derive),
    Method("CluStream", "river", {
        "n_macro_clusters": (2, 25, "int"), "max_micro_clusters": (10, 100, "int"),
        "micro_cluster_r_factor": (1, 5, "int"), "time_window": (100, 2000, "int"), "time_gap": (10, 500, "int"),
        # its macro-clustering river KMeans
        "halflife": (0.05, 1.0, "float"), "mu": (0.0, 1.0, "float"), "sigma": (0.05, 1.0, "float")},
        _river("CluStream", seeded=True)),
    Method("STREAMKMeans", "river", {
        "chunk_size": (5, 100, "int"), "n_clusters": (2, 25, "int"), "halflife": (0.05, 1.0, "float"),
        "mu": (0.0, 1.0, "float"), "sigma": (0.05, 1.0, "float")}, _river("STREAMKMeans", seeded=True)),
    Method("MiniBatchKMeans", "scikit-learn", {
        "n_clusters": (2, 25, "int"), "reassignment_ratio": (1e-3, 0.1, "log")},
        _sklearn("MiniBatchKMeans", seeded=True)),
    Method("Birch", "scikit-learn", {
        "threshold": (0.05, 1.5, "log"), "branching_factor": (10, 100, "int"), "n_clusters": (2, 25, "int")},
        _sklearn("Birch")),
]}

#: The stock clusterers, in report order.
BASELINES = ("DBSTREAM", "DenStream", "CluStream", "STREAMKMeans", "MiniBatchKMeans", "Birch")


def sample_params(method: str, n: int, seed: int = 0) -> list[dict]:
    """``n`` constructor-parameter sets of ``method`` from a Latin Hypercube over its ranges.

    Examples
    --------
    >>> ps = sample_params("Birch", 3, seed=1)
    >>> [10 <= p["branching_factor"] <= 100 for p in ps]
    [True, True, True]
    """
    m = METHODS[method]
    names = list(m.ranges)
    rows = lhs_unit(n, len(names), seed)
    out = []
    for row in rows:
        v = {k: scale(u, *m.ranges[k]) for k, u in zip(names, row)}
        v = m.derive(v)
        if method == "OLARFDSSOM":
            v = {**CONFIGS["A"].olarfdssom, **v}
        out.append(v)
    return out


def build(method: str, params: dict, seed: int):
    """A fresh clusterer of ``method`` with ``params`` (``seed`` for stochastic methods).

    Examples
    --------
    >>> import numpy as np
    >>> from semmap import CONFIGS
    >>> model = build("OLARFDSSOM", CONFIGS["A"].olarfdssom, seed=0)
    >>> _ = model.partial_fit(np.array([[0.0, 1.0], [1.0, 0.0]]))
    >>> model.predict(np.array([[0.0, 1.0]])).shape
    (1,)
    """
    return METHODS[method].make(dict(params), int(seed))
