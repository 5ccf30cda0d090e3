"""The research loop of place categorizers (``semmap reproduce categorizer``; docs/categorizer.md).

A candidate categorizer is measured exactly like the paper's method in the
all-data protocol of :mod:`semmap.experiments`: the same SEMMAP node streams of
configuration A, the same 30 seeded training orders per condition, the same
measures (:mod:`semmap.metrics`), and the naming experiment: after training,
``k`` places per true category drawn at random from the training environments
are named with their true category, and every test node gets a name (or none);
the share of test nodes named right is reported (a node without a name counts
as wrong). Three ways of naming are compared on the same labels:

* ``paper``: OLARFDSSOM, a cluster named by the majority of the labels whose
  place falls in it (ties: the most recent), a node named by its cluster;
* ``nearest_named``: no clustering, each test node takes the name of the
  nearest labelled place in object space (squared Euclidean distance);
* ``semmap``: the candidate categorizer with the naming rule its screening
  picked (:class:`NamingRule`, :func:`screen`), e.g. the nearest labelled
  place with a label of another category counting farther, distances taken
  between object vectors blended with their map neighbours'.

Every rule is also reported for every categorizer (``cluster_naming_k``,
``nearest_in_cluster_k``: the nearest label of the node's category, else the
nearest; ``unnamed_k``: share left without a name by the cluster rule).

Nothing about a candidate sees a reported test sequence: as for the
baselines, everything used on the conditions tested on Freiburg (which ideas
go on, the naming rule, the parameters) is chosen on Saarbrucken/Saarbrucken
(train on the Saarbrucken sequences and score them), and everything used on
those tested on Saarbrucken on Freiburg/Freiburg (:data:`TUNING_CONDITIONS`):
first :func:`screen` (every idea at fixed parameters), then :func:`tune` (the
grid the screening left).
"""
from __future__ import annotations

import itertools
from dataclasses import asdict, dataclass

import numpy as np

from .categorizers import (MapContext, blend_neighbours, nearest_named_place, neighbour_vote, smooth_path,
                           zero_vectors)
from .config import Config
from .datasets import sequence_names
from .exceptions import InputError
from .experiments import ALL_DATA_CONDITIONS, MapCache, _rep_rng, _stat_tests
from .metrics import accuracy, clustering_error, clustering_error_all_dims, n_clusters
from .naming import vote
from .place_clustering import OLARFDSSOM

__all__ = ["TUNING_CONDITIONS", "GRID", "NAMING_K", "Candidate", "NamingRule", "training_order", "draw_labels",
           "run_condition", "name_places", "elongation", "roc_auc", "screen", "screen_steps",
           "screening_tables", "geometry_check", "tune", "categorizer_experiment", "nearest_label"]

#: test site -> the all-data condition whose training sequences choose the parameters used there
TUNING_CONDITIONS = {"Freiburg": 4, "Saarbrucken": 1}
#: a fixed tuning grid of the ``mapcontext`` categorizer, used by :func:`tune` when no
#: screening gives the grids: path context ``alpha`` x map vote (``self_weight``,
#: ``hops``, ``decay``; ``self_weight`` None: no vote). ``categorizer_experiment``
#: tunes on the grids its screening leaves instead.
GRID = {"alpha": (0.0, 0.25, 0.5, 1.0),
        "vote": ((None, 1, 1.0), (0.5, 1, 1.0), (1.5, 1, 1.0), (0.5, 2, 0.5), (0.5, 2, 0.75), (0.5, 3, 0.5),
                 (0.5, 3, 0.75))}
#: named places per true category in the naming experiment
NAMING_K = (1, 2, 5)
#: a spawn key of the label draws, apart from the training orders' streams
_LABEL_STREAM = 1218


def training_order(condition: int, repetition: int, seed: int) -> list[str]:
    """The training sequences of one repetition, in the order of :func:`semmap.experiments.train_condition`.

    Examples
    --------
    >>> order = training_order(0, 0, seed=0)  # Both/Freiburg: all 18 sequences, shuffled
    >>> len(order), order == training_order(0, 0, seed=0)
    (18, True)
    """
    names = list(sequence_names(ALL_DATA_CONDITIONS[condition][0]))
    return [names[i] for i in _rep_rng(seed, condition, repetition).permutation(len(names))]


@dataclass(frozen=True)
class Candidate:
    """A categorizer and a naming rule under study in the research loop.

    ``context`` is the categorizer (None: the paper's OLARFDSSOM, exactly); the
    other fields are ideas screened around it (:func:`screen`) that
    :class:`~semmap.categorizers.MapContext` does not carry, so a winner among
    them would have to be added there before it could ship:

    * ``scaling``: ``"raw"``, ``"l2"`` (unit length), ``"max"`` (largest entry 1)
      or ``"sqrt"`` (entry by entry) applied to every vector learned and predicted;
    * ``learn_zero``: False leaves all-zero object vectors out of learning;
    * ``smooth``: a node's vector is blended with its map neighbours' mean before
      predicting, ``(x_i + s mean_j x_j) / (1 + s)``;
    * ``similarity``: each vote of the map vote weighted by ``1 / (1 + ||x_i - x_j||^2)``;
    * ``rounds``: the map vote applied this many times;
    * ``corridor``: with the context's ``zero_weight``, a place with no object
      keeps its own weight where its stretch of map is elongated
      (:func:`elongation` below this value: corridor-like), and only elsewhere
      lets its neighbours decide;
    * ``quiet``: the weight of a neighbour's vote when that neighbour saw no object;
    * ``confidence``: every vote (a node's own too) weighted by the voter's
      winning OLARFDSSOM activation (docs/method.md, equation (9)), so that
      places their cluster fits badly count less;
    * ``naming``: the :class:`NamingRule` of ``naming_k`` (None: the cluster rule
      for the paper's method, the default rule otherwise).

    Examples
    --------
    >>> Candidate(MapContext(self_weight=0.5, hops=3, decay=0.75), scaling="sqrt").scaling
    'sqrt'
    """

    context: MapContext | None = None
    scaling: str = "raw"
    learn_zero: bool = True
    smooth: float = 0.0
    similarity: bool = False
    rounds: int = 1
    corridor: float = 0.0
    quiet: float = 1.0
    confidence: bool = False
    naming: "NamingRule | None" = None


@dataclass(frozen=True)
class NamingRule:
    """How test places get names from a few labelled places (module docstring).

    ``rule``: ``"cluster"`` (the majority of the labels in the place's
    category), ``"cluster_else_nearest"`` (the same, else the nearest label),
    ``"cluster_else_center"`` (else the label nearest the category's OLARFDSSOM
    center), ``"nearest"`` (the nearest label, no categories),
    ``"nearest_in_category"`` (the nearest label of the place's category, else
    the nearest label), ``"map_in_category"`` (the labelled place of the same
    category fewest map edges away in the same environment, else as
    ``nearest_in_category``), ``"category_penalty"`` (the nearest label, a label
    of another category counting ``penalty`` farther: between ``"nearest"`` at 0
    and ``"nearest_in_category"`` for a large penalty) or ``"propagation"``
    (label propagation, Zhou et al. 2004, over map edges and each place's
    ``neighbours`` nearest places in object space, those of its own category
    only with ``by_category``; ``alpha`` weighs the neighbours against the labels).
    ``distance``: ``"sqeuclidean"``, ``"manhattan"``, ``"cosine"``, ``"sqrt"``
    (squared Euclidean between square roots), ``"l1norm"`` (between vectors
    scaled to sum 1), ``"relevance"`` (squared Euclidean weighted by the
    relevances of the place's OLARFDSSOM cluster) or ``"mean_relevance"``
    (by the mean relevances of all clusters). ``name_vote``: the names are
    then voted over the map (own weight 0.5, one hop). ``zero``: places that saw
    no object take the majority name of their category's labels
    (``"category"``) or their map neighbours' names (``"map"``: a 3-hop vote,
    decay 0.75, with no weight of their own). ``context``: the distances
    compare each place's vector blended with its map neighbours' mean
    (:func:`blend_neighbours` with this weight), so that places that saw
    nothing are told apart by what was seen around them.

    Examples
    --------
    >>> NamingRule("nearest_in_category").distance
    'sqeuclidean'
    """

    rule: str = "nearest_in_category"
    distance: str = "sqeuclidean"
    name_vote: bool = False
    zero: str | None = None
    penalty: float = 1.0      # category_penalty: added to the distance of a label of another category
    alpha: float = 0.9        # propagation: the weight of the neighbours against the labels
    neighbours: int = 8       # propagation: object-space neighbours of each place
    by_category: bool = False  # propagation: those neighbours only among the places of its category
    context: float = 0.0      # every place's vector blended with its map neighbours' for the distances


