"""The published evaluation on COLD-semCTG (docs/method.md, section 7), as reusable functions.

* :func:`topology` -- the 18 maps: nodes, edges, edge-length outliers;
* :func:`comparison` -- config B, train on sequence 1 then 2, score sequence 2
  (the protocol of Constante et al. 2013);
* :func:`all_data` -- config A, 6 train/test conditions x R repetitions, each
  repetition shuffling the training order; mean (std) of CE, accuracy and
  cluster count, and a test of Both/X against X/X;
* :func:`over_time` -- one shuffled order of all 18 sequences; each sequence
  scored right after its own training and again after all (no forgetting);
* :func:`naming` -- after training as in the all-data protocol, a person names
  ``k`` places per true category (k = 1, 2, 5) of the training environments; the
  share of test nodes whose name (the vote of :mod:`semmap.naming`) is their true
  category, beside the nearest-labelled-place baseline that uses the same labels
  without any clustering.

No wasted work: a SEMMAP map depends only on (sequence, a_t, e, s_t), so
:class:`MapCache` builds each map once per process and keeps the object vectors
it emitted; a repetition only replays those vectors into a fresh OLARFDSSOM,
which is exactly what streaming the sequence through :class:`SemanticMapper`
would do (tested in ``tests/test_experiments.py``).

Every repetition draws its order from its own ``numpy.random.SeedSequence``
spawned from (seed, condition, repetition), so results do not depend on how
many workers run them or in which order.
"""
from __future__ import annotations

import hashlib
from dataclasses import dataclass
from typing import Iterable, Sequence as Seq

import numpy as np

from .config import Config
from .datasets import Sequence, sequence_names
from .metrics import accuracy, clustering_error, clustering_error_all_dims, n_clusters, topology_stats
from .place_clustering import OLARFDSSOM
from .topological_map import TopologicalMap

__all__ = [
    "BuiltMap", "MapCache", "score", "train_condition", "all_data_run", "topology", "comparison", "all_data", "over_time",
    "naming_run", "naming", "ALL_DATA_CONDITIONS", "COMPARISON_PAIRS", "PUBLISHED_COMPARISON", "SIMILAR_TOLERANCE",
    "NAMING_K",
]

#: (train sub-datasets, test sub-dataset) of the all-data experiment, in report order.
ALL_DATA_CONDITIONS = (
    ("Both", "Freiburg"), ("Freiburg", "Freiburg"), ("Saarbrucken", "Freiburg"),
    ("Both", "Saarbrucken"), ("Saarbrucken", "Saarbrucken"), ("Freiburg", "Saarbrucken"),
)
#: The comparison pairs (cloudy run 1 of each path).
COMPARISON_PAIRS = {
    "Freiburg1/Freiburg2": ("freiburg_1_cloudy_1", "freiburg_2_cloudy_1"),
    "Freiburg1/Saarbrucken1": ("freiburg_1_cloudy_1", "saarbrucken_1_cloudy_1"),
    "Freiburg1/Saarbrucken2": ("freiburg_1_cloudy_1", "saarbrucken_2_cloudy_1"),
}
#: Accuracies published by Constante et al. (2013): SPMK, SPACT, both.
PUBLISHED_COMPARISON = {
    "Freiburg1/Freiburg2": {"SPMK": 0.7810, "SPACT": 0.6204, "SPMK+SPACT": 0.8267},
    "Freiburg1/Saarbrucken1": {"SPMK": 0.5019, "SPACT": 0.5765, "SPMK+SPACT": 0.6127},
    "Freiburg1/Saarbrucken2": {"SPMK": 0.5320, "SPACT": 0.5620, "SPMK+SPACT": 0.6089},
}
#: "Similar" in the over-time experiment: the end score is at most this much lower.
SIMILAR_TOLERANCE = 0.02
#: Labelled places per true category in the naming experiment.
NAMING_K = (1, 2, 5)


@dataclass(frozen=True)
class BuiltMap:
    """A SEMMAP map of one sequence and the object vectors it emitted, in order.

    Examples
    --------
    With the COLD-semCTG data (``docs/tutorials/reproduce.py`` runs these calls):

    >>> from semmap import get_config
    >>> from semmap.datasets import load_cold
    >>> cache = MapCache({s.name: s for s in load_cold()})  # doctest: +SKIP
    >>> built = cache.get("freiburg_1_cloudy_1", get_config("A").semmap)  # doctest: +SKIP
    >>> built.node_objects.shape, built.emitted.shape[0] >= built.centers.shape[0] - 1  # doctest: +SKIP
    ((33, 18), True)
    """

    name: str
    emitted: np.ndarray        # (transitions, n)
    node_objects: np.ndarray   # (K, n) final object vectors: what gets categorized
    centers: np.ndarray        # (K, 2)
    edges: np.ndarray          # (E, 2)


