"""Evaluation measures (docs/method.md, section 4): accuracy, 1 - clustering error (CE), cluster count
and topology statistics of a map.

All functions take plain arrays: ``true`` holds the ground-truth category of each
scored item (for COLD, the ``node_categories`` of the vertex files) and ``pred``
the cluster id found for the same item, in the same order. Cluster ids and
categories are arbitrary labels (integers or strings); only their equality matters.

Invalid input raises :class:`~semmap.InputError` naming the problem.
"""
from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from ..exceptions import InputError
from ..kernels.jit import njit

#: The name under which every table, figure and report shows :func:`clustering_error`.
SCORE_NAME = "1 - CE"
#: Its definition, printed where it first appears in each output.
SCORE_DEFINITION = ("1 - CE = 1 - clustering error (Müller et al. 2009), higher is better: 1 when the found "
                    "categories match the true ones one to one; extra or merged categories lower it")

__all__ = [
    "SCORE_NAME",
    "SCORE_DEFINITION",
    "accuracy",
    "clustering_error",
    "clustering_error_all_dims",
    "n_clusters",
    "topology_stats",
]


# --------------------------------------------------------------------------- labels


def _as_labels(labels, what: str) -> np.ndarray:
    arr = np.asarray(labels)
    if arr.ndim != 1:
        raise InputError(f"{what}: expected a 1-D array of labels, got shape {arr.shape}")
    if arr.dtype.kind == "f" and not np.all(np.isfinite(arr)):
        raise InputError(f"{what}: labels contain NaN or inf")
    if arr.dtype.kind not in "biufUSO":
        raise InputError(f"{what}: labels of dtype {arr.dtype} are not supported")
    return arr


def _as_label_pair(true, pred) -> tuple[np.ndarray, np.ndarray]:
    true = _as_labels(true, "true")
    pred = _as_labels(pred, "pred")
    if true.shape[0] != pred.shape[0]:
        raise InputError(
            f"true and pred must label the same items: got {true.shape[0]} and {pred.shape[0]} labels"
        )
    if true.shape[0] == 0:
        raise InputError("true and pred: no items to score")
    return true, pred


def _contingency(true, pred, noise_label=None):
    """Count items per (true category, found cluster).

    Returns ``(true_labels, found_labels, counts, noise_counts)``: the sorted distinct
    labels, the (n_true, n_found) table of item counts, and per true category the
    number of items left unassigned (``pred == noise_label``).
    """
    true, pred = _as_label_pair(true, pred)
    try:
        true_labels, true_index = np.unique(true, return_inverse=True)
        is_noise = np.zeros(pred.shape[0], dtype=bool) if noise_label is None else (pred == noise_label)
        found_labels, found_index = np.unique(pred[~is_noise], return_inverse=True)
    except TypeError as exc:  # unorderable mixed object labels
        raise InputError(f"labels must be mutually comparable ({exc})") from None
    counts = np.zeros((true_labels.shape[0], found_labels.shape[0]), dtype=np.int64)
    np.add.at(counts, (true_index[~is_noise], found_index.ravel()), 1)
    noise_counts = np.bincount(true_index[is_noise], minlength=true_labels.shape[0]).astype(np.int64)
    return true_labels, found_labels, counts, noise_counts


# ----------------------------------------------------------------------- accuracy


def accuracy(true, pred, *, noise_label=None) -> float:
    """Share of items whose cluster's majority category equals their own category.

    Equation (18) of docs/method.md. Each found cluster is labelled with the most
    frequent true category among its members; an item is correct when that label is its category. Accuracy rewards
    pure clusters whatever their number: one cluster per item scores 1.0.

    Parameters
    ----------
    true : array-like of shape (n_items,)
        Ground-truth category of each item.
    pred : array-like of shape (n_items,)
        Cluster id found for each item.
    noise_label : optional
        A value of ``pred`` meaning "not assigned to any cluster" (e.g. ``-1``);
        such items count as wrong. By default every value is a cluster id.

    Returns
    -------
    float
        Accuracy in [0, 1].

    Examples
    --------
    Cluster 7 holds categories (0, 0, 1), cluster 8 holds (1, 1): four of five
    items carry their cluster's majority label.

    >>> accuracy([0, 0, 1, 1, 1], [7, 7, 7, 8, 8])
    0.8
    """
    _, _, counts, noise_counts = _contingency(true, pred, noise_label)
    n_items = counts.sum() + noise_counts.sum()
    correct = counts.max(axis=0).sum() if counts.shape[1] else 0
    return float(correct / n_items)