#: the naming rule of a candidate categorizer (``naming_k``) unless it names another
DEFAULT_NAMING = NamingRule("nearest_in_category")
#: the paper's naming: a cluster named by the majority of its labels
CLUSTER_NAMING = NamingRule("cluster")


def _candidate(context) -> Candidate:
    return context if isinstance(context, Candidate) else Candidate(context=context)


def _scale(X: np.ndarray, scaling: str) -> np.ndarray:
    X = np.asarray(X, dtype=np.float64)
    if scaling == "raw":
        return X
    if scaling == "sqrt":
        return np.sqrt(np.maximum(X, 0.0))
    norm = np.linalg.norm(X, axis=1) if scaling == "l2" else X.max(axis=1) if scaling == "max" else None
    if norm is None:
        raise InputError(f"scaling {scaling!r}: expected raw, l2, max or sqrt")
    return np.divide(X, norm[:, None], out=np.zeros_like(X), where=norm[:, None] > 0)  # zero stays zero


def _train(cache: MapCache, cfg: Config, order, context) -> OLARFDSSOM:
    cand = _candidate(context)
    som = OLARFDSSOM.from_config(cfg.olarfdssom)
    for name in order:
        emitted = cache.get(name, cfg.semmap).emitted
        if cand.context is not None:  # each sequence is a new environment: its path starts afresh
            emitted = smooth_path(emitted, cand.context.alpha)
        if cand.scaling != "raw":
            emitted = _scale(emitted, cand.scaling)
        if not cand.learn_zero:
            emitted = emitted[~zero_vectors(emitted)]
        if emitted.shape[0]:
            som.partial_fit(emitted)
    return som


def _categorize(som: OLARFDSSOM, built, context) -> np.ndarray:
    cand = _candidate(context)
    X = _scale(built.node_objects, cand.scaling)
    if cand.smooth > 0:
        X = blend_neighbours(X, built.edges, cand.smooth)
    pred = som.predict(X)
    ctx = cand.context
    if ctx is not None and ctx.self_weight is not None:
        own = pair = None
        if ctx.zero_weight is not None:  # as categorizers.map_vote, with the corridor gate
            quiet = zero_vectors(built.node_objects)
            if cand.corridor > 0:  # a place with no object in an elongated stretch keeps its own weight
                quiet &= elongation(built.centers, built.edges) >= cand.corridor
            own = np.where(quiet, float(ctx.zero_weight), float(ctx.self_weight))
        if cand.similarity:
            pair = 1.0 / (1.0 + ((built.node_objects[:, None, :] - built.node_objects[None, :, :]) ** 2).sum(-1))
        if cand.confidence:
            fit = _winning_activation(som, X)
            own = (np.full(fit.shape, float(ctx.self_weight)) if own is None else own) * fit
            pair = (np.ones((fit.size, fit.size)) if pair is None else pair) * fit[None, :]
        if cand.quiet != 1.0:  # a neighbour with no evidence of its own speaks softer
            n = built.node_objects.shape[0]
            pair = (np.ones((n, n)) if pair is None else pair) * np.where(zero_vectors(built.node_objects),
                                                                          cand.quiet, 1.0)[None, :]
        for _ in range(cand.rounds):
            pred = neighbour_vote(pred, built.edges, ctx.self_weight, ctx.hops, ctx.decay, own=own, pair_weights=pair)
    return pred


def _winning_activation(som: OLARFDSSOM, X: np.ndarray) -> np.ndarray:
    """Each row's activation of its winning OLARFDSSOM node, ac_s of docs/method.md (9)-(10)."""
    W, C = som.relevances_, som.centers_
    S = W.sum(axis=1)
    D = np.sqrt(np.einsum("ki,nki->nk", W, (X[:, None, :] - C[None, :, :]) ** 2))
    return (S[None, :] / (S[None, :] + D + som.get_params()["epsilon"])).max(axis=1)


def elongation(centers: np.ndarray, edges: np.ndarray, hops: int = 2) -> np.ndarray:
    """How round each node's stretch of map is: the ratio of the smaller to the
    larger variance of the positions of the nodes within ``hops`` edges (0: a
    straight line, as in a corridor; 1: a round blob; 1 with fewer than 3 nodes).

    Examples
    --------
    >>> line = np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0], [3.0, 0.0]])
    >>> elongation(line, np.array([[0, 1], [1, 2], [2, 3]])).round(3).tolist()
    [0.0, 0.0, 0.0, 0.0]
    """
    from scipy.sparse import csr_matrix
    from scipy.sparse.csgraph import shortest_path

    n = centers.shape[0]
    if n == 0:
        return np.zeros(0)
    e = np.asarray(edges, dtype=np.int64).reshape(-1, 2)
    near = shortest_path(csr_matrix((np.ones(e.shape[0]), (e[:, 0], e[:, 1])), shape=(n, n)), directed=False,
                         unweighted=True) <= hops
    out = np.ones(n)
    for i in range(n):
        P = centers[near[i]]
        if P.shape[0] >= 3:
            ev = np.linalg.eigvalsh(np.cov(P.T))
            out[i] = ev[0] / ev[1] if ev[1] > 0 else 1.0
    return out


def draw_labels(cache: MapCache, cfg: Config, condition: int, repetition: int, seed: int, k: int):
    """``k`` places per true category of the training environments (all of a
    category's places when it has fewer), in a random naming order, as
    (sequence, node) pairs and their categories.

    Examples
    --------
    With the COLD-semCTG data (``semmap reproduce categorizer`` runs these calls):

    >>> from semmap import get_config
    >>> from semmap.datasets import load_cold
    >>> cache = MapCache({s.name: s for s in load_cold()})  # doctest: +SKIP
    >>> places, categories = draw_labels(cache, get_config("A"), 0, 0, seed=0, k=1)  # doctest: +SKIP
    >>> len(places) == len(set(categories.tolist()))  # doctest: +SKIP
    True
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


def run_condition(cache: MapCache, cfg: Config, condition: int, repetition: int, seed: int,
                  context: MapContext | None, ks=NAMING_K) -> dict:
    """One repetition of one condition with one categorizer (None: the paper's
    OLARFDSSOM): accuracy, 1 - CE and clusters on the test nodes, and for every
    ``k`` the share of test nodes named right by each naming rule.

    Examples
    --------
    With the COLD-semCTG data (``semmap reproduce categorizer`` runs these calls):

    >>> from semmap import get_config
    >>> from semmap.categorizers import get_categorizer
    >>> from semmap.datasets import load_cold
    >>> cache = MapCache({s.name: s for s in load_cold()})  # doctest: +SKIP
    >>> run = run_condition(cache, get_config("A"), 0, 0, 0, get_categorizer("mapcontext"))  # doctest: +SKIP
    >>> 0 <= run["accuracy"] <= 1 and 0 <= run["naming_k1"] <= 1  # doctest: +SKIP
    True
    """
    cand = _candidate(context)
    som = _train(cache, cfg, training_order(condition, repetition, seed), cand)
    test = list(sequence_names(ALL_DATA_CONDITIONS[condition][1]))
    categories = {}  # sequence -> categories of its nodes (test and labelled ones)
    needed = set(test) | set(sequence_names(ALL_DATA_CONDITIONS[condition][0]))
    for name in sorted(needed):
        categories[name] = _categorize(som, cache.get(name, cfg.semmap), cand)
    true = np.concatenate([cache.sequences[n].node_categories for n in test])
    pred = np.concatenate([categories[n] for n in test])
    relevances = dict(zip(som.cluster_ids_.tolist(), som.relevances_))
    out = {"accuracy": float(accuracy(true, pred)),
           "ce": float(clustering_error(true, pred, relevances=relevances, threshold=0.5)),
           "ce_all_dims": float(clustering_error_all_dims(true, pred)),
           "clusters": int(n_clusters(pred))}
    rule = cand.naming or (CLUSTER_NAMING if cand.context is None else DEFAULT_NAMING)
    for k in ks:
        places, cats = draw_labels(cache, cfg, condition, repetition, seed, k)
        ctx = _NamingContext(cache, cfg, som, categories, test, places, cats)
        for key, r in (("cluster_naming", CLUSTER_NAMING), ("nearest_in_cluster", DEFAULT_NAMING),
                       ("nearest", NamingRule("nearest"))):
            out[f"{key}_k{k}"] = float(np.mean(name_places(r, ctx) == true))
        out[f"unnamed_k{k}"] = float(np.mean(name_places(CLUSTER_NAMING, ctx) == -1))
        # the naming rule of each categorizer: the paper's names clusters; mapcontext
        # names a place by the nearest labelled place of its category (module docstring)
        out[f"naming_k{k}"] = float(np.mean(name_places(rule, ctx) == true))
    return out


class _NamingContext:
    """What the naming rules see in one repetition: the test places (their
    vectors, categories and maps), the labelled places and the place model."""

    def __init__(self, cache, cfg, som, categories, test, places, cats):
        self.cache, self.cfg, self.som, self.categories, self.test = cache, cfg, som, categories, test
        self.places, self.cats = places, cats
        self.X = np.concatenate([cache.get(n, cfg.semmap).node_objects for n in test])
        self.pred = np.concatenate([categories[n] for n in test])
        self.anchors = np.stack([cache.get(n, cfg.semmap).node_objects[j] for n, j in places])
        self.label_categories = np.array([categories[n][j] for n, j in places])
        self.offsets = np.cumsum([0] + [categories[n].shape[0] for n in test])

    def built(self, name):
        return self.cache.get(name, self.cfg.semmap)

    def with_context(self, weight: float) -> "_NamingContext":
        """The same, with every vector blended with its map neighbours' (the rule's ``context``)."""
        if weight == 0:
            return self
        import copy

        out = copy.copy(self)
        blended = {n: blend_neighbours(self.built(n).node_objects, self.built(n).edges, weight)
                   for n in dict.fromkeys(self.test + [n for n, _ in self.places])}
        out.X = np.concatenate([blended[n] for n in self.test])
        out.anchors = np.stack([blended[n][j] for n, j in self.places])
        out.blended = blended
        return out


def _distances(X: np.ndarray, A: np.ndarray, distance: str, weights: np.ndarray | None = None) -> np.ndarray:
    """Distance of every row of X to every anchor (rows of A)."""
    if distance in ("sqrt", "l1norm"):
        if distance == "sqrt":
            X, A = np.sqrt(X), np.sqrt(A)
        else:
            X, A = (M / np.maximum(M.sum(axis=1, keepdims=True), 1e-12) for M in (X, A))
        distance = "sqeuclidean"
    diff = X[:, None, :] - A[None, :, :]
    if distance == "sqeuclidean":
        return (diff ** 2).sum(axis=-1)
    if distance == "manhattan":
        return np.abs(diff).sum(axis=-1)
    if distance in ("relevance", "mean_relevance"):
        return (weights[:, None, :] * diff ** 2).sum(axis=-1)
    if distance == "cosine":
        nx, na = np.linalg.norm(X, axis=1), np.linalg.norm(A, axis=1)
        sim = np.divide(X @ A.T, nx[:, None] * na[None, :], out=np.zeros((X.shape[0], A.shape[0])),
                        where=(nx[:, None] * na[None, :]) > 0)
        return 1.0 - sim
    raise InputError(f"distance {distance!r}: expected sqeuclidean, manhattan, cosine, sqrt, l1norm, relevance "
                     "or mean_relevance")


def _latest_min(D: np.ndarray) -> np.ndarray:
    """Column of each row's smallest entry; ties go to the latest label."""
    return D.shape[1] - 1 - np.argmin(D[:, ::-1], axis=1)