class MapCache:
    """Builds each (sequence, a_t, e, s_t) map once and keeps it.

    Examples
    --------
    >>> cache = MapCache({})
    >>> len(cache)
    0
    """

    def __init__(self, sequences: dict[str, Sequence]):
        self.sequences = sequences
        self._maps: dict[tuple, BuiltMap] = {}

    def __len__(self) -> int:
        return len(self._maps)

    def get(self, name: str, semmap_params: dict) -> BuiltMap:
        key = (name, semmap_params["a_t"], semmap_params["e"], semmap_params["s_t"],
               semmap_params.get("n_max"), semmap_params.get("distance", "squared"))
        built = self._maps.get(key)
        if built is None:
            seq = self.sequences[name]
            m = TopologicalMap(**semmap_params)
            emitted = m.learn_many(seq.positions, seq.objects)
            built = BuiltMap(name, emitted, m.objects_, m.centers_, m.edges_)
            self._maps[key] = built
        return built


def _train(cache: MapCache, cfg: Config, order: Iterable[str], model=None) -> OLARFDSSOM:
    som = OLARFDSSOM.from_config(cfg.olarfdssom) if model is None else model
    for name in order:
        emitted = cache.get(name, cfg.semmap).emitted
        if emitted.shape[0]:
            som.partial_fit(emitted)
    return som


def score(som: OLARFDSSOM, cache: MapCache, cfg: Config, names: Seq[str], threshold: float = 0.5) -> dict:
    """Categorize every node of ``names`` with ``som`` and score them together.

    ``som`` may be any clusterer with ``predict(X)``; without ``relevances_``
    and ``cluster_ids_`` (no subspaces) its CE counts every dimension as
    relevant. ``ce_all_dims`` always does, so that subspace and full-space
    clusterers can be compared like for like.

    Examples
    --------
    With the COLD-semCTG data (``docs/tutorials/reproduce.py`` runs these calls):

    >>> from semmap import get_config
    >>> from semmap.datasets import load_cold
    >>> cache = MapCache({s.name: s for s in load_cold()})  # doctest: +SKIP
    >>> som = train_condition(cache, get_config("A"), 0, 0, seed=0)  # doctest: +SKIP
    >>> sorted(score(som, cache, get_config("A"), ["freiburg_1_cloudy_1"]))  # doctest: +SKIP
    ['accuracy', 'ce', 'ce_all_dims', 'clusters', 'pred', 'true']
    """
    X = np.concatenate([cache.get(n, cfg.semmap).node_objects for n in names])
    true = np.concatenate([cache.sequences[n].node_categories for n in names])
    pred = np.asarray(som.predict(X))
    if hasattr(som, "relevances_") and hasattr(som, "cluster_ids_"):
        relevances = dict(zip(som.cluster_ids_.tolist(), som.relevances_))
        ce = clustering_error(true, pred, relevances=relevances, threshold=threshold)
    else:
        ce = clustering_error_all_dims(true, pred)
    return {
        "accuracy": float(accuracy(true, pred)),
        "ce": float(ce),
        "ce_all_dims": float(clustering_error_all_dims(true, pred)),
        "clusters": int(n_clusters(pred)),
        "pred": pred,
        "true": true,
    }


def _public(result: dict) -> dict:
    return {k: v for k, v in result.items() if k not in ("pred", "true")}


# ----------------------------------------------------------------------- topology
def topology(cache: MapCache, cfg: Config) -> dict:
    """Nodes and edges of every map, edge-length outliers (docs/method.md, section 4).

    Examples
    --------
    With the COLD-semCTG data (``docs/tutorials/reproduce.py`` runs these calls):

    >>> from semmap import get_config
    >>> from semmap.datasets import load_cold
    >>> cache = MapCache({s.name: s for s in load_cold()})  # doctest: +SKIP
    >>> res = topology(cache, get_config("A"))  # doctest: +SKIP
    >>> res["nodes"], res["edges"], res["outlier_edges"]  # doctest: +SKIP
    (695, 710, 0)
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
    With the COLD-semCTG data (``docs/tutorials/reproduce.py`` runs these calls):

    >>> from semmap import get_config
    >>> from semmap.datasets import load_cold
    >>> cache = MapCache({s.name: s for s in load_cold()})  # doctest: +SKIP
    >>> res = comparison(cache, get_config("B"))  # doctest: +SKIP
    >>> round(res["Freiburg1/Freiburg2"]["accuracy"], 4), res["Freiburg1/Freiburg2"]["published"]["SPMK"]  # doctest: +SKIP
    (0.6977, 0.781)
    """
    out = {}
    for key, (first, second) in COMPARISON_PAIRS.items():
        som = _train(cache, cfg, [first, second])
        res = _public(score(som, cache, cfg, [second]))
        res["published"] = PUBLISHED_COMPARISON[key]
        out[key] = res
    return out


