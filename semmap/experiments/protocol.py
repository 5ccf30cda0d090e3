"""What every experiment on COLD-semCTG shares: conditions, training orders, seeds, node streams and scores.

No wasted work: a SEMMAP map depends only on (sequence, a_t, e, s_t), so
:class:`MapCache` builds each map once per process and keeps the object vectors
it emitted; a repetition only replays those vectors into a fresh OLARFDSSOM,
which is exactly what streaming the sequence through :class:`~semmap.SemanticMapper`
would do (tested in ``tests/test_experiments.py``).

Every repetition draws its order from its own ``numpy.random.SeedSequence``
spawned from (seed, condition, repetition) (:func:`repetition_rng`), so results
do not depend on how many workers run them or in which order.
"""
from __future__ import annotations

import hashlib
from dataclasses import dataclass
from pathlib import Path
from typing import Iterable
from typing import Sequence as Seq

import numpy as np

from ..core.config import Config
from ..core.metrics import accuracy, clustering_error, clustering_error_all_dims, n_clusters
from ..core.place_clustering import OLARFDSSOM
from ..core.topological_map import TopologicalMap
from ..io.cold import Sequence, sequence_names

__all__ = [
    "ALL_DATA_CONDITIONS", "COMPARISON_PAIRS", "PUBLISHED_COMPARISON", "SIMILAR_TOLERANCE", "TUNING_CONDITIONS",
    "condition_key", "condition_order", "repetition_rng", "training_order", "BuiltMap", "MapCache",
    "train_condition", "score", "score_labels", "relevances_of", "draw_labels",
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
#: test site -> the all-data condition whose training sequences choose whatever is tuned
#: for tests on that site (the other site's sequences, trained on and scored): the
#: baselines' parameters and the categorizer research both tune there only.
TUNING_CONDITIONS = {"Freiburg": 4, "Saarbrucken": 1}


def condition_key(condition: int) -> str:
    """``"train/test"`` of an all-data condition (the key of results.json).

    Examples
    --------
    >>> condition_key(0)
    'Both/Freiburg'
    """
    return "/".join(ALL_DATA_CONDITIONS[condition])


def condition_order(keys) -> list[str]:
    """The condition keys among ``keys`` in report order (results.json sorts its keys).

    Examples
    --------
    >>> condition_order(["Freiburg/Freiburg", "Both/Freiburg"])
    ['Both/Freiburg', 'Freiburg/Freiburg']
    """
    keys = set(keys)
    return [key for key in map(condition_key, range(len(ALL_DATA_CONDITIONS))) if key in keys]


def repetition_rng(seed: int, *keys: int) -> np.random.Generator:
    """The random stream of one repetition: a ``SeedSequence`` spawned from ``seed`` and ``keys``.

    Examples
    --------
    >>> int(repetition_rng(0, 1, 2).integers(10)) == int(repetition_rng(0, 1, 2).integers(10))
    True
    """
    return np.random.default_rng(np.random.SeedSequence([int(seed), *map(int, keys)]))


def training_order(condition: int, repetition: int, seed: int) -> list[str]:
    """The training sequences of one repetition of one all-data condition, in their shuffled order.

    Examples
    --------
    >>> order = training_order(0, 0, seed=0)  # Both/Freiburg: all 18 sequences, shuffled
    >>> len(order), order == training_order(0, 0, seed=0)
    (18, True)
    """
    names = list(sequence_names(ALL_DATA_CONDITIONS[condition][0]))
    return [names[i] for i in repetition_rng(seed, condition, repetition).permutation(len(names))]


@dataclass(frozen=True)
class BuiltMap:
    """A SEMMAP map of one sequence and the object vectors it emitted, in order.

    Examples
    --------
    On ``cold-like``, a small simulated stand-in for the COLD-semCTG data (:func:`semmap.sim.cold_like`;
    give your data folder instead), as ``docs/tutorials/reproduce.py`` runs these calls:

    >>> from semmap import get_config
    >>> from semmap.io.cold import load_cold
    >>> cache = MapCache({s.name: s for s in load_cold("cold-like")})
    >>> built = cache.get("freiburg_1_cloudy_1", get_config("A").semmap)
    >>> built.node_objects.shape, built.emitted.shape[0] >= built.centers.shape[0] - 1
    ((81, 18), True)

    On the COLD-semCTG data, ``((33, 18), True)``: the 33 nodes of the published map.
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


def train(cache: MapCache, cfg: Config, order: Iterable[str], model=None) -> OLARFDSSOM:
    """A fresh OLARFDSSOM of ``cfg`` (or ``model``, any clusterer with ``partial_fit``)
    trained on the emitted vectors of the sequences of ``order``, one call per sequence."""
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
    On ``cold-like``, a small simulated stand-in for the COLD-semCTG data (:func:`semmap.sim.cold_like`;
    give your data folder instead), as ``docs/tutorials/reproduce.py`` runs these calls:

    >>> from semmap import get_config
    >>> from semmap.io.cold import load_cold
    >>> cache = MapCache({s.name: s for s in load_cold("cold-like")})
    >>> som = train_condition(cache, get_config("A"), 0, 0, seed=0)
    >>> sorted(score(som, cache, get_config("A"), ["freiburg_1_cloudy_1"]))
    ['accuracy', 'ce', 'ce_all_dims', 'clusters', 'pred', 'true']
    """
    X = np.concatenate([cache.get(n, cfg.semmap).node_objects for n in names])
    true = np.concatenate([cache.sequences[n].node_categories for n in names])
    return score_labels(true, np.asarray(som.predict(X)), relevances_of(som), threshold)


def relevances_of(som) -> dict | None:
    """Cluster id -> relevance vector of a subspace clusterer (``relevances_`` and
    ``cluster_ids_``), or None for one without subspaces (every dimension relevant).

    Examples
    --------
    >>> relevances_of(object()) is None
    True
    """
    if hasattr(som, "relevances_") and hasattr(som, "cluster_ids_"):
        return dict(zip(som.cluster_ids_.tolist(), som.relevances_))
    return None


def score_labels(true: np.ndarray, pred: np.ndarray, relevances: dict | None = None, threshold: float = 0.5) -> dict:
    """:func:`score` of categories ``pred`` already found for nodes of true categories
    ``true``; ``relevances`` (cluster id -> relevance vector) as a subspace clusterer's,
    or None: every dimension relevant.

    Examples
    --------
    >>> r = score_labels(np.array([0, 0, 1, 1]), np.array([5, 5, 7, 5]))
    >>> r["accuracy"], r["clusters"]
    (0.75, 2)
    """
    pred = np.asarray(pred)
    if relevances is not None:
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


def public(result: dict) -> dict:
    """A result of :func:`score` without its per-node arrays (what results.json keeps)."""
    return {k: v for k, v in result.items() if k not in ("pred", "true")}


def train_condition(cache: MapCache, cfg: Config, condition: int, repetition: int, seed: int,
                    model=None) -> OLARFDSSOM:
    """The place model of one repetition of one all-data condition: the training
    sequences in the repetition's own shuffled order.

    ``model`` replaces the OLARFDSSOM of ``cfg`` by another fresh clusterer with
    ``partial_fit(X)`` (one call per sequence, in order) and ``predict(X)``.

    Examples
    --------
    On ``cold-like``, a small simulated stand-in for the COLD-semCTG data (:func:`semmap.sim.cold_like`;
    give your data folder instead), as ``docs/tutorials/reproduce.py`` runs these calls:

    >>> from semmap import get_config
    >>> from semmap.io.cold import load_cold
    >>> cache = MapCache({s.name: s for s in load_cold("cold-like")})
    >>> ALL_DATA_CONDITIONS[0]
    ('Both', 'Freiburg')
    >>> som = train_condition(cache, get_config("A"), 0, 0, seed=0)
    >>> som.n_clusters_ > 1
    True
    """
    return train(cache, cfg, training_order(condition, repetition, seed), model)


#: a spawn key of the label draws, apart from the training orders' streams
_LABEL_STREAM = 1218


def draw_labels(cache: MapCache, cfg: Config, condition: int, repetition: int, seed: int, k: int):
    """``k`` places per true category of the training environments (all of a
    category's places when it has fewer), in a random naming order, as
    (sequence, node) pairs and their categories.

    Examples
    --------
    On ``cold-like``, a small simulated stand-in for the COLD-semCTG data (:func:`semmap.sim.cold_like`;
    give your data folder instead), as ``semmap reproduce categorizer`` and ``semmap reproduce naming``
    run these calls:

    >>> from semmap import get_config
    >>> from semmap.io.cold import load_cold
    >>> cache = MapCache({s.name: s for s in load_cold("cold-like")})
    >>> places, categories = draw_labels(cache, get_config("A"), 0, 0, seed=0, k=1)
    >>> len(places), categories.tolist()
    (8, [4, 3, 1, 7, 6, 0, 5, 2])
    >>> places[0]
    ('saarbrucken_4_cloudy_3', 43)

    On the COLD-semCTG data: 11 places, one per true category of the training environments.
    """
    rng = np.random.default_rng(np.random.SeedSequence([int(seed), condition, repetition, _LABEL_STREAM, k]))
    places, cats = [], []
    for name in sequence_names(ALL_DATA_CONDITIONS[condition][0]):
        truth = cache.sequences[name].node_categories
        places += [(name, j) for j in range(truth.shape[0])]
        cats.append(truth)
    cats = np.concatenate(cats)
    chosen = []
    for c in np.unique(cats):
        members = np.flatnonzero(cats == c)
        chosen += sorted(rng.choice(members, size=min(k, members.size), replace=False).tolist())
    chosen = [chosen[i] for i in rng.permutation(len(chosen))]  # the order a person names them in (ties: the latest)
    return [places[i] for i in chosen], cats[np.array(chosen)]


def node_vectors(cache: MapCache, cfg: Config, names: Seq[str]) -> tuple[np.ndarray, np.ndarray]:
    """The object vectors of every node of the sequences ``names`` and their true categories."""
    return (np.concatenate([cache.get(n, cfg.semmap).node_objects for n in names]),
            np.concatenate([cache.sequences[n].node_categories for n in names]))


def train_categories(cache: MapCache, condition: int) -> int:
    """How many true categories the nodes of a condition's training sequences have."""
    names = sequence_names(ALL_DATA_CONDITIONS[condition][0])
    return int(np.unique(np.concatenate([cache.sequences[n].node_categories for n in names])).size)


def data_checksums(data_dir) -> dict:
    """SHA-256 of every data file used (for results.json)."""
    root = Path(data_dir)
    out = {}
    for sub in ("paths", "vertices"):
        for f in sorted((root / sub).glob("*")):
            out[f"{sub}/{f.name}"] = hashlib.sha256(f.read_bytes()).hexdigest()
    return out

