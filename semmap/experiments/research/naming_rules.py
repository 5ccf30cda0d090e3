"""The naming rules: how test places get names from a few labelled places."""
from __future__ import annotations

import numpy as np

from ...core.categorizers import blend_neighbours, neighbour_vote, zero_vectors
from ...core.naming import nearest_named_place
from ...core.naming import vote
from ...exceptions import InputError
from .candidates import NamingRule, rings_of


class NamingContext:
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

    def with_context(self, weight: float) -> "NamingContext":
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


def _node_weights(ctx: NamingContext, distance: str) -> np.ndarray | None:
    if distance == "mean_relevance":
        return np.repeat(ctx.som.relevances_.mean(axis=0)[None], ctx.X.shape[0], axis=0)
    if distance == "relevance":  # the relevances of each place's own OLARFDSSOM cluster
        row = {int(c): i for i, c in enumerate(ctx.som.cluster_ids_)}
        own = ctx.som.predict(ctx.X)
        return ctx.som.relevances_[[row[int(c)] for c in own]]
    return None


def name_places(rule: NamingRule, ctx: NamingContext) -> np.ndarray:
    """The name (a true category; -1: none) of every test place under ``rule``.

    Examples
    --------
    On ``cold-like``, a small simulated stand-in for the COLD-semCTG data (:func:`semmap.sim.cold_like`;
    give your data folder instead), as :func:`run_condition` calls it:

    >>> from semmap import get_config
    >>> from semmap.experiments.protocol import MapCache
    >>> from semmap.core.categorizers import MapContext
    >>> from semmap.experiments.research import Candidate, run_condition
    >>> from semmap.io.cold import load_cold
    >>> cache = MapCache({s.name: s for s in load_cold("cold-like")})
    >>> run_condition(cache, get_config("A"), 1, 0, 0, Candidate(MapContext(), naming=NamingRule("nearest")),
    ...               ks=(1,))["naming_k1"] <= 1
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


def _map_hops(ctx: NamingContext) -> np.ndarray:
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


def _names_over_map(rule: NamingRule, ctx: NamingContext, names: np.ndarray, zero: np.ndarray) -> np.ndarray:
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
            voted = neighbour_vote(names[part], edges, 1.0, 3, 0.75, own=own, rings=rings_of(ctx.built(name), 3))
            names[part] = np.where(zero[part], voted, names[part])
        if rule.name_vote:
            names[part] = neighbour_vote(names[part], edges, 0.5, rings=rings_of(ctx.built(name), 1))
    return names


def _propagate(ctx: NamingContext, alpha: float = 0.9, neighbours: int = 8, by_category: bool = False) -> np.ndarray:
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