# ------------------------------------------------------------------------ all data
def _rep_rng(seed: int, *keys: int) -> np.random.Generator:
    return np.random.default_rng(np.random.SeedSequence([int(seed), *map(int, keys)]))


def train_condition(cache: MapCache, cfg: Config, condition: int, repetition: int, seed: int,
                    model=None) -> OLARFDSSOM:
    """The place model of one repetition of one all-data condition: the training
    sequences in the repetition's own shuffled order.

    ``model`` replaces the OLARFDSSOM of ``cfg`` by another fresh clusterer with
    ``partial_fit(X)`` (one call per sequence, in order) and ``predict(X)``.

    Examples
    --------
    With the COLD-semCTG data (``docs/tutorials/reproduce.py`` runs these calls):

    >>> from semmap import get_config
    >>> from semmap.datasets import load_cold
    >>> cache = MapCache({s.name: s for s in load_cold()})  # doctest: +SKIP
    >>> ALL_DATA_CONDITIONS[0]
    ('Both', 'Freiburg')
    >>> som = train_condition(cache, get_config("A"), 0, 0, seed=0)  # doctest: +SKIP
    >>> som.n_clusters_ > 1  # doctest: +SKIP
    True
    """
    train, _ = ALL_DATA_CONDITIONS[condition]
    train_names = list(sequence_names(train))
    order = [train_names[i] for i in _rep_rng(seed, condition, repetition).permutation(len(train_names))]
    return _train(cache, cfg, order, model)


def all_data_run(cache: MapCache, cfg: Config, condition: int, repetition: int, seed: int, model=None) -> dict:
    """One repetition of one all-data condition (pure function of its arguments);
    ``model`` as in :func:`train_condition`.

    Examples
    --------
    With the COLD-semCTG data (``docs/tutorials/reproduce.py`` runs these calls):

    >>> from semmap import get_config
    >>> from semmap.datasets import load_cold
    >>> cache = MapCache({s.name: s for s in load_cold()})  # doctest: +SKIP
    >>> sorted(all_data_run(cache, get_config("A"), 0, 0, seed=0))  # doctest: +SKIP
    ['accuracy', 'ce', 'ce_all_dims', 'clusters']
    """
    som = train_condition(cache, cfg, condition, repetition, seed, model)
    return _public(score(som, cache, cfg, list(sequence_names(ALL_DATA_CONDITIONS[condition][1]))))


def _mean_std(x: np.ndarray) -> tuple[float, float]:
    """Mean and sample standard deviation; exactly (x[0], 0) for a constant sample, whose
    computed mean may differ from x[0] in the last bit (scipy then warns of precision loss)."""
    if np.all(x == x[0]):
        return float(x[0]), 0.0
    return float(x.mean()), float(x.std(ddof=1))


def _stat_tests(a: np.ndarray, b: np.ndarray) -> dict:
    from ._stats import mann_whitney_u, welch_t  # scipy.stats' formulas, without its 0.5 s import

    if np.all(a == a[0]) and np.all(b == b[0]):
        return {"mannwhitney_p": 1.0 if a[0] == b[0] else 0.0, "welch_t_p": 1.0 if a[0] == b[0] else 0.0}
    u, u_p = mann_whitney_u(a, b)
    # Welch's t-test from the samples' statistics: one sample may be constant (all its
    # repetitions scored the same), which the test allows (its variance is 0)
    t, t_p = welch_t(*_mean_std(a), a.size, *_mean_std(b), b.size)
    return {"mannwhitney_u": u, "mannwhitney_p": u_p, "welch_t": t, "welch_t_p": t_p}