# ------------------------------------------------------------------ clustering error


def _relevance_rows(relevances, labels, what: str) -> np.ndarray:
    """Rows of relevance values aligned with ``labels`` (a Mapping or an aligned 2-D array)."""
    if isinstance(relevances, Mapping):
        missing = [label for label in labels.tolist() if label not in relevances]
        if missing:
            raise InputError(f"{what}: no relevance vector for cluster(s) {missing[:10]}")
        rows = [np.asarray(relevances[label]) for label in labels.tolist()]
        lengths = {row.shape for row in rows}
        if len(lengths) > 1 or any(row.ndim != 1 for row in rows):
            raise InputError(f"{what}: relevance vectors must be 1-D and of equal length, got shapes {sorted(lengths)}")
        matrix = np.stack(rows) if rows else np.zeros((0, 0))
    else:
        matrix = np.asarray(relevances)
        if matrix.ndim != 2 or matrix.shape[0] != labels.shape[0]:
            raise InputError(
                f"{what}: expected a mapping cluster id -> vector or a 2-D array with one row per "
                f"distinct cluster ({labels.shape[0]}, in sorted id order), got shape {matrix.shape}"
            )
    if matrix.dtype.kind not in "biuf":
        raise InputError(f"{what}: relevance values must be numbers, got dtype {matrix.dtype}")
    matrix = matrix.astype(np.float64)
    if not np.all(np.isfinite(matrix)):
        raise InputError(f"{what}: relevance values contain NaN or inf")
    return matrix


@njit
def _augment(w, transposed, cur, u, v, shortest, path, col4row, row4col, seen_rows, seen_cols, remaining):
    """One shortest augmenting path from row ``cur`` (Crouse 2016, the algorithm of
    ``scipy.optimize.linear_sum_assignment``), on the costs ``-w`` in integers: the
    dual potentials ``u``, ``v`` and the path lengths stay exact. Returns the sink column
    and the path's length."""
    rows, cols = u.shape[0], v.shape[0]
    big = 2 ** 62
    for it in range(cols):
        remaining[it] = cols - it - 1
    for i in range(rows):
        seen_rows[i] = False
    for j in range(cols):
        seen_cols[j] = False
        shortest[j] = big
    n_remaining = cols
    min_val = 0
    i = cur
    sink = -1
    while sink == -1:
        index = -1
        lowest = big
        seen_rows[i] = True
        for it in range(n_remaining):
            j = remaining[it]
            cost = -(w[j, i] if transposed else w[i, j])
            r = min_val + cost - u[i] - v[j]
            if r < shortest[j]:
                path[j] = i
                shortest[j] = r
            if shortest[j] < lowest or (shortest[j] == lowest and row4col[j] == -1):
                lowest = shortest[j]
                index = it
        min_val = lowest
        j = remaining[index]
        if row4col[j] == -1:
            sink = j
        else:
            i = row4col[j]
        seen_cols[j] = True
        n_remaining -= 1
        remaining[index] = remaining[n_remaining]
    return sink, min_val


@njit
def _max_matching(w, transposed, u, v, shortest, path, col4row, row4col, seen_rows, seen_cols, remaining):
    """The largest total of ``w`` over a matching of its rows to its columns (each used
    at most once), with ``transposed`` when ``w`` has more rows than columns (the rows
    of the algorithm are then ``w``'s columns). The buffers come from :func:`max_matching`."""
    rows, cols = u.shape[0], v.shape[0]
    for cur in range(rows):
        sink, min_val = _augment(w, transposed, cur, u, v, shortest, path, col4row, row4col,
                                 seen_rows, seen_cols, remaining)
        u[cur] += min_val
        for i in range(rows):
            if seen_rows[i] and i != cur:
                u[i] += min_val - shortest[col4row[i]]
        for j in range(cols):
            if seen_cols[j]:
                v[j] -= min_val - shortest[j]
        j = sink
        while True:  # flip the path's edges
            i = path[j]
            row4col[j] = i
            j, col4row[i] = col4row[i], j
            if i == cur:
                break
    total = 0
    for i in range(rows):
        total += w[col4row[i], i] if transposed else w[i, col4row[i]]
    return total


