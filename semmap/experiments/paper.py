"""The published evaluation on COLD-semCTG (docs/method.md, section 7), as reusable functions.

* :func:`topology` -- the 18 maps: nodes, edges, edge-length outliers;
* :func:`comparison` -- config B, train on sequence 1 then 2, score sequence 2
  (the protocol of Constante et al. 2013);
* :func:`all_data` -- config A, 6 train/test conditions x R repetitions, each
  repetition shuffling the training order; mean (std) of CE, accuracy and
  cluster count, and a test of Both/X against X/X;
* :func:`over_time` -- one shuffled order of all 18 sequences; each sequence
  scored right after its own training and again after all (no forgetting).

The naming experiment (a person names a few places, semmap names the rest) is
:mod:`semmap.experiments.naming`.

What they share (conditions, orders, the node-stream cache, scoring) is
:mod:`semmap.experiments.protocol`.
"""
from __future__ import annotations


import numpy as np

from ..core.config import Config
from ..core.metrics import topology_stats
from ..core.place_clustering import OLARFDSSOM
from ..io.cold import sequence_names
from .protocol import (
    ALL_DATA_CONDITIONS,
    COMPARISON_PAIRS,
    PUBLISHED_COMPARISON,
    SIMILAR_TOLERANCE,
    BuiltMap,
    MapCache,
    public,
    repetition_rng,
    score,
    train_categories,
    train_condition,
)
from .protocol import train as train_model
from .statistics import stat_tests, summarize

__all__ = [
    "BuiltMap", "MapCache", "score", "train_condition", "all_data_run", "topology", "comparison", "all_data", "over_time",
    "ALL_DATA_CONDITIONS", "COMPARISON_PAIRS", "PUBLISHED_COMPARISON", "SIMILAR_TOLERANCE",
]


# ----------------------------------------------------------------------- topology
def topology(cache: MapCache, cfg: Config) -> dict:
    """Nodes and edges of every map, edge-length outliers (docs/method.md, section 4).

    Examples
    --------
    On ``cold-like``, a small simulated stand-in for the COLD-semCTG data (:func:`semmap.sim.cold_like`;
    give your data folder instead), as ``docs/tutorials/reproduce.py`` runs these calls:

    >>> from semmap import get_config
    >>> from semmap.io.cold import load_cold
    >>> cache = MapCache({s.name: s for s in load_cold("cold-like")})
    >>> res = topology(cache, get_config("A"))
    >>> res["nodes"], res["edges"], res["outlier_edges"]
    (1425, 1488, 0)

    On the COLD-semCTG data: ``(695, 710, 0)``, the published maps (docs/fidelity.md).
    """
    per = {}
    for name in cache.sequences:
        built = cache.get(name, cfg.semmap)
        stats = topology_stats(built.centers, built.edges)
        per[name] = {"nodes": int(stats["n_nodes"]), "edges": int(stats["n_edges"]),
                     "median_edge_length": float(stats["median_edge_length"]),
                     "max_edge_length": float(stats["max_edge_length"]),
                     "outlier_edges": int(stats["n_outlier_edges"])}
    return {
        "nodes": sum(v["nodes"] for v in per.values()),
        "edges": sum(v["edges"] for v in per.values()),
        "outlier_edges": sum(v["outlier_edges"] for v in per.values()),
        "per_sequence": per,
    }


# ---------------------------------------------------------------------- comparison
def comparison(cache: MapCache, cfg: Config) -> dict:
    """Train on sequence 1 then sequence 2 (unlabelled), categorize sequence 2.

    Examples
    --------
    On ``cold-like``, a small simulated stand-in for the COLD-semCTG data (:func:`semmap.sim.cold_like`;
    give your data folder instead), as ``docs/tutorials/reproduce.py`` runs these calls:

    >>> from semmap import get_config
    >>> from semmap.io.cold import load_cold
    >>> cache = MapCache({s.name: s for s in load_cold("cold-like")})
    >>> res = comparison(cache, get_config("B"))
    >>> round(res["Freiburg1/Freiburg2"]["accuracy"], 4), res["Freiburg1/Freiburg2"]["published"]["SPMK"]
    (0.7432, 0.781)

    On the COLD-semCTG data: ``(0.6977, 0.781)`` (docs/fidelity.md, tests/test_reproduction.py).
    """
    out = {}
    for key, (first, second) in COMPARISON_PAIRS.items():
        som = train_model(cache, cfg, [first, second])
        res = public(score(som, cache, cfg, [second]))
        res["published"] = PUBLISHED_COMPARISON[key]
        out[key] = res
    return out