def _node_weights(ctx: _NamingContext, distance: str) -> np.ndarray | None:
    if distance == "mean_relevance":
        return np.repeat(ctx.som.relevances_.mean(axis=0)[None], ctx.X.shape[0], axis=0)
    if distance == "relevance":  # the relevances of each place's own OLARFDSSOM cluster
        row = {int(c): i for i, c in enumerate(ctx.som.cluster_ids_)}
        own = ctx.som.predict(ctx.X)
        return ctx.som.relevances_[[row[int(c)] for c in own]]
    return None


def name_places(rule: NamingRule, ctx: _NamingContext) -> np.ndarray:
    """The name (a true category; -1: none) of every test place under ``rule``.

    Examples
    --------
    With the COLD-semCTG data, as :func:`run_condition` calls it:

    >>> from semmap import get_config
    >>> from semmap.datasets import load_cold
    >>> cache = MapCache({s.name: s for s in load_cold()})  # doctest: +SKIP
    >>> run_condition(cache, get_config("A"), 1, 0, 0, Candidate(MapContext(), naming=NamingRule("nearest")),
    ...               ks=(1,))["naming_k1"] <= 1  # doctest: +SKIP
    True
    """
    zero = zero_vectors(ctx.X)  # what the place itself saw, whatever the distances compare
    ctx = ctx.with_context(rule.context)
    X, pred, cats, labels = ctx.X, ctx.pred, ctx.cats, ctx.label_categories
    if rule.rule == "propagation":
        names = _propagate(ctx, rule.alpha, rule.neighbours, rule.by_category)
    elif rule.rule.startswith("cluster"):
        by_cluster = vote(labels, cats)
        names = np.array([by_cluster.get(int(c), -1) for c in pred])
        missing = names == -1
        if rule.rule == "cluster_else_nearest" and missing.any():
            names[missing] = cats[_latest_min(_distances(X[missing], ctx.anchors, rule.distance,
                                                         _rows(_node_weights(ctx, rule.distance), missing)))]
        elif rule.rule == "cluster_else_center" and missing.any():
            row = {int(c): i for i, c in enumerate(ctx.som.cluster_ids_)}
            centers = ctx.som.centers_[[row[int(c)] for c in pred[missing]]]
            names[missing] = cats[_latest_min(_distances(centers, ctx.anchors, "sqeuclidean"))]
        elif rule.rule not in ("cluster", "cluster_else_nearest", "cluster_else_center"):
            raise InputError(f"naming rule {rule.rule!r}: unknown")
    elif rule.rule in ("nearest", "nearest_in_category", "map_in_category", "category_penalty"):
        D = _distances(X, ctx.anchors, rule.distance, _node_weights(ctx, rule.distance))
        overall = _latest_min(D)
        if rule.rule == "nearest":
            names = cats[overall]
        elif rule.rule == "category_penalty":
            names = cats[nearest_named_place(D, pred, labels, rule.penalty)]
        else:
            same = labels[None, :] == pred[:, None]
            if rule.rule == "map_in_category":
                # the map distance first (labels elsewhere: infinitely far), then the object distance
                D = _map_hops(ctx) * (1.0 + D.max()) + D
            inside = _latest_min(np.where(same, D, np.inf))
            names = cats[np.where(same.any(axis=1), inside, overall)]
    else:
        raise InputError(f"naming rule {rule.rule!r}: unknown")
    if rule.zero is not None or rule.name_vote:
        names = _names_over_map(rule, ctx, names, zero)
    return names


def _rows(weights, mask):
    return None if weights is None else weights[mask]


def _map_hops(ctx: _NamingContext) -> np.ndarray:
    """Map edges between every test place and every labelled place (a large
    number when the label is in another environment or out of reach)."""
    from scipy.sparse import csr_matrix
    from scipy.sparse.csgraph import shortest_path

    far = 1e6
    H = np.full((ctx.X.shape[0], len(ctx.places)), far)
    for i, name in enumerate(ctx.test):
        cols = [c for c, (n, _) in enumerate(ctx.places) if n == name]
        if not cols:
            continue
        built = ctx.built(name)
        n = built.node_objects.shape[0]
        e = built.edges
        graph = csr_matrix((np.ones(e.shape[0]), (e[:, 0], e[:, 1])), shape=(n, n))
        hops = shortest_path(graph, directed=False, unweighted=True)
        for c in cols:
            H[ctx.offsets[i]:ctx.offsets[i + 1], c] = np.minimum(hops[:, ctx.places[c][1]], far)
    return H


def _names_over_map(rule: NamingRule, ctx: _NamingContext, names: np.ndarray, zero: np.ndarray) -> np.ndarray:
    """The names' map vote (``name_vote``) and the names of places that saw no object (``zero``)."""
    names = names.copy()
    if rule.zero == "category":
        by_cluster = vote(ctx.label_categories, ctx.cats)
        majority = np.array([by_cluster.get(int(c), -1) for c in ctx.pred])
        use = zero & (majority != -1)
        names[use] = majority[use]
    for i, name in enumerate(ctx.test):
        part = slice(ctx.offsets[i], ctx.offsets[i + 1])
        edges = ctx.built(name).edges
        if rule.zero == "map":
            own = np.where(zero[part], 0.0, 1.0)
            voted = neighbour_vote(names[part], edges, 1.0, 3, 0.75, own=own)
            names[part] = np.where(zero[part], voted, names[part])
        if rule.name_vote:
            names[part] = neighbour_vote(names[part], edges, 0.5)
    return names