def max_matching(w) -> int:
    """The largest sum of entries of the non-negative integer matrix ``w``, at most
    one per row and per column: ``w[linear_sum_assignment(w, maximize=True)].sum()``
    of scipy, without importing scipy.optimize (0.5 s, longer than the all-data
    experiment). tests/test_metrics.py compares the two.

    >>> max_matching(np.array([[4, 1, 3], [2, 0, 5], [3, 2, 2]]))
    11
    """
    w = np.ascontiguousarray(w, dtype=np.int64)
    if w.size == 0:
        return 0
    transposed = w.shape[0] > w.shape[1]
    rows, cols = min(w.shape), max(w.shape)
    ints = np.empty((4, cols), dtype=np.int64)
    shortest, path, row4col, remaining = ints
    path[:] = -1
    row4col[:] = -1
    col4row = np.full(rows, -1, dtype=np.int64)
    flags = np.zeros(rows + cols, dtype=np.bool_)
    return int(_max_matching(w, transposed, np.zeros(rows, dtype=np.int64), np.zeros(cols, dtype=np.int64),
                             shortest, path, col4row, row4col, flags[:rows], flags[rows:], remaining))


def _matching_score(counts, noise_counts, true_dims, found_dims) -> float:
    """1 - CE from the contingency table and the relevant-dimension masks."""
    true_dims = true_dims.astype(np.int64)
    found_dims = found_dims.astype(np.int64)
    shared_dims = true_dims @ found_dims.T  # |dims_t ∩ dims_f|
    union_dims = true_dims.sum(1)[:, None] + found_dims.sum(1)[None, :] - shared_dims
    # Items of true cluster t and found cluster f share |dims_t ∩ dims_f| micro-objects each.
    intersections = counts * shared_dims
    d_max = max_matching(intersections)
    # Every item lies in exactly one true and at most one found cluster, so the union
    # of all micro-objects counts |dims_t ∪ dims_f| per item (|dims_t| when unassigned).
    union = int((counts * union_dims).sum() + noise_counts @ true_dims.sum(1))
    if union == 0:  # no micro-object anywhere: both clusterings are empty and agree
        return 1.0
    return 1.0 - (union - d_max) / union