# ------------------------------------------------------------------------ all data
def all_data_run(cache: MapCache, cfg: Config, condition: int, repetition: int, seed: int, model=None) -> dict:
    """One repetition of one all-data condition (pure function of its arguments);
    ``model`` as in :func:`train_condition`.

    Examples
    --------
    On ``cold-like``, a small simulated stand-in for the COLD-semCTG data (:func:`semmap.sim.cold_like`;
    give your data folder instead), as ``docs/tutorials/reproduce.py`` runs these calls:

    >>> from semmap import get_config
    >>> from semmap.io.cold import load_cold
    >>> cache = MapCache({s.name: s for s in load_cold("cold-like")})
    >>> sorted(all_data_run(cache, get_config("A"), 0, 0, seed=0))
    ['accuracy', 'ce', 'ce_all_dims', 'clusters']
    """
    som = train_condition(cache, cfg, condition, repetition, seed, model)
    return public(score(som, cache, cfg, list(sequence_names(ALL_DATA_CONDITIONS[condition][1]))))


def all_data(cache: MapCache, cfg: Config, repetitions: int = 30, seed: int = 0, progress=None) -> dict:
    """The all-data experiment: every condition x ``repetitions`` (docs/method.md, section 7).

    Examples
    --------
    On ``cold-like``, a small simulated stand-in for the COLD-semCTG data (:func:`semmap.sim.cold_like`;
    give your data folder instead), as ``docs/tutorials/reproduce.py`` runs these calls:

    >>> from semmap import get_config
    >>> from semmap.io.cold import load_cold
    >>> cache = MapCache({s.name: s for s in load_cold("cold-like")})
    >>> res = all_data(cache, get_config("A"), repetitions=30, seed=0)
    >>> round(res["Both/Freiburg"]["ce_mean"], 3), res["Both/Freiburg"]["categories"]
    (0.544, 8)

    On the COLD-semCTG data: ``(0.603, 11)`` (docs/fidelity.md, tests/test_reproduction.py).
    """
    out = {}
    raw = {}
    for ci, (train, test) in enumerate(ALL_DATA_CONDITIONS):
        runs = []
        for r in range(repetitions):
            runs.append(all_data_run(cache, cfg, ci, r, seed))
            if progress is not None:
                progress.update(1)
        key = f"{train}/{test}"
        raw[key] = (np.array([x["ce"] for x in runs]), np.array([x["accuracy"] for x in runs]))
        out[key] = {**summarize(runs, ("ce", "accuracy", "clusters")),
                    "categories": train_categories(cache, ci), "repetitions": int(repetitions)}
    tests = {}
    for site in ("Freiburg", "Saarbrucken"):
        both, own = raw[f"Both/{site}"], raw[f"{site}/{site}"]
        if repetitions > 1:
            tests[f"Both/{site} vs {site}/{site}"] = {"ce": stat_tests(both[0], own[0]),
                                                       "accuracy": stat_tests(both[1], own[1])}
    out["tests"] = tests
    return out


# ----------------------------------------------------------------------- over time
def over_time(cache: MapCache, cfg: Config, seed: int = 0) -> dict:
    """Score each sequence right after its training and after all 18 (docs/method.md, section 7).

    Examples
    --------
    On ``cold-like``, a small simulated stand-in for the COLD-semCTG data (:func:`semmap.sim.cold_like`;
    give your data folder instead), as ``docs/tutorials/reproduce.py`` runs these calls:

    >>> from semmap import get_config
    >>> from semmap.io.cold import load_cold
    >>> cache = MapCache({s.name: s for s in load_cold("cold-like")})
    >>> res = over_time(cache, get_config("A"), seed=0)
    >>> len(res["sequences"]), round(res["ce_similar_or_better"], 2)
    (18, 0.83)

    On the COLD-semCTG data: ``(18, 0.94)`` (docs/fidelity.md, tests/test_reproduction.py).
    """
    names = list(sequence_names("Both"))
    order = [names[i] for i in repetition_rng(seed, 99).permutation(len(names))]
    som = OLARFDSSOM.from_config(cfg.olarfdssom)
    own = {}
    for name in order:
        emitted = cache.get(name, cfg.semmap).emitted
        if emitted.shape[0]:
            som.partial_fit(emitted)
        own[name] = public(score(som, cache, cfg, [name]))
    rows = []
    for name in order:
        end = public(score(som, cache, cfg, [name]))
        rows.append({"name": name, "ce_after_own": own[name]["ce"], "ce_after_all": end["ce"],
                     "accuracy_after_own": own[name]["accuracy"], "accuracy_after_all": end["accuracy"]})
    n = len(rows)
    share = lambda k: sum(r[f"{k}_after_all"] >= r[f"{k}_after_own"] - SIMILAR_TOLERANCE for r in rows) / n
    better = lambda k: sum(r[f"{k}_after_all"] >= r[f"{k}_after_own"] for r in rows) / n
    return {
        "order": order, "sequences": rows, "similar_tolerance": SIMILAR_TOLERANCE,
        "ce_similar_or_better": share("ce"), "accuracy_similar_or_better": share("accuracy"),
        "ce_better_or_equal": better("ce"), "accuracy_better_or_equal": better("accuracy"),
    }