def _propagate(ctx: _NamingContext, alpha: float = 0.9, neighbours: int = 8, by_category: bool = False) -> np.ndarray:
    """Label propagation (Zhou et al. 2004) over the test and labelled places:
    map edges plus each place's ``neighbours`` nearest places in object space."""
    names = list(dict.fromkeys(ctx.test + [n for n, _ in ctx.places]))
    blocks = [ctx.built(n) for n in names]
    offsets = dict(zip(names, np.cumsum([0] + [b.node_objects.shape[0] for b in blocks])))
    blended = getattr(ctx, "blended", None)
    X = np.concatenate([b.node_objects if blended is None else blended[n] for n, b in zip(names, blocks)])
    n = X.shape[0]
    W = np.zeros((n, n))
    for name, b in zip(names, blocks):
        e = b.edges + offsets[name]
        W[e[:, 0], e[:, 1]] = W[e[:, 1], e[:, 0]] = 1.0
    D = ((X[:, None, :] - X[None, :, :]) ** 2).sum(-1)
    np.fill_diagonal(D, np.inf)
    if by_category:
        found = np.concatenate([ctx.categories[n] for n in names])
        D[found[:, None] != found[None, :]] = np.inf
    near = np.argsort(D, axis=1, kind="stable")[:, :neighbours]
    rows = np.repeat(np.arange(n), near.shape[1])
    keep = np.isfinite(D[rows, near.ravel()])
    W[rows[keep], near.ravel()[keep]] = 1.0
    W = np.maximum(W, W.T)
    d = W.sum(axis=1)
    inv = np.divide(1.0, np.sqrt(d), out=np.zeros(n), where=d > 0)
    S = inv[:, None] * W * inv[None, :]
    classes = np.unique(ctx.cats)
    Y = np.zeros((n, classes.size))
    for (name, j), c in zip(ctx.places, ctx.cats):
        Y[offsets[name] + j, np.searchsorted(classes, c)] = 1.0
    F = np.linalg.solve(np.eye(n) - alpha * S, Y)
    test_rows = np.concatenate([np.arange(offsets[t], offsets[t] + ctx.built(t).node_objects.shape[0])
                                for t in ctx.test])
    F = F[test_rows]
    return np.where(F.max(axis=1) > 0, classes[np.argmax(F, axis=1)], -1)


def nearest_label(X: np.ndarray, anchors: np.ndarray) -> np.ndarray:
    """Index of the nearest anchor (squared Euclidean distance) of every row of X;
    ties, frequent because many places have no object at all (zero vectors),
    go to the latest label, as in the names' majority rule.

    Examples
    --------
    >>> nearest_label(np.array([[0.0, 0.0], [1.0, 1.0]]), np.array([[0.0, 0.0], [0.9, 1.0], [0.0, 0.0]])).tolist()
    [2, 1]
    """
    return _latest_min(_distances(X, anchors, "sqeuclidean"))


def _runs(cache, cfg, condition, repetitions, seed, context, ks=NAMING_K) -> list[dict]:
    return [run_condition(cache, cfg, condition, r, seed, context, ks) for r in range(repetitions)]


def _summary(runs: list[dict], keys) -> dict:
    out = {}
    for key in keys:
        v = np.array([r[key] for r in runs], dtype=float)
        out[f"{key}_mean"] = float(v.mean())
        out[f"{key}_std"] = float(v.std(ddof=1)) if v.size > 1 else 0.0
    return out


# --------------------------------------------------------------------- screening
#: test site -> the tuning condition whose screening decides for it (the same as the tuning's)
def _tuning_name(site: str) -> str:
    return "/".join(ALL_DATA_CONDITIONS[TUNING_CONDITIONS[site]])


def _vote(w, h=1, d=1.0, **kw) -> MapContext:
    return MapContext(self_weight=w, hops=h, decay=d, **kw)


#: stage A of the screening: ideas on their own, against the paper's method
SCREEN_ALONE = (
    ("vote", "map vote, own weight 0.5", Candidate(_vote(0.5))),
    ("vote", "map vote, own weight 1.0", Candidate(_vote(1.0))),
    ("vote", "map vote, own weight 1.5", Candidate(_vote(1.5))),
    ("vote", "map vote over 2 hops, decay 0.25", Candidate(_vote(0.5, 2, 0.25))),
    ("vote", "map vote over 2 hops, decay 0.5", Candidate(_vote(0.5, 2, 0.5))),
    ("vote", "map vote over 2 hops, decay 0.75", Candidate(_vote(0.5, 2, 0.75))),
    ("vote", "map vote over 2 hops, decay 1", Candidate(_vote(0.5, 2, 1.0))),
    ("vote", "map vote over 3 hops, decay 0.5", Candidate(_vote(0.5, 3, 0.5))),
    ("vote", "map vote over 3 hops, decay 0.75", Candidate(_vote(0.5, 3, 0.75))),
    ("vote", "map vote over 3 hops, decay 1", Candidate(_vote(0.5, 3, 1.0))),
    ("vote", "map vote over 4 hops, decay 0.75", Candidate(_vote(0.5, 4, 0.75))),
    ("vote", "map vote over 5 hops, decay 0.75", Candidate(_vote(0.5, 5, 0.75))),
    ("vote", "map vote over 3 hops, decay 0.75, own weight 1.0", Candidate(_vote(1.0, 3, 0.75))),
    ("vote", "map vote over 3 hops, decay 0.75, own weight 0.25", Candidate(_vote(0.25, 3, 0.75))),
    ("path", "path context while learning, alpha 0.25", Candidate(MapContext(alpha=0.25, self_weight=None))),
    ("path", "path context while learning, alpha 0.5", Candidate(MapContext(alpha=0.5, self_weight=None))),
    ("path", "path context while learning, alpha 1", Candidate(MapContext(alpha=1.0, self_weight=None))),
    ("smooth", "node vectors smoothed over map neighbours, 0.5", Candidate(MapContext(self_weight=None), smooth=0.5)),
    ("smooth", "node vectors smoothed over map neighbours, 1", Candidate(MapContext(self_weight=None), smooth=1.0)),
    ("smooth", "node vectors smoothed over map neighbours, 2", Candidate(MapContext(self_weight=None), smooth=2.0)),
    ("zero", "zero object vectors not learned", Candidate(learn_zero=False)),
    ("scaling", "L2-normalized vectors", Candidate(scaling="l2")),
    ("scaling", "max-normalized vectors", Candidate(scaling="max")),
    ("scaling", "square-root vectors", Candidate(scaling="sqrt")),
)


def _with(vote: Candidate, **changes) -> Candidate:
    import dataclasses

    ctx = {k: changes.pop(k) for k in ("alpha", "zero_weight") if k in changes}
    return dataclasses.replace(vote, context=dataclasses.replace(vote.context, **ctx), **changes)


#: stage B: ideas added to the best map vote of stage A (per tuning condition), against it
SCREEN_ADDED = (
    ("path", "+ path context, alpha 0.25", dict(alpha=0.25)),
    ("path", "+ path context, alpha 0.5", dict(alpha=0.5)),
    ("path", "+ path context, alpha 1", dict(alpha=1.0)),
    ("vote", "+ a second round of the vote", dict(rounds=2)),
    ("vote", "+ votes weighted by object-vector similarity", dict(similarity=True)),
    ("smooth", "+ node vectors smoothed over map neighbours, 1", dict(smooth=1.0)),
    ("zero", "+ zero object vectors not learned", dict(learn_zero=False)),
    ("zero", "+ places with no object: own weight 0 (neighbours decide)", dict(zero_weight=0.0)),
    ("zero", "+ places with no object: own weight 0.1", dict(zero_weight=0.1)),
    ("zero", "+ neighbours with no object vote with weight 0.5", dict(quiet=0.5)),
    ("zero", "+ neighbours with no object vote with weight 0.25", dict(quiet=0.25)),
    ("vote", "+ every vote weighted by the voter's winning activation", dict(confidence=True)),
    ("geometry", "+ own weight 0 only off corridor-like stretches (elongation >= 0.05)",
     dict(zero_weight=0.0, corridor=0.05)),
    ("geometry", "+ own weight 0 only off corridor-like stretches (elongation >= 0.15)",
     dict(zero_weight=0.0, corridor=0.15)),
    ("scaling", "+ square-root vectors", dict(scaling="sqrt")),
    ("scaling", "+ L2-normalized vectors", dict(scaling="l2")),
)