def all_data(cache: MapCache, cfg: Config, repetitions: int = 30, seed: int = 0, progress=None) -> dict:
    """The all-data experiment: every condition x ``repetitions`` (docs/method.md, section 7).

    Examples
    --------
    With the COLD-semCTG data (``docs/tutorials/reproduce.py`` runs these calls):

    >>> from semmap import get_config
    >>> from semmap.datasets import load_cold
    >>> cache = MapCache({s.name: s for s in load_cold()})  # doctest: +SKIP
    >>> res = all_data(cache, get_config("A"), repetitions=30, seed=0)  # doctest: +SKIP
    >>> round(res["Both/Freiburg"]["ce_mean"], 3), res["Both/Freiburg"]["categories"]  # doctest: +SKIP
    (0.603, 11)
    """
    out = {}
    raw = {}
    for ci, (train, test) in enumerate(ALL_DATA_CONDITIONS):
        runs = []
        for r in range(repetitions):
            runs.append(all_data_run(cache, cfg, ci, r, seed))
            if progress is not None:
                progress.update(1)
        ce = np.array([x["ce"] for x in runs])
        acc = np.array([x["accuracy"] for x in runs])
        cl = np.array([x["clusters"] for x in runs], dtype=float)
        train_cats = np.unique(np.concatenate([cache.sequences[n].node_categories for n in sequence_names(train)]))
        key = f"{train}/{test}"
        raw[key] = (ce, acc)
        out[key] = {
            "ce_mean": float(ce.mean()), "ce_std": float(ce.std(ddof=1)) if repetitions > 1 else 0.0,
            "accuracy_mean": float(acc.mean()), "accuracy_std": float(acc.std(ddof=1)) if repetitions > 1 else 0.0,
            "clusters_mean": float(cl.mean()), "clusters_std": float(cl.std(ddof=1)) if repetitions > 1 else 0.0,
            "categories": int(train_cats.size), "repetitions": int(repetitions),
        }
    tests = {}
    for site in ("Freiburg", "Saarbrucken"):
        both, own = raw[f"Both/{site}"], raw[f"{site}/{site}"]
        if repetitions > 1:
            tests[f"Both/{site} vs {site}/{site}"] = {"ce": _stat_tests(both[0], own[0]),
                                                       "accuracy": _stat_tests(both[1], own[1])}
    out["tests"] = tests
    return out


# -------------------------------------------------------------------------- naming
def _nodes(cache: MapCache, cfg: Config, names: Seq[str]) -> tuple[np.ndarray, np.ndarray]:
    return (np.concatenate([cache.get(n, cfg.semmap).node_objects for n in names]),
            np.concatenate([cache.sequences[n].node_categories for n in names]))


def naming_run(cache: MapCache, cfg: Config, condition: int, repetition: int, seed: int,
               ks: Seq[int] = NAMING_K) -> dict:
    """One repetition of one all-data condition, named by a person: for each k,
    ``k`` places per true category drawn at random from the nodes of the training
    environments are labelled with their category (as ``SemanticMapper.label_place``
    would: anchored at the node's object vector, in the order drawn); each test node
    takes the name of its cluster (the vote of :func:`semmap.naming.vote`; none if no
    label falls in that cluster). Also the baseline without clustering: each test node
    takes the text of the nearest labelled place in object space (Euclidean).

    Examples
    --------
    With the COLD-semCTG data (``semmap reproduce naming`` runs these calls):

    >>> from semmap import get_config
    >>> from semmap.datasets import load_cold
    >>> cache = MapCache({s.name: s for s in load_cold()})  # doctest: +SKIP
    >>> run = naming_run(cache, get_config("A"), 0, 0, seed=0, ks=(1,))  # doctest: +SKIP
    >>> 0.0 <= run["k=1"]["rate"] <= 1.0  # doctest: +SKIP
    True
    """
    from .naming import vote

    train, test = ALL_DATA_CONDITIONS[condition]
    som = train_condition(cache, cfg, condition, repetition, seed)
    X_train, y_train = _nodes(cache, cfg, list(sequence_names(train)))
    X_test, y_test = _nodes(cache, cfg, list(sequence_names(test)))
    found = som.predict(X_test)
    truth = np.array([str(c) for c in y_test.tolist()], dtype=object)
    rng = _rep_rng(seed, 1000 + condition, repetition)
    out = {"accuracy": float(accuracy(y_test, found)), "test_nodes": int(y_test.size)}
    for k in ks:
        chosen = np.concatenate([rng.choice(np.flatnonzero(y_train == c), size=min(k, int(np.sum(y_train == c))),
                                            replace=False) for c in np.unique(y_train)])
        chosen = chosen[rng.permutation(chosen.size)]  # the order the person gives them in
        texts = [str(c) for c in y_train[chosen].tolist()]
        names = vote(som.predict(X_train[chosen]).tolist(), texts)
        named = np.array([names.get(c) for c in found.tolist()], dtype=object)
        d2 = ((X_test[:, None, :] - X_train[chosen][None, :, :]) ** 2).sum(axis=2)
        nearest = np.array(texts, dtype=object)[np.argmin(d2, axis=1)]
        out[f"k={k}"] = {"rate": float(np.mean(named == truth)), "unnamed": int(sum(n is None for n in named)),
                         "baseline_rate": float(np.mean(nearest == truth)), "labels": int(chosen.size),
                         "named_clusters": len(names)}
    return out