def clustering_error(
    true,
    pred,
    relevances=None,
    threshold: float = 0.5,
    n_dims: int | None = None,
    *,
    true_relevances=None,
    noise_label=None,
) -> float:
    """Subspace clustering score ``1 - CE`` (Müller et al., VLDB 2009).

    A cluster is a set of micro-objects (item, dimension) over its relevant
    dimensions. ``D_max`` is the largest total intersection of a one-to-one
    matching between found and true clusters (Hungarian method), ``U`` the union of
    all micro-objects of both clusterings, and ``CE = (|U| - D_max) / |U|``
    (equations (19) and (20) of docs/method.md). The
    score ``1 - CE`` is 1.0 for a perfect clustering and lower otherwise; unlike
    accuracy it penalizes found clusters beyond the true ones, since only one
    found cluster can be matched with each true cluster.

    Parameters
    ----------
    true : array-like of shape (n_items,)
        Ground-truth category of each item.
    pred : array-like of shape (n_items,)
        Cluster id found for each item.
    relevances : mapping or array-like, optional
        Relevance vector of each found cluster: a mapping ``cluster id -> vector of
        n_dims values`` (extra ids are ignored), or a 2-D array with one row per
        distinct id of ``pred`` in sorted order. ``None`` makes every dimension
        relevant, as in :func:`clustering_error_all_dims`.
    threshold : float, default 0.5
        A dimension is relevant for a found cluster when its relevance is
        ``>= threshold``.
    n_dims : int, optional
        Number of dimensions. Inferred from the relevance vectors when omitted;
        if nothing gives it, every cluster uses all dimensions and the score does
        not depend on it.
    true_relevances : mapping or array-like, optional
        Relevant-dimension flags of each true cluster (nonzero = relevant), in the
        same two forms as ``relevances`` keyed by the labels of ``true``. By default
        every dimension is relevant for every true cluster (as for COLD).
    noise_label : optional
        A value of ``pred`` meaning "not assigned to any cluster"; such items are
        in no found cluster. By default every value is a cluster id.

    Returns
    -------
    float
        ``1 - CE`` in [0, 1].

    Examples
    --------
    Splitting one true cluster into two found clusters: only one half can be
    matched, so ``D_max = 2`` of ``|U| = 4`` micro-objects.

    >>> clustering_error([0, 0, 0, 0], [1, 1, 2, 2])
    0.5

    Found cluster 1 is relevant in dimension 0 only (0.2 < 0.5), so half of its
    micro-objects miss true cluster 0, which uses both dimensions:

    >>> clustering_error([0, 0, 1, 1], [1, 1, 2, 2], {1: [0.9, 0.2], 2: [0.6, 0.5]})
    0.75
    """
    if not np.isfinite(threshold):
        raise InputError(f"threshold must be a finite number, got {threshold!r}")
    true_labels, found_labels, counts, noise_counts = _contingency(true, pred, noise_label)

    found_matrix = None if relevances is None else _relevance_rows(relevances, found_labels, "relevances")
    true_matrix = None if true_relevances is None else _relevance_rows(true_relevances, true_labels, "true_relevances")
    given = {m.shape[1] for m in (found_matrix, true_matrix) if m is not None and m.shape[0]}
    if n_dims is not None:
        if int(n_dims) != n_dims or n_dims < 1:
            raise InputError(f"n_dims must be a positive integer, got {n_dims!r}")
        given.add(int(n_dims))
    if len(given) > 1:
        raise InputError(f"inconsistent numbers of dimensions: {sorted(given)} (n_dims and relevance vector lengths)")
    dims = given.pop() if given else 1

    if found_matrix is None or not found_matrix.shape[0]:
        found_dims = np.ones((found_labels.shape[0], dims), dtype=bool)
    else:
        found_dims = found_matrix >= threshold
    if true_matrix is None:
        true_dims = np.ones((true_labels.shape[0], dims), dtype=bool)
    else:
        true_dims = true_matrix != 0
    return float(_matching_score(counts, noise_counts, true_dims, found_dims))


def clustering_error_all_dims(true, pred, *, noise_label=None) -> float:
    """``1 - CE`` with every dimension relevant for every cluster, found and true.

    With all dimensions relevant the number of dimensions cancels out: this is the
    matching score of full-space clusterings, ``D_max / n_items``.

    Parameters
    ----------
    true : array-like of shape (n_items,)
        Ground-truth category of each item.
    pred : array-like of shape (n_items,)
        Cluster id found for each item.
    noise_label : optional
        A value of ``pred`` meaning "not assigned to any cluster".

    Returns
    -------
    float
        ``1 - CE`` in [0, 1].

    Examples
    --------
    Six items of two categories spread over three clusters: the best one-to-one
    matching covers 2 + 3 = 5 items.

    >>> round(clustering_error_all_dims([0, 0, 0, 1, 1, 1], [5, 5, 6, 7, 7, 7]), 4)
    0.8333
    """
    return clustering_error(true, pred, noise_label=noise_label)


# -------------------------------------------------------------------- cluster count


def n_clusters(pred, *, noise_label=None) -> int:
    """Number of distinct clusters among the scored items.

    This counts the clusters the items were actually assigned to, not the number
    of nodes of the model that produced them.

    Parameters
    ----------
    pred : array-like of shape (n_items,)
        Cluster id found for each item.
    noise_label : optional
        A value of ``pred`` meaning "not assigned"; it is not counted.

    Examples
    --------
    >>> n_clusters([3, 3, 9, 4, 9])
    3
    >>> n_clusters([3, -1, 9], noise_label=-1)
    2
    """
    pred = _as_labels(pred, "pred")
    if noise_label is not None:
        pred = pred[pred != noise_label]
    return int(np.unique(pred).shape[0])