#: stage C: naming rules, on the paper's clusters and on the categorizer stage B picks
SCREEN_NAMING = (
    ("paper", "cluster majority (the paper's rule)", CLUSTER_NAMING),
    ("paper", "cluster, else the nearest label", NamingRule("cluster_else_nearest")),
    ("paper", "nearest label within the category, else nearest", DEFAULT_NAMING),
    ("picked", "cluster majority (the paper's rule)", CLUSTER_NAMING),
    ("picked", "cluster, else the nearest label", NamingRule("cluster_else_nearest")),
    ("picked", "cluster, else the label nearest the cluster's center", NamingRule("cluster_else_center")),
    ("picked", "nearest-named (no categories)", NamingRule("nearest")),
    ("picked", "nearest-named + map vote on names", NamingRule("nearest", name_vote=True)),
    ("picked", "nearest label within the category, else nearest", DEFAULT_NAMING),
    ("picked", "the same + map vote on names", NamingRule(name_vote=True)),
    ("picked", "label propagation (map + 8-NN object graph)", NamingRule("propagation")),
    ("picked", "label propagation, alpha 0.5", NamingRule("propagation", alpha=0.5)),
    ("picked", "label propagation, alpha 0.99", NamingRule("propagation", alpha=0.99)),
    ("picked", "label propagation, 4-NN", NamingRule("propagation", neighbours=4)),
    ("picked", "label propagation, 16-NN", NamingRule("propagation", neighbours=16)),
    ("picked", "label propagation, 8-NN within the category", NamingRule("propagation", by_category=True)),
    ("picked", "label propagation, 8-NN within the category + map vote on names",
     NamingRule("propagation", by_category=True, name_vote=True)),
    ("picked", "label propagation + map vote on names", NamingRule("propagation", name_vote=True)),
    ("picked", "label propagation, 4-NN within the category + map vote on names",
     NamingRule("propagation", neighbours=4, by_category=True, name_vote=True)),
    ("picked", "label propagation, 16-NN within the category + map vote on names",
     NamingRule("propagation", neighbours=16, by_category=True, name_vote=True)),
    ("picked", "label propagation, alpha 0.5, 8-NN within the category + map vote on names",
     NamingRule("propagation", alpha=0.5, by_category=True, name_vote=True)),
    ("picked", "label propagation, alpha 0.99, 8-NN within the category + map vote on names",
     NamingRule("propagation", alpha=0.99, by_category=True, name_vote=True)),
    ("picked", "nearest label, another category's 0.25 farther", NamingRule("category_penalty", penalty=0.25)),
    ("picked", "nearest label, another category's 0.5 farther", NamingRule("category_penalty", penalty=0.5)),
    ("picked", "nearest label, another category's 1 farther", NamingRule("category_penalty", penalty=1.0)),
    ("picked", "nearest label, another category's 2 farther", NamingRule("category_penalty", penalty=2.0)),
    ("picked", "nearest label, another category's 0.5 farther + map vote on names",
     NamingRule("category_penalty", penalty=0.5, name_vote=True)),
    ("picked", "nearest-named; no object: the map neighbours' names", NamingRule("nearest", zero="map")),
    ("picked", "nearest-named, vectors with map context 0.5", NamingRule("nearest", context=0.5)),
    ("picked", "nearest-named, vectors with map context 1", NamingRule("nearest", context=1.0)),
    ("picked", "within the category, vectors with map context 0.5", NamingRule(context=0.5)),
    ("picked", "within the category, vectors with map context 1", NamingRule(context=1.0)),
    ("picked", "within the category, vectors with map context 2", NamingRule(context=2.0)),
    ("picked", "within the category, vectors with map context 1 + map vote on names",
     NamingRule(context=1.0, name_vote=True)),
    ("picked", "another category's 0.5 farther, vectors with map context 0.5",
     NamingRule("category_penalty", penalty=0.5, context=0.5)),
    ("picked", "another category's 0.5 farther, vectors with map context 1",
     NamingRule("category_penalty", penalty=0.5, context=1.0)),
    ("picked", "another category's 1 farther, vectors with map context 1",
     NamingRule("category_penalty", penalty=1.0, context=1.0)),
    ("picked", "another category's 0.5 farther, vectors with map context 0.5 + map vote on names",
     NamingRule("category_penalty", penalty=0.5, context=0.5, name_vote=True)),
    ("picked", "another category's 0.5 farther, vectors with map context 1 + map vote on names",
     NamingRule("category_penalty", penalty=0.5, context=1.0, name_vote=True)),
    ("picked", "another category's 0.5 farther, vectors with map context 2",
     NamingRule("category_penalty", penalty=0.5, context=2.0)),
    ("picked", "nearest-named, vectors with map context 0.5 + map vote on names",
     NamingRule("nearest", context=0.5, name_vote=True)),
    ("picked", "label propagation, 4-NN within the category + map vote, vectors with map context 0.5",
     NamingRule("propagation", neighbours=4, by_category=True, name_vote=True, context=0.5)),
    ("picked", "within the category, distance: Manhattan", NamingRule(distance="manhattan")),
    ("picked", "within the category, distance: cosine", NamingRule(distance="cosine")),
    ("picked", "within the category, distance: square roots", NamingRule(distance="sqrt")),
    ("picked", "within the category, distance: L1-normalized", NamingRule(distance="l1norm")),
    ("picked", "within the category, distance: the cluster's relevances", NamingRule(distance="relevance")),
    ("picked", "within the category, distance: mean relevances", NamingRule(distance="mean_relevance")),
    ("picked", "within the category, nearest by map path first", NamingRule("map_in_category")),
    ("picked", "within the category; no object: the category's majority name", NamingRule(zero="category")),
    ("picked", "within the category; no object: the map neighbours' names", NamingRule(zero="map")),
)


def _score(cache, cfg, condition, repetitions, seed, cand, ks=()) -> dict:
    keys = ("accuracy", "clusters", *[f"naming_k{k}" for k in ks])
    return _summary(_runs(cache, cfg, condition, repetitions, seed, cand, ks=ks), keys)


def _best(rows: list[dict], cats: int) -> dict:
    """The row with the best mean accuracy among those with no more clusters than categories."""
    ok = [r for r in rows if r["clusters_mean"] <= cats] or rows
    return max(ok, key=lambda r: round(r["accuracy_mean"], 12))  # ties: the first


