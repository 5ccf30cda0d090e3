"""The candidates of the research loop: a categorizer, the ideas screened around it, a naming rule."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...core.categorizers import MapContext, blend_neighbours, map_rings, neighbour_vote, smooth_path, zero_vectors
from ...core.config import Config
from ...core.place_clustering import OLARFDSSOM
from ...exceptions import InputError
from ..protocol import MapCache


@dataclass(frozen=True)
class Candidate:
    """A categorizer and a naming rule under study in the research loop.

    ``context`` is the categorizer (None: the paper's OLARFDSSOM, exactly); the
    other fields are ideas screened around it (:func:`screen`) that
    :class:`~semmap.core.categorizers.MapContext` does not carry, so a winner among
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


def as_candidate(context) -> Candidate:
    return context if isinstance(context, Candidate) else Candidate(context=context)


def scale_vectors(X: np.ndarray, scaling: str) -> np.ndarray:
    X = np.asarray(X, dtype=np.float64)
    if scaling == "raw":
        return X
    if scaling == "sqrt":
        return np.sqrt(np.maximum(X, 0.0))
    norm = np.linalg.norm(X, axis=1) if scaling == "l2" else X.max(axis=1) if scaling == "max" else None
    if norm is None:
        raise InputError(f"scaling {scaling!r}: expected raw, l2, max or sqrt")
    return np.divide(X, norm[:, None], out=np.zeros_like(X), where=norm[:, None] > 0)  # zero stays zero


def train_candidate(cache: MapCache, cfg: Config, order, context) -> OLARFDSSOM:
    cand = as_candidate(context)
    som = OLARFDSSOM.from_config(cfg.olarfdssom)
    for name in order:
        emitted = cache.get(name, cfg.semmap).emitted
        if cand.context is not None:  # each sequence is a new environment: its path starts afresh
            emitted = smooth_path(emitted, cand.context.alpha)
        if cand.scaling != "raw":
            emitted = scale_vectors(emitted, cand.scaling)
        if not cand.learn_zero:
            emitted = emitted[~zero_vectors(emitted)]
        if emitted.shape[0]:
            som.partial_fit(emitted)
    return som


_RINGS: dict = {}


def rings_of(built, hops: int) -> list:
    """:func:`~semmap.core.categorizers.map_rings` of a built map, made once per
    process: the research loop votes over the same few maps thousands of times."""
    edges = np.asarray(built.edges, dtype=np.int64)
    key = (built.node_objects.shape[0], edges.tobytes())  # all the rings depend on
    have = _RINGS.get(key)
    if have is None or have[0] < hops:
        if len(_RINGS) > 4096:  # many maps (a parameter search over SEMMAP): start afresh
            _RINGS.clear()
        have = _RINGS[key] = (int(hops), map_rings(edges, built.node_objects.shape[0], hops))
    return have[1]


def categorize(som: OLARFDSSOM, built, context) -> np.ndarray:
    cand = as_candidate(context)
    X = scale_vectors(built.node_objects, cand.scaling)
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
            fit = winning_activation(som, X)
            own = (np.full(fit.shape, float(ctx.self_weight)) if own is None else own) * fit
            pair = (np.ones((fit.size, fit.size)) if pair is None else pair) * fit[None, :]
        if cand.quiet != 1.0:  # a neighbour with no evidence of its own speaks softer
            n = built.node_objects.shape[0]
            pair = (np.ones((n, n)) if pair is None else pair) * np.where(zero_vectors(built.node_objects),
                                                                          cand.quiet, 1.0)[None, :]
        for _ in range(cand.rounds):
            pred = neighbour_vote(pred, built.edges, ctx.self_weight, ctx.hops, ctx.decay, own=own, pair_weights=pair,
                                  rings=rings_of(built, ctx.hops))
    return pred


def winning_activation(som: OLARFDSSOM, X: np.ndarray) -> np.ndarray:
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
