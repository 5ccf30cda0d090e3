"""Place categorizers: the paper's OLARFDSSOM and OLARFDSSOM with topological-map context.

``SemanticMapper(categorizer=...)`` takes one of :data:`CATEGORIZERS`:

* ``"olarfdssom"`` (the default) -- the paper's method: every emitted object
  vector trains OLARFDSSOM as it is, and a node's category is the cluster of its
  own object vector (docs/method.md, section 1);
* ``"mapcontext"`` -- the same OLARFDSSOM (same parameters, same kernels) with
  two uses of the topological map, both on-line and with bounded memory:

  1. *path context while learning*: the vector handed to OLARFDSSOM at a
     transition is the place just left blended with the place left before it
     on the robot's path, ``x'_t = (x_t + alpha x_{t-1}) / (1 + alpha)``
     (one stored vector per environment);
  2. *map vote when categorizing*: a node takes the category with the most
     weight among its own (weight ``self_weight``) and those of the nodes
     within ``hops`` edges of it on the map (weight ``decay ** (h - 1)`` at
     ``h`` edges); ties go to the lowest cluster id. Nodes in a doorway, whose
     objects were seen from the next room, are outvoted by the room around them.

Both were chosen by the research loop of :mod:`semmap.experiments.research` (numbers and
every idea tried: docs/categorizer.md): screened and tuned on training
conditions only. The shipped ``"mapcontext"`` (the best mean accuracy over both
tuning conditions) votes over 3 hops with decay 0.75 and leaves the path
context off (``alpha=0``): it learns exactly what the paper's OLARFDSSOM
learns. Other parameters: ``SemanticMapper(categorizer=MapContext(...))``;
``zero_weight`` (the own weight of a node that saw no object) was screened
and lost, and stays off unless set.

Examples
--------
>>> neighbour_vote(np.array([3, 3, 7, 3, 3]), np.array([[0, 1], [1, 2], [2, 3], [3, 4]]), 0.5).tolist()
[3, 3, 3, 3, 3]
>>> smooth_path(np.array([[1.0, 0.0], [0.0, 1.0]]), 1.0).tolist()
[[1.0, 0.0], [0.5, 0.5]]
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..exceptions import InputError

__all__ = ["CATEGORIZERS", "DEFAULT_CATEGORIZER", "MapContext", "get_categorizer", "smooth_path",
           "neighbour_vote", "map_rings", "map_vote", "zero_vectors", "blend_neighbours",
           "categorizer_to_json", "categorizer_from_json"]

DEFAULT_CATEGORIZER = "olarfdssom"


@dataclass(frozen=True)
class MapContext:
    """Parameters of the ``mapcontext`` categorizer (see the module docstring).

    Examples
    --------
    >>> MapContext(self_weight=0.5, hops=3, decay=0.75).hops
    3
    >>> MapContext(hops=0)
    Traceback (most recent call last):
    ...
    semmap.exceptions.InputError: categorizer hops: expected an integer >= 1, got 0
    """

    alpha: float = 0.0        # weight of the previous place on the path, while learning
    self_weight: float | None = 0.5  # weight of a node's own category against each neighbour's; None: no vote
    hops: int = 1             # the vote reaches the nodes this many edges away
    decay: float = 1.0        # a vote's weight at h edges: decay ** (h - 1)
    zero_weight: float | None = None  # own weight of a node that saw no object (None: self_weight)

    def __post_init__(self):
        if isinstance(self.hops, bool) or not isinstance(self.hops, (int, np.integer)) or self.hops < 1:
            raise InputError(f"categorizer hops: expected an integer >= 1, got {self.hops!r}")
        if isinstance(self.decay, bool) or not isinstance(self.decay, (int, float)) or not 0 < self.decay <= 1:
            raise InputError(f"categorizer decay: expected a number in (0, 1], got {self.decay!r}")
        for key in ("alpha", "self_weight", "zero_weight"):
            v = getattr(self, key)
            if v is None and key in ("self_weight", "zero_weight"):
                continue
            positive = key == "self_weight"  # with no weight of its own, a node without neighbours has no vote
            if (isinstance(v, bool) or not isinstance(v, (int, float)) or not np.isfinite(v) or v < 0
                    or (positive and v == 0)):
                raise InputError(f"categorizer {key}: expected a finite number {'>' if positive else '>='} 0, "
                                 f"got {v!r}")


#: name -> parameters (None: the paper's OLARFDSSOM, untouched)
CATEGORIZERS: dict[str, MapContext | None] = {
    "olarfdssom": None,
    "mapcontext": MapContext(alpha=0.0, self_weight=0.5, hops=3, decay=0.75),
}


def get_categorizer(name) -> MapContext | None:
    """The parameters of categorizer ``name`` (None for ``"olarfdssom"``); a
    :class:`MapContext` stands for itself (e.g. the parameters tuned for a site).


    Examples
    --------
    >>> get_categorizer("olarfdssom") is None
    True
    >>> get_categorizer("mapcontext").hops
    3
    """
    if isinstance(name, MapContext):
        return name
    if not isinstance(name, str) or name not in CATEGORIZERS:
        raise InputError(f"categorizer {name!r}: expected one of {sorted(CATEGORIZERS)} or a MapContext")
    return CATEGORIZERS[name]


def categorizer_to_json(categorizer):
    """How a model file records a categorizer: its name, or a MapContext's parameters.


    Examples
    --------
    >>> categorizer_to_json("mapcontext")
    'mapcontext'
    >>> categorizer_to_json(MapContext(hops=2))
    {'mapcontext': {'alpha': 0.0, 'self_weight': 0.5, 'hops': 2, 'decay': 1.0}}
    """
    if isinstance(categorizer, MapContext):
        keys = ["alpha", "self_weight", "hops", "decay"]
        if categorizer.zero_weight is not None:  # files of contexts without one keep their older form
            keys.append("zero_weight")
        return {"mapcontext": {k: getattr(categorizer, k) for k in keys}}
    return categorizer


def categorizer_from_json(value):
    """The inverse of :func:`categorizer_to_json` (files without one: the paper's).


    Examples
    --------
    >>> categorizer_from_json(None)
    'olarfdssom'
    >>> categorizer_from_json(categorizer_to_json(MapContext(hops=2))) == MapContext(hops=2)
    True
    """
    if value is None:
        return DEFAULT_CATEGORIZER
    if isinstance(value, dict) and set(value) == {"mapcontext"} and isinstance(value["mapcontext"], dict):
        return MapContext(**value["mapcontext"])
    if isinstance(value, str):
        return value
    raise InputError(f"categorizer {value!r}: not a categorizer of this version")


def smooth_path(emitted: np.ndarray, alpha: float, previous: np.ndarray | None = None) -> np.ndarray:
    """The learning stream of one environment with path context: each emitted
    vector blended with the one before it (``previous``: the last vector emitted
    earlier in the same environment, if any). Same arithmetic as the mapper's
    compiled loop (:func:`semmap.core.mapper.observe_run`).


    Examples
    --------
    >>> smooth_path(np.array([[1.0, 0.0], [0.0, 1.0]]), alpha=1.0).tolist()
    [[1.0, 0.0], [0.5, 0.5]]
    """
    emitted = np.asarray(emitted, dtype=np.float64)
    out = emitted.copy()
    if alpha == 0 or emitted.shape[0] == 0:
        return out
    prev = previous
    for t in range(emitted.shape[0]):
        if prev is not None:
            out[t] = (emitted[t] + alpha * prev) / (1.0 + alpha)
        prev = emitted[t]
    return out


def map_rings(edges: np.ndarray, n: int, hops: int) -> list:
    """The rings of a map of ``n`` nodes: for h = 1..``hops``, the (n x n, sparse)
    matrix whose row i marks the nodes first reached from node i at h edges
    (fewer when the map ends sooner). What :func:`neighbour_vote` votes over; a
    caller that votes often over one map passes them in (``rings``).

    Examples
    --------
    >>> chain = np.array([[0, 1], [1, 2]])
    >>> [ring.toarray().tolist() for ring in map_rings(chain, 3, hops=2)]
    [[[0.0, 1.0, 0.0], [1.0, 0.0, 1.0], [0.0, 1.0, 0.0]], [[0.0, 0.0, 1.0], [0.0, 0.0, 0.0], [1.0, 0.0, 0.0]]]
    """
    from scipy import sparse

    edges = np.asarray(edges, dtype=np.int64).reshape(-1, 2)
    adjacency = sparse.csr_matrix((np.ones(2 * edges.shape[0]), (np.r_[edges[:, 0], edges[:, 1]],
                                                                  np.r_[edges[:, 1], edges[:, 0]])), shape=(n, n))
    adjacency.data[:] = 1.0  # an edge stored twice counts once
    reached = sparse.identity(n, format="csr", dtype=bool)
    ring = reached
    out = []
    for _ in range(int(hops)):  # ring h: the nodes first reached at h edges
        ring = ((ring.astype(np.float64) @ adjacency) > 0) > reached
        if ring.nnz == 0:
            break
        out.append(ring.astype(np.float64))
        reached = reached + ring
    return out


def neighbour_vote(pred: np.ndarray, edges: np.ndarray, self_weight: float, hops: int = 1,
                   decay: float = 1.0, own: np.ndarray | None = None,
                   pair_weights: np.ndarray | None = None, rings: list | None = None) -> np.ndarray:
    """Each node's category by a weighted vote of itself (``self_weight`` > 0) and
    the nodes within ``hops`` edges (weight ``decay ** (h - 1)`` at ``h`` edges).

    ``own`` (one weight per node, >= 0) replaces ``self_weight`` node by node, e.g.
    0 for a node with no object evidence, whose neighbours then decide; a node
    left with no vote at all (own weight 0, no neighbour) keeps its category.
    ``pair_weights`` (n x n) multiplies the vote of node j at node i (e.g. the
    similarity of their object vectors). ``rings``: :func:`map_rings` of these
    edges for at least ``hops``, when the caller has them.

    Examples
    --------
    A doorway node (2) whose own cluster (7) differs from the places around it:

    >>> chain = np.array([[0, 1], [1, 2], [2, 3], [3, 4]])
    >>> neighbour_vote(np.array([3, 3, 7, 3, 3]), chain, self_weight=0.5).tolist()
    [3, 3, 3, 3, 3]
    """
    if not self_weight > 0:
        raise InputError(f"self_weight: expected a number > 0, got {self_weight!r}")
    pred = np.asarray(pred)
    n = pred.shape[0]
    if n == 0:
        return pred.copy()
    ids, index = np.unique(pred, return_inverse=True)
    onehot = np.zeros((n, ids.shape[0]))
    onehot[np.arange(n), index] = 1.0
    weight = np.full(n, float(self_weight)) if own is None else np.asarray(own, dtype=np.float64)
    votes = weight[:, None] * onehot
    if rings is None:
        rings = map_rings(edges, n, hops)
    for h, members in enumerate(rings[:int(hops)], start=1):
        if pair_weights is not None:
            members = members.multiply(pair_weights).tocsr()
        # a sparse ring times the dense one-hot matrix: each vote summed row by row in the
        # ring's order, as a sparse product would (the dense operand only adds exact zeros)
        votes += decay ** (h - 1) * (members @ onehot)
    voted = ids[np.argmax(votes, axis=1)]
    silent = votes.max(axis=1) <= 0
    voted[silent] = pred[silent]
    return voted


def zero_vectors(objects: np.ndarray) -> np.ndarray:
    """Which nodes saw no object at all (an all-zero object vector).

    Examples
    --------
    >>> zero_vectors(np.array([[0.0, 0.0], [0.0, 0.3]])).tolist()
    [True, False]
    """
    return ~np.asarray(objects).any(axis=1)


def map_vote(pred: np.ndarray, objects: np.ndarray, edges: np.ndarray, context: "MapContext") -> np.ndarray:
    """The map vote of :class:`MapContext` over one map: ``pred`` (the nodes'
    clusters) voted with the context's weights; a node with no object
    evidence has own weight ``zero_weight`` when the context sets one.

    Examples
    --------
    The zero-vector node 1 keeps nothing of its own cluster when ``zero_weight=0``:

    >>> edges = np.array([[0, 1], [1, 2]])
    >>> objs = np.array([[1.0, 0.0], [0.0, 0.0], [1.0, 0.0]])
    >>> map_vote(np.array([2, 5, 2]), objs, edges, MapContext(self_weight=1.5, zero_weight=0.0)).tolist()
    [2, 2, 2]
    """
    own = None
    if context.zero_weight is not None:
        own = np.where(zero_vectors(objects), float(context.zero_weight), float(context.self_weight))
    return neighbour_vote(pred, edges, context.self_weight, context.hops, context.decay, own=own)


#: Maps up to this many nodes blend through a dense adjacency matrix (the arithmetic every
#: published research figure was computed with); larger ones through a sparse one.
_DENSE_BLEND_MAX = 4096


def blend_neighbours(X: np.ndarray, edges: np.ndarray, weight: float) -> np.ndarray:
    """Each node's vector blended with the mean of its map neighbours',
    ``(x_i + weight mean_j x_j) / (1 + weight)`` (a node without neighbours keeps its own).

    Examples
    --------
    >>> blend_neighbours(np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]]), np.array([[0, 1]]), 1.0).tolist()
    [[0.5, 0.0], [0.5, 0.0], [0.0, 1.0]]
    """
    X = np.asarray(X, dtype=np.float64)
    e = np.asarray(edges, dtype=np.int64).reshape(-1, 2)
    if weight == 0 or e.shape[0] == 0:
        return X.copy()
    n = X.shape[0]
    if n <= _DENSE_BLEND_MAX:
        A = np.zeros((n, n))
        A[e[:, 0], e[:, 1]] = A[e[:, 1], e[:, 0]] = 1.0
    else:  # a large map: its adjacency as a sparse matrix (a dense one would take n^2 memory)
        from scipy.sparse import csr_matrix

        A = csr_matrix((np.ones(2 * e.shape[0]), (np.r_[e[:, 0], e[:, 1]], np.r_[e[:, 1], e[:, 0]])), shape=(n, n))
        A.data[:] = 1.0  # an edge listed twice counts once, as in the dense matrix
        A.sum_duplicates()
        A.data[:] = 1.0
    degree = np.asarray(A.sum(axis=1)).ravel()
    mean = np.divide(A @ X, degree[:, None], out=X.copy(), where=degree[:, None] > 0)
    return (X + weight * mean) / (1.0 + weight)