def screen(cache: MapCache, cfg: Config, repetitions: int = 30, seed: int = 0, progress=None) -> dict:
    """Every idea of docs/categorizer.md at fixed parameters, on training data only.

    For each test site, the screening runs on its tuning condition
    (:data:`TUNING_CONDITIONS`: the other site's training sequences, trained on
    and scored), so nothing it decides for a site has seen that site's
    sequences. Three stages, each deciding per tuning condition:

    A. ideas on their own (:data:`SCREEN_ALONE`) against the paper's method;
       the best map vote (mean accuracy, no more clusters than categories) goes on;
    B. ideas added to that vote (:data:`SCREEN_ADDED`), against it; the best of
       the vote and these is the categorizer picked;
    C. naming rules (:data:`SCREEN_NAMING`, k = 1) on the paper's clusters and
       on the picked categorizer; the rule with the best share is picked.

    What goes on to the tuning grid of a site (:func:`tune`): the map votes
    better than the paper's method, and the path context and zero-vector
    weights better than the vote without them.

    Examples
    --------
    With the COLD-semCTG data (``semmap reproduce categorizer --screen`` runs these calls):

    >>> from semmap import get_config
    >>> from semmap.datasets import load_cold
    >>> cache = MapCache({s.name: s for s in load_cold()})  # doctest: +SKIP
    >>> res = screen(cache, get_config("A"), repetitions=1)  # doctest: +SKIP
    >>> sorted(res["picked"]["Freiburg"])  # doctest: +SKIP
    ['carried', 'categorizer', 'grid', 'naming', 'vote']
    """
    rows, picked = [], {}
    for site, condition in TUNING_CONDITIONS.items():
        cats = _categories(cache, condition)
        tick = (lambda: progress.update(1)) if progress is not None else (lambda: None)
        paper = {"stage": "A", "family": "paper", "idea": "the paper's OLARFDSSOM", "candidate": Candidate(),
                 **_score(cache, cfg, condition, repetitions, seed, Candidate(), ks=(1,))}
        tick()
        stage_a = []
        for family, idea, cand in SCREEN_ALONE:
            stage_a.append({"stage": "A", "family": family, "idea": idea, "candidate": cand,
                            **_score(cache, cfg, condition, repetitions, seed, cand)})
            tick()
        votes = [r for r in stage_a if r["family"] == "vote"]
        best_vote = _best(votes, cats)
        stage_b = []
        for family, idea, change in SCREEN_ADDED:
            cand = _with(best_vote["candidate"], **change)
            stage_b.append({"stage": "B", "family": family, "idea": idea, "candidate": cand, "change": change,
                            **_score(cache, cfg, condition, repetitions, seed, cand)})
            tick()
        chosen = _best([best_vote, *stage_b], cats)  # the categorizer stage C names with
        stage_c = []
        for on, idea, rule in SCREEN_NAMING:
            base = Candidate() if on == "paper" else chosen["candidate"]
            import dataclasses

            cand = dataclasses.replace(base, naming=rule)
            stage_c.append({"stage": "C", "family": on, "idea": idea, "candidate": cand, "rule": rule,
                            **_score(cache, cfg, condition, repetitions, seed, cand, ks=(1,))})
            tick()
        naming = max((r for r in stage_c if r["family"] == "picked"), key=lambda r: round(r["naming_k1_mean"], 12))
        for r in stage_a:
            r["better"] = r["accuracy_mean"] > paper["accuracy_mean"]
        for r in stage_b:
            r["better"] = r["accuracy_mean"] > best_vote["accuracy_mean"]
        for r in stage_a + stage_b + stage_c + [paper]:
            r["verdict"] = "" if r["stage"] == "C" or r is paper else "better" if r["better"] else "worse"
        best_vote["verdict"] += ", best vote"
        chosen["verdict"] += ", picked"
        naming["verdict"] = "picked"
        carried_votes = [r["candidate"].context for r in votes if r["better"]] or [best_vote["candidate"].context]
        alphas = sorted({0.0} | {r["candidate"].context.alpha for r in stage_b
                                 if r["family"] == "path" and r["better"]})
        zeros = [None] + sorted({r["candidate"].context.zero_weight for r in stage_b
                                 if r["family"] == "zero" and r["better"]
                                 and r["candidate"].context.zero_weight is not None})
        import dataclasses

        grid = [dataclasses.replace(v, alpha=a, zero_weight=z) for a in alphas for z in zeros for v in carried_votes]
        # winners MapContext cannot carry (they would need code before they could ship)
        research_only = [r["idea"] for r in stage_b if r["better"] and r["clusters_mean"] <= cats
                         and not set(r["change"]) <= {"alpha", "zero_weight"}]
        picked[site] = {"vote": best_vote["idea"], "categorizer": chosen["idea"], "naming": naming["idea"],
                        "naming_rule": asdict(naming["rule"]), "carried": [r["idea"] for r in stage_a + stage_b
                                                                          if r["better"]],
                        "research_only_winners": research_only, "grid": [asdict(g) for g in grid]}
        for r in [paper, *stage_a, *stage_b, *stage_c]:
            key = (r["stage"], r["family"], r["idea"])
            row = next((x for x in rows if (x["stage"], x["family"], x["idea"]) == key), None)
            if row is None:
                row = {"stage": r["stage"], "family": r["family"], "idea": r["idea"], "sites": {}}
                rows.append(row)
            row["sites"][site] = {k: v for k, v in r.items() if k.endswith(("_mean", "_std")) or k == "verdict"}
            if r["stage"] == "B":
                row["sites"][site]["on"] = best_vote["idea"]
    # the rule shipped as categorizers.PLACE_NAMING, for environments of neither
    # site: the best mean share over both tuning conditions
    named = [(r, np.mean([r["sites"][site]["naming_k1_mean"] for site in TUNING_CONDITIONS]))
             for r in rows if r["stage"] == "C" and r["family"] == "picked"]
    best_row, best_share = max(named, key=lambda x: round(x[1], 12))
    shipped = {"idea": best_row["idea"], "naming_k1_mean": float(best_share),
               "rule": asdict(next(rule for on, idea, rule in SCREEN_NAMING
                                   if on == "picked" and idea == best_row["idea"]))}
    return {"repetitions": repetitions, "seed": seed,
            "tuned_on": {site: _tuning_name(site) for site in TUNING_CONDITIONS},
            "rows": rows, "picked": picked, "shipped_naming": shipped, "geometry": geometry_check(cache, cfg)}


def roc_auc(positive: np.ndarray, score: np.ndarray) -> float:
    """Area under the ROC curve: the chance that a positive scores above a negative (ties: half).

    Examples
    --------
    >>> roc_auc(np.array([True, False, True]), np.array([0.9, 0.1, 0.5]))
    1.0
    """
    from scipy.stats import rankdata

    positive = np.asarray(positive, dtype=bool)
    n1, n0 = int(positive.sum()), int((~positive).sum())
    if n1 == 0 or n0 == 0:
        return float("nan")
    ranks = rankdata(score)
    return float((ranks[positive].sum() - n1 * (n1 + 1) / 2) / (n1 * n0))


def geometry_check(cache: MapCache, cfg: Config) -> dict:
    """How well the map's own geometry tells corridors from rooms, per site:
    the area under the ROC curve of :func:`elongation` (lower: more
    corridor-like) and of the node degree (higher: more corridor-like) for the
    nodes of the corridor category (category 0) against all others, among all
    nodes and among those with no object (0.5: no information).

    Examples
    --------
    With the COLD-semCTG data (:func:`screen` reports these numbers):

    >>> from semmap import get_config
    >>> from semmap.datasets import load_cold
    >>> cache = MapCache({s.name: s for s in load_cold()})  # doctest: +SKIP
    >>> sorted(geometry_check(cache, get_config("A")))  # doctest: +SKIP
    ['Freiburg/Freiburg', 'Saarbrucken/Saarbrucken']
    """
    out = {}
    for site, condition in TUNING_CONDITIONS.items():
        elong, degree, corridor, zero = [], [], [], []
        for name in sequence_names(ALL_DATA_CONDITIONS[condition][0]):
            built = cache.get(name, cfg.semmap)
            elong.append(elongation(built.centers, built.edges))
            degree.append(np.bincount(built.edges.ravel(), minlength=built.centers.shape[0]))
            corridor.append(cache.sequences[name].node_categories == 0)
            zero.append(zero_vectors(built.node_objects))
        elong, degree, corridor, zero = map(np.concatenate, (elong, degree, corridor, zero))
        out[_tuning_name(site)] = {
            "elongation_auc": roc_auc(corridor, -elong), "degree_auc": roc_auc(corridor, degree),
            "elongation_auc_no_object": roc_auc(corridor[zero], -elong[zero]),
            "degree_auc_no_object": roc_auc(corridor[zero], degree[zero]),
            "no_object_share": float(zero.mean()), "corridor_share_of_no_object": float(corridor[zero].mean())}
    return out


# ------------------------------------------------------------------------ tuning
def _grid() -> list[MapContext]:
    return [MapContext(alpha=a, self_weight=w, hops=h, decay=d)
            for a, (w, h, d) in itertools.product(GRID["alpha"], GRID["vote"])]


def tune(cache: MapCache, cfg: Config, repetitions: int = 5, seed: int = 0, progress=None,
         grids: dict | None = None) -> dict:
    """Every grid point on each tuning condition; per test site the point of its
    own grid with the best mean accuracy among those with no more clusters
    (mean) than the condition's categories (ties: the better 1 - CE, then grid order).

    ``grids``: test site -> its grid (MapContexts, e.g. ``screen()["picked"][site]["grid"]``);
    default: :data:`GRID` for both. The union of the grids is run on both
    tuning conditions, so that the parameters shipped as
    ``CATEGORIZERS["mapcontext"]`` (for environments of neither site) can be
    the point with the best mean accuracy over both.

    Examples
    --------
    With the COLD-semCTG data (``semmap reproduce categorizer`` runs these calls):

    >>> from semmap import get_config
    >>> from semmap.datasets import load_cold
    >>> cache = MapCache({s.name: s for s in load_cold()})  # doctest: +SKIP
    >>> sorted(tune(cache, get_config("A"), repetitions=1)["chosen"])  # doctest: +SKIP
    ['Freiburg', 'Saarbrucken']
    """
    if grids is None:
        grids = {site: _grid() for site in TUNING_CONDITIONS}
    grids = {site: [g if isinstance(g, MapContext) else MapContext(**g) for g in grid] for site, grid in grids.items()}
    union = list(dict.fromkeys(g for site in TUNING_CONDITIONS for g in grids[site]))
    if progress is not None and getattr(progress, "total", None) is not None:
        progress.total += len(union) * len(TUNING_CONDITIONS)  # the grid is known only now
    rows = {site: [] for site in TUNING_CONDITIONS}
    for i, ctx in enumerate(union):
        for site, condition in TUNING_CONDITIONS.items():
            runs = _runs(cache, cfg, condition, repetitions, seed, ctx, ks=())
            rows[site].append({"index": i, **asdict(ctx), "in_grid": ctx in grids[site],
                               **_summary(runs, ("accuracy", "ce", "clusters"))})
            if progress is not None:
                progress.update(1)
    chosen = {}
    keys = ("alpha", "self_weight", "hops", "decay", "zero_weight")
    for site, condition in TUNING_CONDITIONS.items():
        cats = _categories(cache, condition)
        own = [r for r in rows[site] if r["in_grid"]]
        ok = [r for r in own if r["clusters_mean"] <= cats] or own
        best = max(ok, key=lambda r: (round(r["accuracy_mean"], 12), round(r["ce_mean"], 12), -r["index"]))
        chosen[site] = {**{k: best[k] for k in keys}, "tuned_on": _tuning_name(site)}
    # the parameters shipped as CATEGORIZERS["mapcontext"], for environments of
    # neither site: the best mean accuracy over both tuning conditions
    mean_acc = [np.mean([rows[site][i]["accuracy_mean"] for site in TUNING_CONDITIONS]) for i in range(len(union))]
    best = union[int(np.argmax(np.round(mean_acc, 12)))]
    return {"repetitions": repetitions, "grids": {site: [asdict(g) for g in grid] for site, grid in grids.items()},
            "rows": rows, "chosen": chosen, "shipped": asdict(best)}