def naming(cache: MapCache, cfg: Config, repetitions: int = 30, seed: int = 0, ks: Seq[int] = NAMING_K,
           progress=None) -> dict:
    """The naming experiment over every all-data condition x ``repetitions``: mean
    (std) of the naming rate, of the baseline's rate and of the unnamed test nodes
    per k, next to the all-data accuracy of the same models.

    Examples
    --------
    With the COLD-semCTG data (``semmap reproduce naming`` runs these calls):

    >>> from semmap import get_config
    >>> from semmap.datasets import load_cold
    >>> cache = MapCache({s.name: s for s in load_cold()})  # doctest: +SKIP
    >>> res = naming(cache, get_config("A"), repetitions=2, ks=(1,))  # doctest: +SKIP
    >>> sorted(res) == [f"{train}/{test}" for train, test in ALL_DATA_CONDITIONS]  # doctest: +SKIP
    True
    """
    sd = (lambda a: float(np.std(a, ddof=1)) if repetitions > 1 else 0.0)
    out = {}
    for ci, (train, test) in enumerate(ALL_DATA_CONDITIONS):
        runs = []
        for r in range(repetitions):
            runs.append(naming_run(cache, cfg, ci, r, seed, ks))
            if progress is not None:
                progress.update(1)
        acc = np.array([x["accuracy"] for x in runs])
        row = {"accuracy_mean": float(acc.mean()), "accuracy_std": sd(acc), "test_nodes": runs[0]["test_nodes"],
               "repetitions": int(repetitions)}
        for k in ks:
            rate = np.array([x[f"k={k}"]["rate"] for x in runs])
            base = np.array([x[f"k={k}"]["baseline_rate"] for x in runs])
            unnamed = np.array([x[f"k={k}"]["unnamed"] for x in runs], dtype=float)
            row[f"k={k}"] = {"rate_mean": float(rate.mean()), "rate_std": sd(rate),
                             "baseline_mean": float(base.mean()), "baseline_std": sd(base),
                             "unnamed_mean": float(unnamed.mean()), "unnamed_std": sd(unnamed),
                             "labels": runs[0][f"k={k}"]["labels"],
                             "baseline_wins": int(np.sum(base > rate))}
        out[f"{train}/{test}"] = row
    return out


# ----------------------------------------------------------------------- over time
def over_time(cache: MapCache, cfg: Config, seed: int = 0) -> dict:
    """Score each sequence right after its training and after all 18 (docs/method.md, section 7).

    Examples
    --------
    With the COLD-semCTG data (``docs/tutorials/reproduce.py`` runs these calls):

    >>> from semmap import get_config
    >>> from semmap.datasets import load_cold
    >>> cache = MapCache({s.name: s for s in load_cold()})  # doctest: +SKIP
    >>> res = over_time(cache, get_config("A"), seed=0)  # doctest: +SKIP
    >>> len(res["sequences"]), round(res["ce_similar_or_better"], 2)  # doctest: +SKIP
    (18, 0.94)
    """
    names = list(sequence_names("Both"))
    order = [names[i] for i in _rep_rng(seed, 99).permutation(len(names))]
    som = OLARFDSSOM.from_config(cfg.olarfdssom)
    own = {}
    for name in order:
        emitted = cache.get(name, cfg.semmap).emitted
        if emitted.shape[0]:
            som.partial_fit(emitted)
        own[name] = _public(score(som, cache, cfg, [name]))
    rows = []
    for name in order:
        end = _public(score(som, cache, cfg, [name]))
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


def data_checksums(data_dir) -> dict:
    """SHA-256 of every data file used (for results.json)."""
    from pathlib import Path

    root = Path(data_dir)
    out = {}
    for sub in ("paths", "vertices"):
        for f in sorted((root / sub).glob("*")):
            out[f"{sub}/{f.name}"] = hashlib.sha256(f.read_bytes()).hexdigest()
    return out