# ------------------------------------------------------------------------ topology


def topology_stats(centers, edges, factor: float = 3.0) -> dict:
    """Node, edge and edge-length statistics of a topological map.

    Every edge of a SEMMAP map should join physically adjacent places; an edge
    much longer than the typical one is suspect. An edge is an outlier when its
    length exceeds ``factor`` times the median edge length.

    Parameters
    ----------
    centers : array-like of shape (n_nodes, n_coords)
        Node positions.
    edges : array-like of shape (n_edges, 2)
        Node index pairs (indices into ``centers``).
    factor : float, default 3.0
        Outlier threshold, as a multiple of the median edge length.

    Returns
    -------
    dict
        ``n_nodes``, ``n_edges``, ``n_components`` (connected components),
        ``edge_lengths`` (array, in edge order), ``median_edge_length``,
        ``max_edge_length``, ``median_spacing`` (median distance from each node to
        its nearest other node), ``outlier_edges`` (array of shape (k, 2)) and
        ``n_outlier_edges``. Undefined medians (no edge, a single node) are NaN.

    Examples
    --------
    Five nodes on a line one unit apart, joined in order, plus a shortcut 0-4:

    >>> stats = topology_stats([[0, 0], [1, 0], [2, 0], [3, 0], [4, 0]],
    ...                        [(0, 1), (1, 2), (2, 3), (3, 4), (0, 4)])
    >>> stats["n_nodes"], stats["n_edges"], stats["median_edge_length"]
    (5, 5, 1.0)
    >>> stats["outlier_edges"].tolist()
    [[0, 4]]
    """
    centers = np.asarray(centers)
    if centers.dtype.kind not in "biuf" or centers.ndim != 2:
        raise InputError(f"centers: expected a 2-D numeric array (nodes x coordinates), got {centers.dtype} of shape {centers.shape}")
    centers = centers.astype(np.float64)
    if not np.all(np.isfinite(centers)):
        raise InputError("centers: contains NaN or inf")
    n_nodes = centers.shape[0]

    edges = np.asarray(edges)
    if edges.size == 0:
        edges = np.zeros((0, 2), dtype=np.int64)
    if edges.ndim != 2 or edges.shape[1] != 2 or edges.dtype.kind not in "iu":
        raise InputError(f"edges: expected an integer array of node index pairs, shape (n_edges, 2), got {edges.dtype} of shape {edges.shape}")
    edges = edges.astype(np.int64)
    if edges.size and (edges.min() < 0 or edges.max() >= n_nodes):
        raise InputError(f"edges: node index out of range for {n_nodes} nodes (found {edges.min()}..{edges.max()})")
    if not (np.isfinite(factor) and factor > 0):
        raise InputError(f"factor must be a positive number, got {factor!r}")

    lengths = np.linalg.norm(centers[edges[:, 0]] - centers[edges[:, 1]], axis=1)
    median_length = float(np.median(lengths)) if lengths.size else float("nan")
    outliers = edges[lengths > factor * median_length] if lengths.size else edges

    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components
    from scipy.spatial import cKDTree

    if n_nodes >= 2:
        nearest, _ = cKDTree(centers).query(centers, k=2)
        median_spacing = float(np.median(nearest[:, 1]))
    else:
        median_spacing = float("nan")

    adjacency = coo_matrix((np.ones(edges.shape[0]), (edges[:, 0], edges[:, 1])), shape=(n_nodes, n_nodes))
    n_components = int(connected_components(adjacency, directed=False)[0]) if n_nodes else 0

    return {
        "n_nodes": int(n_nodes),
        "n_edges": int(edges.shape[0]),
        "n_components": n_components,
        "edge_lengths": lengths,
        "median_edge_length": median_length,
        "max_edge_length": float(lengths.max()) if lengths.size else float("nan"),
        "median_spacing": median_spacing,
        "outlier_edges": outliers,
        "n_outlier_edges": int(outliers.shape[0]),
    }