def _categories(cache: MapCache, condition: int) -> int:
    names = sequence_names(ALL_DATA_CONDITIONS[condition][0])
    return int(np.unique(np.concatenate([cache.sequences[n].node_categories for n in names])).size)


# -------------------------------------------------------------------- experiment
def _load_tuned():
    """The shipped tuned parameters of the baselines, or None (module or file missing)."""
    try:
        from .baselines import load_tuned
        from .exceptions import InputError

        try:
            return load_tuned()
        except InputError:
            return None
    except ImportError:
        return None


def _baseline_runs(cache: MapCache, cfg: Config, method: str, params: dict, condition: int, repetitions: int,
                   seed: int, ks=(1,)) -> list[dict]:
    """Accuracy, clusters and cluster-rule naming of one tuned baseline, on the same
    orders, test nodes and label draws as :func:`run_condition`."""
    import warnings

    from threadpoolctl import threadpool_limits

    from .baselines import _run_seed
    from .baselines.methods import build

    train, test = ALL_DATA_CONDITIONS[condition]
    out = []
    with threadpool_limits(1), warnings.catch_warnings():
        warnings.simplefilter("ignore")  # e.g. Birch finding fewer subclusters than n_clusters
        for r in range(repetitions):
            model = build(method, params, _run_seed(seed, condition, r))
            for name in training_order(condition, r, seed):
                emitted = cache.get(name, cfg.semmap).emitted
                if emitted.shape[0]:
                    model.partial_fit(emitted)
            found = {n: np.asarray(model.predict(cache.get(n, cfg.semmap).node_objects))
                     for n in set(sequence_names(train)) | set(sequence_names(test))}
            true = np.concatenate([cache.sequences[n].node_categories for n in sequence_names(test)])
            pred = np.concatenate([found[n] for n in sequence_names(test)])
            run = {"accuracy": float(accuracy(true, pred)), "clusters": int(n_clusters(pred))}
            for k in ks:
                places, cats = draw_labels(cache, cfg, condition, r, seed, k)
                names = vote(np.array([found[n][j] for n, j in places]), cats)
                run[f"naming_k{k}"] = float(np.mean(np.array([names.get(int(c), -1) for c in pred]) == true))
            out.append(run)
    return out


def best_baseline(cache: MapCache, cfg: Config, condition: int, repetitions: int, seed: int, tuned: dict | None):
    """The tuned on-line baseline of :mod:`semmap.baselines` with the best mean
    accuracy on ``condition`` (each with the parameters tuned for its test site),
    or None without tuned parameters. Returns (summary, runs)."""
    if tuned is None:
        return None, None
    from .baselines.methods import BASELINES

    test = ALL_DATA_CONDITIONS[condition][1]
    best = None
    for method in BASELINES:
        runs = _baseline_runs(cache, cfg, method, tuned["methods"][method][test]["params"], condition,
                              repetitions, seed)
        summary = {"method": method, **_summary(runs, ("accuracy", "clusters", "naming_k1"))}
        if best is None or summary["accuracy_mean"] > best[0]["accuracy_mean"]:
            best = (summary, runs)
    return best


def categorizer_experiment(cache: MapCache, cfg: Config, name: str = "mapcontext", repetitions: int = 30,
                           seed: int = 0, tune_repetitions: int = 10, progress=None, tuned="shipped",
                           screen_repetitions: int = 30, screening: dict | None = None) -> dict:
    """``results.json["categorizer"]``: per condition the paper's method, the best
    tuned baseline, the nearest-named rule and the candidate, with Mann-Whitney
    tests of the candidate against each.

    For the conditions tested on one site, everything about the candidate comes
    from the other site's training sequences: :func:`screen` (which ideas go on,
    and the naming rule), then :func:`tune` on the screening's grid for that
    site. ``screening``: a result of :func:`screen` to reuse (default: run it).
    ``tuned``: the baselines' tuned parameters (default: those shipped with
    :mod:`semmap.baselines`; None: no baseline).

    Examples
    --------
    With the COLD-semCTG data (``semmap reproduce categorizer`` runs these calls):

    >>> from semmap import get_config
    >>> from semmap.datasets import load_cold
    >>> cache = MapCache({s.name: s for s in load_cold()})  # doctest: +SKIP
    >>> res = categorizer_experiment(cache, get_config("A"), repetitions=2, tune_repetitions=1)  # doctest: +SKIP
    >>> res["name"], sorted(res["conditions"]["Both/Freiburg"])  # doctest: +SKIP
    ('mapcontext', ['best_baseline', 'nearest_named', 'paper', 'semmap'])
    """
    tuned = _load_tuned() if tuned == "shipped" else tuned
    if screening is None:
        screening = screen(cache, cfg, screen_repetitions, seed, progress)
    grids = {site: screening["picked"][site]["grid"] for site in TUNING_CONDITIONS}
    tuning = tune(cache, cfg, tune_repetitions, seed, progress, grids=grids)
    conditions, tests = {}, {}
    keys = ["accuracy", "ce", "ce_all_dims", "clusters", *[f"{rule}_k{k}" for k in NAMING_K for rule in
                                             ("naming", "cluster_naming", "nearest_in_cluster", "unnamed")]]
    for ci, (train, test) in enumerate(ALL_DATA_CONDITIONS):
        key = f"{train}/{test}"
        ctx = MapContext(**{k: tuning["chosen"][test][k] for k in ("alpha", "self_weight", "hops", "decay",
                                                                   "zero_weight")})
        rule = NamingRule(**screening["picked"][test]["naming_rule"])
        paper = _runs(cache, cfg, ci, repetitions, seed, None)
        ours = _runs(cache, cfg, ci, repetitions, seed, Candidate(ctx, naming=rule))
        if progress is not None:
            progress.update(1)
        nearest = [{f"naming_k{k}": r[f"nearest_k{k}"] for k in NAMING_K} for r in paper]
        baseline, baseline_runs = best_baseline(cache, cfg, ci, repetitions, seed, tuned)
        entry = {
            "paper": _summary(paper, keys),
            "best_baseline": baseline,
            "nearest_named": {"accuracy_mean": None, "clusters_mean": None,
                              **_summary(nearest, [f"naming_k{k}" for k in NAMING_K])},
            "semmap": {**_summary(ours, keys), "params": asdict(ctx), "naming_rule": asdict(rule)},
            "categories": _categories(cache, ci),
            "dataset_categories": int(np.unique(np.concatenate([s.node_categories for s in cache.sequences.values()])).size),
        }
        conditions[key] = entry
        arr = lambda runs, k: np.array([r[k] for r in runs], dtype=float)
        tests[key] = {
            "accuracy vs paper": _stat_tests(arr(ours, "accuracy"), arr(paper, "accuracy")),
            "naming_k1 vs paper": _stat_tests(arr(ours, "naming_k1"), arr(paper, "naming_k1")),
            "naming_k1 vs nearest_named": _stat_tests(arr(ours, "naming_k1"), arr(nearest, "naming_k1")),
        }
        if baseline is not None:
            tests[key]["accuracy vs best_baseline"] = _stat_tests(arr(ours, "accuracy"), arr(baseline_runs, "accuracy"))
    return {"name": name, "repetitions": repetitions, "seed": seed, "conditions": conditions, "tests": tests,
            "screening": screening, "tuning": tuning, "targets": targets({"conditions": conditions})}


# ----------------------------------------------------------------------- report
ACCURACY_MARGIN = 0.05  # the targets of docs/categorizer.md: +0.05 accuracy, +0.05 naming over nearest-named


def _cell(entry, key, digits=3):
    if entry is None or entry.get(f"{key}_mean") is None:
        return "n/a"
    std = entry.get(f"{key}_std")
    return f"{entry[f'{key}_mean']:.{digits}f}" + ("" if std is None else f" ({std:.{digits}f})")


def _p(test: dict) -> str:
    return f"{test['mannwhitney_p']:.2g}"


def targets(res: dict) -> dict:
    """Per condition: how far the candidate is from each target (positive: met by that much)."""
    out = {}
    for key, v in res["conditions"].items():
        ours, paper, base = v["semmap"], v["paper"], v["best_baseline"]
        rivals = [paper["accuracy_mean"]] + ([base["accuracy_mean"]] if base else [])
        out[key] = {
            "accuracy_over_rivals": ours["accuracy_mean"] - max(rivals) - ACCURACY_MARGIN,
            "clusters_under_categories": v["dataset_categories"] - ours["clusters_mean"],
            "naming_over_paper_accuracy": ours["naming_k1_mean"] - paper["accuracy_mean"],
            "naming_over_nearest": ours["naming_k1_mean"] - v["nearest_named"]["naming_k1_mean"] - ACCURACY_MARGIN,
            "baseline_known": base is not None,
        }
    return out


def categorizer_tables(res: dict) -> str:
    """The results tables (Markdown, also readable in a terminal)."""
    from .report import table

    rows, names = [], []
    for key, v in res["conditions"].items():
        t = res["tests"][key]
        base = v["best_baseline"]
        rows.append([key, _cell(v["paper"], "accuracy"),
                     "n/a" if base is None else f"{_cell(base, 'accuracy')} {base['method']}",
                     _cell(v["semmap"], "accuracy"), _p(t["accuracy vs paper"]),
                     _p(t["accuracy vs best_baseline"]) if "accuracy vs best_baseline" in t else "n/a",
                     _cell(v["paper"], "clusters", 1), _cell(v["semmap"], "clusters", 1), v["categories"]])
        names.append([key, _cell(v["paper"], "naming_k1"), _cell(v["nearest_named"], "naming_k1"),
                      _cell(v["semmap"], "naming_k1"), _p(t["naming_k1 vs paper"]),
                      _p(t["naming_k1 vs nearest_named"]), _cell(v["semmap"], "naming_k2"),
                      _cell(v["semmap"], "naming_k5")])
    acc = table(["train/test", "paper accuracy", "best baseline", f"{res['name']} accuracy", "p vs paper",
                 "p vs baseline",
                 "paper clusters", f"{res['name']} clusters", "categories (train)"], rows)
    nam = table(["train/test", "paper k=1", "nearest-named k=1", f"{res['name']} k=1", "p vs paper",
                 "p vs nearest", f"{res['name']} k=2", f"{res['name']} k=5"], names)
    met = []
    for key, g in targets(res).items():
        yes = lambda x: "met" if x >= 0 else f"{x:+.3f}"
        met.append([key, yes(g["accuracy_over_rivals"]) + ("" if g["baseline_known"] else " (paper only)"),
                    yes(g["clusters_under_categories"]), yes(g["naming_over_paper_accuracy"]),
                    yes(g["naming_over_nearest"])])
    tgt = table(["train/test", "accuracy >= rivals + 0.05", "clusters <= categories (11)",
                 "naming k=1 >= paper accuracy", "naming k=1 >= nearest + 0.05"], met)
    return "\n\n".join([acc, nam, tgt])


def screen_steps() -> int:
    """The progress steps of :func:`screen` (one per idea and tuning condition).

    Examples
    --------
    >>> screen_steps() == 2 * (1 + len(SCREEN_ALONE) + len(SCREEN_ADDED) + len(SCREEN_NAMING))
    True
    """
    return len(TUNING_CONDITIONS) * (1 + len(SCREEN_ALONE) + len(SCREEN_ADDED) + len(SCREEN_NAMING))


def screening_tables(screening: dict) -> str:
    """The screening's tables (Markdown): every idea on each tuning condition,
    mean (std) over the repetitions, and what the screening decided.

    Examples
    --------
    With the COLD-semCTG data (``semmap reproduce categorizer --screen`` prints these tables):

    >>> from semmap import get_config
    >>> from semmap.datasets import load_cold
    >>> cache = MapCache({s.name: s for s in load_cold()})  # doctest: +SKIP
    >>> print(screening_tables(screen(cache, get_config("A"))))  # doctest: +SKIP
    Stage A: each idea alone, against the paper's method
    ...
    """
    from .report import table

    sites = list(TUNING_CONDITIONS)
    heads = [f"{screening['tuned_on'][s]} (for {s} tests)" for s in sites]

    def acc(v):
        return f"{_cell(v, 'accuracy')}, {v['clusters_mean']:.1f} cl." + (f" {v['verdict']}" if v.get("verdict") else "")

    out = []
    for stage, title in (("A", "Stage A: each idea alone, against the paper's method"),
                         ("B", "Stage B: each idea added to the stage's best map vote, against it")):
        rows = [[r["idea"], *[acc(r["sites"][s]) for s in sites]] for r in screening["rows"] if r["stage"] == stage]
        if stage == "B":
            rows.insert(0, ["(the best map vote of stage A)",
                            *[next(x["sites"][s]["on"] for x in screening["rows"] if x["stage"] == "B") for s in sites]])
        out += [title, "", table(["idea", *[f"{h}: accuracy, clusters" for h in heads]], rows), ""]
    rows = [[r["idea"], "paper's clusters" if r["family"] == "paper" else "picked categorizer",
             *[_cell(r["sites"][s], "naming_k1") + (" picked" if r["sites"][s].get("verdict") == "picked" else "")
               for s in sites]] for r in screening["rows"] if r["stage"] == "C"]
    out += ["Stage C: naming rules, one named place per category (share of places named right)", "",
            table(["rule", "on", *heads], rows), ""]
    picked = [[s, screening["tuned_on"][s], p["categorizer"], p["naming"],
               "; ".join(p["research_only_winners"]) or "none", len(p["grid"])]
              for s, p in screening["picked"].items()]
    out += ["Picked", "", table(["tests on", "screened on", "categorizer", "naming rule",
                                  "winners MapContext cannot carry", "tuning grid points"], picked), "",
            f"Naming rule with the best mean share over both (SemanticMapper.place_names): "
            f"{screening['shipped_naming']['idea']} ({screening['shipped_naming']['naming_k1_mean']:.3f})", ""]
    geo = [[k, f"{v['elongation_auc']:.2f}", f"{v['degree_auc']:.2f}", f"{v['elongation_auc_no_object']:.2f}",
            f"{v['degree_auc_no_object']:.2f}", f"{v['no_object_share']:.2f}", f"{v['corridor_share_of_no_object']:.2f}"]
           for k, v in screening["geometry"].items()]
    out += ["Geometry: how well the map's shape tells corridor nodes from the others (ROC AUC, 0.5: not at all)", "",
            table(["condition", "elongation", "degree", "elongation, no object", "degree, no object",
                   "share with no object", "corridors among them"], geo)]
    return "\n".join(out)


def report_section(res: dict) -> list[str]:
    """The ``report.md`` section of ``semmap reproduce categorizer``."""
    chosen = res["tuning"]["chosen"]
    tuned = "; ".join(f"tested on {site}: alpha={c['alpha']}, self_weight={c['self_weight']}, hops={c['hops']}, "
                      f"decay={c['decay']} "
                      f"(tuned on {c['tuned_on']})" for site, c in chosen.items())
    baseline = ("the best tuned on-line baseline of `semmap reproduce baselines` per condition"
                if any(v["best_baseline"] for v in res["conditions"].values())
                else "no tuned baseline parameters shipped with this version (semmap/baselines/tuned.json; n/a)")
    return ["## Categorizer", "",
            f"`{res['name']}` against the paper's OLARFDSSOM on the all-data protocol ({res['repetitions']} "
            f"repetitions, the same training orders), {baseline}, and the nearest-named-place rule. "
            f"Parameters: {tuned}. Mann-Whitney U tests, two-sided. Naming: k places per true category "
            "of the training environments named, share of test places named right (no name counts as wrong). "
            "Targets: a positive number is met, a negative one is the gap. See docs/categorizer.md.", "",
            categorizer_tables(res), "",
            f"### Screening ({res['screening']['repetitions']} repetitions, training conditions only)", "",
            screening_tables(res["screening"]), ""]
