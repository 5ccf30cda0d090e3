"""SEMMAP: the incremental topological map with object memory (equations (1)-(7) of docs/method.md).

Each node ``j`` of the graph holds a center ``c_j`` (a position), an accumulator
``phi_j`` of the object certainties seen near it, clipped at the summation
limit ``s_t``, and an object vector ``o_j = log_{1+s_t}(1 + phi_j)`` in [0, 1].
For every sample ``(p, r)`` (steps 1-4 are equations (1)-(7) of docs/method.md):

1. activation ``a_j = 1 / (1 + d_j)``, ``d_j = ||p - c_j||^2`` (``distance="euclidean"``
   uses the plain distance printed in the paper);
2. winner ``s = argmax_j a_j`` (the lowest index among equal activations);
3. if ``a_s < a_t`` and the map has fewer than ``n_max`` nodes: a new node ``eta``
   with ``c = p, phi = r``, an edge ``eta-u``, emit ``o_u``, ``u := eta``;
4. else: ``phi_s := min(phi_s + r, s_t)``, ``o_s`` from ``phi_s``,
   ``c_s := c_s + e (p - c_s)``; if ``s != u``: edge ``s-u``, emit ``o_u``, ``u := s``.

Here ``u`` is the node of the previous sample; "emit" hands a copy of the object
vector of the place just left to the place clustering (:mod:`semmap.core.place_clustering`).

Implementation notes (why it looks like this):

* all state lives in preallocated numpy arrays that grow by doubling, and one
  step is the plain function :func:`semmap_step` that numba compiles; without
  numba the same function runs as Python with identical results;
* edges are stored once (``i < j``) with per-node linked lists, so the
  "never duplicated" check costs the degree of a node, not the edge count;
* small maps are scanned (:func:`_scan_winner`: three straight-line passes
  over the centers, stored column by column so that the distances are one
  vector loop); once a map outgrows ``LINEAR_SEARCH_MAX_NODES`` the winner
  search uses a uniform hash grid over node centers, whose arrays are only
  allocated then. Both return exactly the argmax of step 2: the grid only
  stops widening its search when every node not yet looked at is provably
  farther than any node whose activation could tie with the best one (see
  :func:`_winner`).
"""
from __future__ import annotations

import functools
import math

import numpy as np

from ..exceptions import InputError
from ..kernels.jit import njit, njit_inline
from .config import validate_semmap_params
from .locking import Lockable
from .validation import as_certainties, as_certainty_matrix, as_position, as_positions

__all__ = ["TopologicalMap", "semmap_step", "semmap_run"]

# Layout of the int64 state vector.
S_NODES, S_EDGES, S_CURRENT, S_GRID_OK, S_SLOTS, S_MINX, S_MAXX, S_MINY, S_MAXY = range(9)
# Values of state[S_GRID_OK]: the grid is off for good (a coordinate beyond its
# range), active, or not built yet (small maps are scanned; the grid is built
# when the map outgrows LINEAR_SEARCH_MAX_NODES).
GRID_OFF, GRID_ACTIVE, GRID_LATER = 0, 1, 2
_STATE_LEN = 9
# Layout of the float64 parameter vector.
P_AT, P_E, P_ST, P_LOG_ST, P_EUCLID, P_NMAX, P_CELL, P_LINEAR_MAX = range(8)
_PARAM_LEN = 8

NO_NODE = -1
_EMPTY_SLOT = -2
#: Below this node count the winner is found by a plain scan (faster than the grid).
LINEAR_SEARCH_MAX_NODES = 96
#: Cells farther than this (in cell units) from the origin disable the grid for good.
_GRID_LIMIT = 2.0 ** 50


# --------------------------------------------------------------------------- grid
@njit_inline
def _slot_of(ix, iy, slot_key, slot_head, state, create):
    """Hash-table slot of grid cell (ix, iy); -1 if absent and not ``create``.

    The hash keeps only low bits, which wrap-around int64 (numba) and Python's
    unbounded ints agree on, so both paths build the same table.
    """
    mask = slot_head.shape[0] - 1
    i = ((ix * 73856093) ^ (iy * 19349663)) & mask
    while True:
        if slot_head[i] == _EMPTY_SLOT:
            if not create:
                return -1
            slot_key[i, 0] = ix
            slot_key[i, 1] = iy
            slot_head[i] = NO_NODE
            state[S_SLOTS] += 1
            return i
        if slot_key[i, 0] == ix and slot_key[i, 1] == iy:
            return i
        i = (i + 1) & mask


@njit_inline
def _grid_insert(j, centers, cell_next, node_slot, slot_key, slot_head, state, h):
    """Put node j in the cell of its center (or disable the grid if it is too far out)."""
    fx = centers[j, 0] / h
    fy = centers[j, 1] / h
    if not (abs(fx) < _GRID_LIMIT and abs(fy) < _GRID_LIMIT):
        state[S_GRID_OK] = GRID_OFF
        node_slot[j] = -1
        return
    ix = math.floor(fx)
    iy = math.floor(fy)
    slot = _slot_of(ix, iy, slot_key, slot_head, state, True)
    cell_next[j] = slot_head[slot]
    slot_head[slot] = j
    node_slot[j] = slot
    # the bounding box of occupied cells only grows: a superset is all the search needs
    state[S_MINX] = min(state[S_MINX], ix)
    state[S_MAXX] = max(state[S_MAXX], ix)
    state[S_MINY] = min(state[S_MINY], iy)
    state[S_MAXY] = max(state[S_MAXY], iy)


@njit_inline
def _grid_move(j, centers, cell_next, node_slot, slot_key, slot_head, state, h):
    """Re-file node j after its center moved, if it left its cell."""
    if state[S_GRID_OK] != GRID_ACTIVE:
        return
    fx = centers[j, 0] / h
    fy = centers[j, 1] / h
    if abs(fx) < _GRID_LIMIT and abs(fy) < _GRID_LIMIT:
        slot = node_slot[j]
        if slot_key[slot, 0] == math.floor(fx) and slot_key[slot, 1] == math.floor(fy):
            return
    # unlink j from its old cell's list
    slot = node_slot[j]
    k = slot_head[slot]
    if k == j:
        slot_head[slot] = cell_next[j]
    else:
        while cell_next[k] != j:
            k = cell_next[k]
        cell_next[k] = cell_next[j]
    _grid_insert(j, centers, cell_next, node_slot, slot_key, slot_head, state, h)


@njit
def _grid_fill(centers, cell_next, node_slot, slot_key, slot_head, state, h):
    """File every node in an empty grid."""
    for j in range(state[S_NODES]):
        _grid_insert(j, centers, cell_next, node_slot, slot_key, slot_head, state, h)
        if state[S_GRID_OK] == GRID_OFF:
            return


@njit
def _connect_all(pairs, edges, links, head, state):
    for k in range(pairs.shape[0]):
        _connect(pairs[k, 0], pairs[k, 1], edges, links, head, state)


# --------------------------------------------------------------------- equations
@njit_inline
def _squared_distance(px, py, centers, j):
    dx = px - centers[j, 0]
    dy = py - centers[j, 1]
    return dx * dx + dy * dy


@njit_inline
def _activation(sq, euclidean):
    """Equation (1) of docs/method.md: a_j = 1 / (1 + d_j), d_j = ||p - c_j||^2 (or its root);
    returns (a_j, d_j) from the squared distance ``sq``."""
    d = math.sqrt(sq) if euclidean else sq
    return 1.0 / (1.0 + d), d


@njit_inline
def _tie_limit(d):
    """The largest d_j that might still give a_j == a(d): activations are equal
    only when 1 + d_j is within a few ulps of 1 + d; this margin is generous."""
    return d + 1e-12 * (1.0 + d)


@njit_inline
def _winner(px, py, centers, n_nodes, prm, cell_next, slot_key, slot_head, sq, state):
    """Equation (2) of docs/method.md: s = argmax_j a_j (lowest index on ties); returns (s, a_s).

    a_j is a monotone non-increasing function of the squared distance (also in
    floating point: every operation on the way is correctly rounded), so a node
    farther than the best so far can neither beat it nor, scanned in index
    order, tie with a lower index: the scan evaluates the activation (a
    division) only for nodes closer than the best so far.

    With the grid, cells are visited ring by ring around p. After ring k every
    unvisited node is at least ``bound`` away. A node can tie with the best only
    if its d is within a few ulps of d_best; the search stops once ``bound``
    exceeds d_best plus a generous margin for those ties and for rounding, so the
    answer is the exact argmax.
    """
    euclidean = prm[P_EUCLID] != 0.0
    best = -1.0
    s = -1
    use_grid = state[S_GRID_OK] == GRID_ACTIVE and n_nodes > prm[P_LINEAR_MAX]
    h = prm[P_CELL]
    fx = 0.0
    fy = 0.0
    if use_grid:
        fx = px / h
        fy = py / h
        use_grid = abs(fx) < _GRID_LIMIT and abs(fy) < _GRID_LIMIT
    if use_grid:
        cx = math.floor(fx)
        cy = math.floor(fy)
        max_k = max(max(abs(cx - state[S_MINX]), abs(cx - state[S_MAXX])),
                    max(abs(cy - state[S_MINY]), abs(cy - state[S_MAXY])))
        slack = 1e-9 * (1.0 + abs(px) + abs(py))
        d_best = 0.0
        sq_best = 0.0
        k = 0
        while True:
            for ring_i in range(8 * k if k > 0 else 1):
                if k == 0:
                    ix = cx
                    iy = cy
                elif ring_i < 2 * k + 1:          # bottom row
                    ix = cx - k + ring_i
                    iy = cy - k
                elif ring_i < 4 * k + 2:          # top row
                    ix = cx - k + (ring_i - (2 * k + 1))
                    iy = cy + k
                elif ring_i < 6 * k + 1:          # left column, without corners
                    ix = cx - k
                    iy = cy - k + 1 + (ring_i - (4 * k + 2))
                else:                              # right column, without corners
                    ix = cx + k
                    iy = cy - k + 1 + (ring_i - (6 * k + 1))
                if ix < state[S_MINX] or ix > state[S_MAXX] or iy < state[S_MINY] or iy > state[S_MAXY]:
                    continue
                slot = _slot_of(ix, iy, slot_key, slot_head, state, False)
                if slot < 0:
                    continue
                j = slot_head[slot]
                while j != NO_NODE:
                    # visiting order is not index order: a lower index that is a
                    # hair farther may still tie, so look at those too
                    sq_j = _squared_distance(px, py, centers, j)
                    if s < 0 or sq_j < sq_best or (j < s and (math.sqrt(sq_j) if euclidean else sq_j)
                                                   <= _tie_limit(d_best)):
                        a, d = _activation(sq_j, euclidean)
                        if s < 0 or a > best or (a == best and j < s):
                            best = a
                            s = j
                            d_best = d
                            sq_best = sq_j
                    j = cell_next[j]
            if k >= max_k:
                return s, best
            if s >= 0:
                bound = min(min(px - (cx - k) * h, (cx + k + 1) * h - px),
                            min(py - (cy - k) * h, (cy + k + 1) * h - py)) - slack
                if bound > 0.0:
                    if not euclidean:
                        bound = bound * bound
                    if bound > d_best + 1e-9 * (1.0 + d_best):
                        return s, best
            k += 1
            if (2 * k + 1) * (2 * k + 1) > n_nodes:
                break  # the grid would cost more than a scan from here on
    return _scan_winner(px, py, centers, n_nodes, euclidean, sq)


@njit_inline
def _scan_winner(px, py, centers, n_nodes, euclidean, sq):
    """Step 2 by a scan of every node: the lowest index j whose a_j equals
    max a = a(min_j d_j) (a is monotone in d). Three passes that compile to
    straight-line code, unlike one loop whose "closer than the best so far?"
    branch the processor keeps mispredicting: the squared distances into the
    scratch ``sq`` (a vector loop; centers are stored column by column), their
    minimum (four independent chains), and the first node whose activation
    equals the best one. Only nodes within a hair of the minimum can tie, so
    the last pass divides for those alone."""
    for j in range(n_nodes):
        sq[j] = _squared_distance(px, py, centers, j)
    m0 = sq[0]
    m1 = m0
    m2 = m0
    m3 = m0
    j = 1
    while j + 4 <= n_nodes:
        m0 = min(m0, sq[j])
        m1 = min(m1, sq[j + 1])
        m2 = min(m2, sq[j + 2])
        m3 = min(m3, sq[j + 3])
        j += 4
    while j < n_nodes:
        m0 = min(m0, sq[j])
        j += 1
    best, d_min = _activation(min(min(m0, m1), min(m2, m3)), euclidean)
    bound = _tie_limit(d_min)
    if euclidean:
        bound = bound * bound * (1.0 + 1e-12)  # on the squared distance
    s = 0
    while sq[s] > bound or _activation(sq[s], euclidean)[0] != best:
        s += 1  # stops at the latest at the node of the minimum
    return s, best


@njit_inline
def _has_edge(a, b, edges, links, head):
    k = head[a]
    while k != NO_NODE:
        if edges[k, 0] == a:
            if edges[k, 1] == b:
                return True
            k = links[k, 0]
        else:
            if edges[k, 0] == b:
                return True
            k = links[k, 1]
    return False


@njit_inline
def _connect(a, b, edges, links, head, state):
    """Add the undirected edge a-b unless it exists (never a self-loop)."""
    if a == b or _has_edge(a, b, edges, links, head):
        return
    i = min(a, b)
    j = max(a, b)
    k = state[S_EDGES]
    edges[k, 0] = i
    edges[k, 1] = j
    links[k, 0] = head[i]
    links[k, 1] = head[j]
    head[i] = k
    head[j] = k
    state[S_EDGES] = k + 1


@njit_inline
def _object_value(phi, log_st):
    """Equation (5) of docs/method.md: o = log_{1+s_t}(1 + phi), ``log_st`` = log(1 + s_t)."""
    return math.log(1.0 + phi) / log_st


@njit_inline
def _set_objects(j, acc, obj, log_st):
    for i in range(acc.shape[1]):
        obj[j, i] = _object_value(acc[j, i], log_st)


@njit_inline
def _new_node(p, r, arrays, prm):
    centers, acc, obj, edges, links, head, cell_next, node_slot, slot_key, slot_head, sq, state = arrays
    j = state[S_NODES]
    centers[j, 0] = p[0]
    centers[j, 1] = p[1]
    for i in range(r.shape[0]):
        acc[j, i] = r[i]
    _set_objects(j, acc, obj, prm[P_LOG_ST])
    head[j] = NO_NODE
    if state[S_GRID_OK] == GRID_ACTIVE:
        _grid_insert(j, centers, cell_next, node_slot, slot_key, slot_head, state, prm[P_CELL])
    state[S_NODES] = j + 1
    return j


@njit_inline
def semmap_step(p, r, arrays, prm, emit):
    """Process one sample: equations (1)-(7) of docs/method.md. Returns 1 and fills ``emit`` with o_u on a
    transition, else 0. The caller guarantees room for one node and one edge.

    Examples
    --------
    The estimator :class:`TopologicalMap` holds the arrays and calls this for each
    sample (its ``learn_one``); called directly, it needs room for one more node:

    >>> import numpy as np
    >>> m = TopologicalMap(a_t=0.5, e=0.1, s_t=3)
    >>> m.learn_one([0.0, 0.0], [1.0, 0.0])  # the first node; allocates the arrays
    >>> emit = np.empty(2)
    >>> semmap_step(np.array([5.0, 0.0]), np.array([0.0, 1.0]), *m.kernel_state(), emit)
    1
    >>> emit.tolist()  # o_u of the place left: log_4(1 + 1) = 0.5, equation (5)
    [0.5, 0.0]
    >>> m.n_nodes, m.edges_.tolist()
    (2, [[0, 1]])
    """
    centers, acc, obj, edges, links, head, cell_next, node_slot, slot_key, slot_head, sq, state = arrays
    n_nodes = state[S_NODES]
    if n_nodes == 0:
        state[S_CURRENT] = _new_node(p, r, arrays, prm)
        return 0
    u = state[S_CURRENT]
    s, a_s = _winner(p[0], p[1], centers, n_nodes, prm, cell_next, slot_key, slot_head, sq, state)
    if a_s < prm[P_AT] and n_nodes < prm[P_NMAX]:
        eta = _new_node(p, r, arrays, prm)
        _connect(eta, u, edges, links, head, state)
        for i in range(obj.shape[1]):
            emit[i] = obj[u, i]
        state[S_CURRENT] = eta
        return 1
    s_t = prm[P_ST]
    log_st = prm[P_LOG_ST]
    # Most samples see no object at all (r = 0 leaves phi_s as it is): one
    # branch-free pass over r spares them the update loop.
    seen = False
    for i in range(r.shape[0]):
        seen |= r[i] != 0.0
    for i in range(acc.shape[1] if seen else 0):
        v = acc[s, i] + r[i]
        if v > s_t:
            v = s_t
        # o_si is a function of phi_si alone: recompute it only where phi_si changed
        # (most certainties are 0), which spares most of the logarithms.
        if v != acc[s, i]:
            acc[s, i] = v
            obj[s, i] = _object_value(v, log_st)
    e = prm[P_E]
    centers[s, 0] = centers[s, 0] + e * (p[0] - centers[s, 0])
    centers[s, 1] = centers[s, 1] + e * (p[1] - centers[s, 1])
    _grid_move(s, centers, cell_next, node_slot, slot_key, slot_head, state, prm[P_CELL])
    if s != u:
        _connect(s, u, edges, links, head, state)
        for i in range(obj.shape[1]):
            emit[i] = obj[u, i]
        state[S_CURRENT] = s
        return 1
    return 0


@njit_inline
def has_room(arrays, prm):
    """True if the arrays can take one more node, one more edge and two grid
    cells, and the grid needs no building."""
    centers, acc, obj, edges, links, head, cell_next, node_slot, slot_key, slot_head, sq, state = arrays
    if state[S_NODES] >= centers.shape[0] or state[S_EDGES] >= edges.shape[0]:
        return False
    grid = state[S_GRID_OK]
    if grid == GRID_LATER:
        return state[S_NODES] < prm[P_LINEAR_MAX]  # else: time to build the grid
    return grid == GRID_OFF or 2 * (state[S_SLOTS] + 2) <= slot_head.shape[0]


#: :func:`has_room` as plain Python: the estimator's growth check asks the kernels'
#: own question without the cost of a compiled call.
_has_room_py = getattr(has_room, "py_func", has_room)


@njit
def semmap_run(P, R, start, arrays, prm, emits, n_emitted, emit):
    """Feed samples ``start..`` of (P, R) until done or out of room; returns the
    index of the first sample not processed. Emitted vectors are appended to
    ``emits`` (one row per transition; ``n_emitted[0]`` counts them); ``emit``
    is a scratch vector of length n.

    Examples
    --------
    What :meth:`TopologicalMap.learn_many` runs, growing the arrays whenever it
    stops for room:

    >>> import numpy as np
    >>> m = TopologicalMap(a_t=0.5, e=0.1, s_t=3)
    >>> m.learn_one([0.0, 0.0], [1.0])
    >>> P, R = np.array([[0.5, 0.0], [5.0, 0.0]]), np.array([[0.0], [1.0]])
    >>> emits, n_emitted = np.empty((2, 1)), np.zeros(1, dtype=np.int64)
    >>> semmap_run(P, R, 0, *m.kernel_state(), emits, n_emitted, np.empty(1))
    2
    >>> int(n_emitted[0]), emits[0].tolist()
    (1, [0.5])
    """
    for t in range(start, P.shape[0]):
        if not has_room(arrays, prm):
            return t
        if semmap_step(P[t], R[t], arrays, prm, emit) == 1:
            k = n_emitted[0]
            for i in range(emit.shape[0]):
                emits[k, i] = emit[i]
            n_emitted[0] = k + 1
    return P.shape[0]


# ------------------------------------------------------------------ estimator
@functools.lru_cache(maxsize=256)
def _param_vector(a_t, e, s_t, n_max, distance) -> np.ndarray:
    """The validated parameter vector of the kernels (cached: every map of an
    experiment has the same parameters)."""
    p = validate_semmap_params({"a_t": a_t, "e": e, "s_t": s_t, "n_max": n_max, "distance": distance})
    prm = np.zeros(_PARAM_LEN)
    prm[P_AT] = p["a_t"]
    prm[P_E] = p["e"]
    prm[P_ST] = p["s_t"]
    prm[P_LOG_ST] = math.log(1.0 + p["s_t"])
    prm[P_EUCLID] = 1.0 if p["distance"] == "euclidean" else 0.0
    prm[P_NMAX] = float(p["n_max"]) if p.get("n_max") is not None else 2.0 ** 62
    # Node spacing is about the radius where a = a_t; cells of that size hold a few nodes.
    radius = 1.0 / p["a_t"] - 1.0
    if prm[P_EUCLID] == 0.0:
        radius = math.sqrt(radius)
    prm[P_CELL] = radius if radius > 1e-6 else 1e-6
    prm.setflags(write=False)
    return prm


def _check_saved_map(centers, acc, obj, edges, current, n_obj) -> None:
    """Refuse a saved map whose arrays do not fit together (InputError; the loader
    turns it into ModelFileError). The kernels trust their state: an edge past
    the arrays would make them read out of bounds."""
    k = centers.shape[0]
    if centers.ndim != 2 or centers.shape[1] != 2:
        raise InputError(f"saved map: centers of shape {centers.shape}, expected (K, 2)")
    for name, a in (("accumulators", acc), ("objects", obj)):
        if a.shape != (k, n_obj):
            raise InputError(f"saved map: {name} of shape {a.shape}, expected {(k, n_obj)}")
    for name, a in (("centers", centers), ("accumulators", acc), ("objects", obj)):
        if not np.all(np.isfinite(a)):
            raise InputError(f"saved map: {name} contain NaN or inf")
    if edges.size:
        if edges.min() < 0 or edges.max() >= k or np.any(edges[:, 0] >= edges[:, 1]):
            raise InputError("saved map: an edge is not a pair i < j of existing nodes")
        if np.unique(edges, axis=0).shape[0] != edges.shape[0]:
            raise InputError("saved map: duplicate edges")
    if not (-1 <= current < k) or (k > 0 and current < 0):
        raise InputError(f"saved map: current node {current} outside 0..{k - 1}")


def _filled(shape, value) -> np.ndarray:
    a = np.empty(shape, dtype=np.int64)
    a.fill(value)
    return a


def _reset_bbox(state: np.ndarray) -> None:
    state[S_MINX] = state[S_MINY] = 2 ** 62
    state[S_MAXX] = state[S_MAXY] = -(2 ** 62)


#: The state vector of a new map: no nodes, no current node, the grid not built yet.
_NEW_STATE = np.zeros(_STATE_LEN, dtype=np.int64)
_NEW_STATE[S_CURRENT] = NO_NODE
_NEW_STATE[S_GRID_OK] = GRID_LATER
_reset_bbox(_NEW_STATE)
_NEW_STATE.setflags(write=False)
#: Stand-ins for the grid arrays of a map without a grid (size 0: never written).
_NO_GRID_1D = np.zeros(0, dtype=np.int64)
_NO_GRID_2D = np.zeros((0, 2), dtype=np.int64)


def _grow_rows(a: np.ndarray, rows: int, fill=0) -> np.ndarray:
    """``a`` with ``rows`` rows, the new ones set to ``fill``; keeps a column-major layout."""
    order = "F" if a.ndim == 2 and not a.flags.c_contiguous else "C"
    out = np.full((rows,) + a.shape[1:], fill, dtype=a.dtype, order=order)
    out[: a.shape[0]] = a
    return out


class TopologicalMap(Lockable):
    """SEMMAP topological map with object memory (equations (1)-(7) of docs/method.md).

    Parameters
    ----------
    a_t : float
        Activation threshold in (0, 1]: a sample farther than ``sqrt(1/a_t - 1)``
        from every node creates a new node.
    e : float
        Learning rate of the winner's center.
    s_t : float
        Summation limit of the object accumulators (an integer in the paper).
    n_max : int, optional
        Maximum node count (unbounded by default). At the limit the winner adapts.
    distance : {"squared", "euclidean"}
        ``d_j`` in the activation; squared reproduces the published maps.

    Attributes
    ----------
    n_nodes : int
    centers_ : ndarray (K, 2)
    accumulators_ : ndarray (K, n)
    objects_ : ndarray (K, n)
    edges_ : ndarray (E, 2) of int, ``i < j``, in creation order
    current_node_ : int, the node of the last sample (-1 before any)

    Node ids are creation order and never change. Attribute reads return copies,
    so they stay consistent while another thread keeps learning.

    Examples
    --------
    >>> m = TopologicalMap(a_t=0.5, e=0.1, s_t=2)
    >>> m.learn_one([0.0, 0.0], [1.0, 0.0]) is None      # first node
    True
    >>> m.learn_one([3.0, 0.0], [0.0, 1.0])              # far: new node, emits node 0
    array([0.63092975, 0.        ])
    >>> m.n_nodes, m.edges_.tolist()
    (2, [[0, 1]])
    """

    def __init__(self, a_t, e, s_t, n_max=None, distance="squared"):
        self.a_t = a_t
        self.e = e
        self.s_t = s_t
        self.n_max = n_max
        self.distance = distance

    # -- state ---------------------------------------------------------------
    def _params(self) -> np.ndarray:
        try:
            prm = _param_vector(self.a_t, self.e, self.s_t, self.n_max, self.distance).copy()
        except TypeError:  # an unhashable parameter: let validation name it
            validate_semmap_params({"a_t": self.a_t, "e": self.e, "s_t": self.s_t, "n_max": self.n_max,
                                    "distance": self.distance})
            raise
        prm[P_LINEAR_MAX] = LINEAR_SEARCH_MAX_NODES
        return prm

    def _allocate(self, n_objects: int, capacity: int = 128) -> None:
        self._prm = self._params()
        cap = max(int(capacity), 4)
        if self._prm[P_NMAX] < cap:
            cap = int(self._prm[P_NMAX])
        cap = max(cap, 1)
        # The four grid arrays stay empty until the map outgrows the linear scan
        # (most maps never do): a new map costs a few allocations, not eleven.
        self._arrays = (
            np.zeros((cap, 2), order="F"),           # centers, x then y (vector loops)
            np.zeros((cap, n_objects)),              # accumulators phi
            np.zeros((cap, n_objects)),              # objects o
            np.zeros((2 * cap, 2), dtype=np.int64),  # edges
            np.zeros((2 * cap, 2), dtype=np.int64),  # edge links (next edge of each endpoint)
            _filled(cap, NO_NODE),                   # first edge of each node
            _NO_GRID_1D,                             # grid: next node in the same cell
            _NO_GRID_1D,                             # grid: slot of each node
            _NO_GRID_2D,                             # grid: cell key of each slot
            _NO_GRID_1D,                             # grid: first node of each slot
            np.zeros(cap),                           # scratch: squared distances of a scan
            _NEW_STATE.copy(),
        )
        self._n_objects = n_objects

    def _ensure_room(self) -> None:
        """Grow the arrays (doubling) so that one more step fits."""
        if _has_room_py(self._arrays, self._prm):
            return  # the common case: room for one more step
        centers, acc, obj, edges, links, head, cell_next, node_slot, slot_key, slot_head, sq, state = self._arrays
        n_nodes, n_edges, _, grid, n_slots = state[:S_SLOTS + 1].tolist()
        if n_nodes >= centers.shape[0]:
            cap = 2 * centers.shape[0]
            centers, acc, obj, sq = (_grow_rows(a, cap) for a in (centers, acc, obj, sq))
            head = _grow_rows(head, cap, NO_NODE)
            if cell_next.shape[0]:  # the grid was built
                cell_next = _grow_rows(cell_next, cap, NO_NODE)
                node_slot = _grow_rows(node_slot, cap, -1)
        if n_edges >= edges.shape[0]:
            cap_e = 2 * edges.shape[0]
            edges, links = (_grow_rows(a, cap_e) for a in (edges, links))
        self._arrays = (centers, acc, obj, edges, links, head, cell_next, node_slot, slot_key, slot_head, sq, state)
        if grid == GRID_LATER and n_nodes >= self._prm[P_LINEAR_MAX]:
            self._rebuild_grid(4 * centers.shape[0])
        elif grid == GRID_ACTIVE and 2 * (n_slots + 2) > slot_head.shape[0]:
            # Slots of cells that nodes have left stay in the table; a rebuild
            # keeps only occupied cells, so the table grows with the nodes, not
            # with how far they have drifted.
            self._rebuild_grid(4 * centers.shape[0])
            if 2 * (self._arrays[-1][S_SLOTS] + 2) > self._arrays[9].shape[0]:
                self._rebuild_grid(2 * self._arrays[9].shape[0])

    def _rebuild_grid(self, n_slots: int) -> None:
        """A fresh hash grid of ``n_slots`` (a power of two) from the node centers."""
        centers, acc, obj, edges, links, head, cell_next, node_slot, slot_key, slot_head, sq, state = self._arrays
        n_slots = 1 << max(int(n_slots) - 1, 1).bit_length()
        slot_key = np.zeros((n_slots, 2), dtype=np.int64)
        slot_head = np.full(n_slots, _EMPTY_SLOT, dtype=np.int64)
        cell_next = np.full(centers.shape[0], NO_NODE, dtype=np.int64)
        node_slot = np.full(centers.shape[0], -1, dtype=np.int64)
        state[S_SLOTS] = 0
        state[S_GRID_OK] = GRID_ACTIVE
        _reset_bbox(state)
        _grid_fill(centers, cell_next, node_slot, slot_key, slot_head, state, self._prm[P_CELL])
        self._arrays = (centers, acc, obj, edges, links, head, cell_next, node_slot, slot_key, slot_head, sq, state)

    @property
    def _state(self):
        return self._arrays[-1] if hasattr(self, "_arrays") else None

    @property
    def n_nodes(self) -> int:
        st = self._state
        return 0 if st is None else int(st[S_NODES])

    @property
    def n_edges(self) -> int:
        st = self._state
        return 0 if st is None else int(st[S_EDGES])

    @property
    def n_objects(self) -> int | None:
        """Dimension n of the object vectors (None before the first sample)."""
        return getattr(self, "_n_objects", None)

    def _view(self, index: int, count_at: int, cols: int | None = None) -> np.ndarray:
        with self.lock():
            if not hasattr(self, "_arrays"):
                return np.zeros((0, cols if cols is not None else 0))
            k = int(self._arrays[-1][count_at])
            return self._arrays[index][:k].copy()

    @property
    def centers_(self) -> np.ndarray:
        return self._view(0, S_NODES, 2)

    @property
    def accumulators_(self) -> np.ndarray:
        return self._view(1, S_NODES)

    @property
    def objects_(self) -> np.ndarray:
        return self._view(2, S_NODES)

    @property
    def edges_(self) -> np.ndarray:
        e = self._view(3, S_EDGES, 2)
        return e.astype(np.int64, copy=False)

    @property
    def current_node_(self) -> int:
        st = self._state
        return NO_NODE if st is None else int(st[S_CURRENT])

    # -- for loops that drive the kernels ----------------------------------------
    def make_room(self, n_objects: int) -> None:
        """Allocate the state for ``n_objects``-dimensional vectors (before the
        first sample) and grow it so that one more step of :func:`semmap_step` fits.

        For loops that run the kernels on :meth:`kernel_state` themselves (the
        mapper's fused loop, :func:`semmap.core.mapper.observe_run`): call it,
        holding :meth:`lock`, before each call of such a loop."""
        with self.lock():
            if not hasattr(self, "_arrays"):
                self._allocate(n_objects)
            self._ensure_room()

    def kernel_state(self) -> tuple[tuple, np.ndarray]:
        """``(arrays, parameters)``: the live state the kernels of this module work on
        (not copies), valid until the next :meth:`make_room`; the caller holds :meth:`lock`.

        Examples
        --------
        >>> m = TopologicalMap(a_t=0.5, e=0.1, s_t=5)
        >>> m.make_room(2)
        >>> arrays, prm = m.kernel_state()
        >>> semmap_step(np.array([0.0, 0.0]), np.array([1.0, 0.0]), arrays, prm, np.empty(2)), m.n_nodes
        (0, 1)
        """
        return self._arrays, self._prm

    def object_vector(self, node: int) -> np.ndarray:
        """A copy of the object vector o_j of one node (``objects_[node]`` without copying the rest)."""
        with self.lock():
            if not 0 <= node < self.n_nodes:
                raise InputError(f"node {node!r}: the map has nodes 0..{self.n_nodes - 1}")
            return self._arrays[2][node].copy()

    # -- learning -------------------------------------------------------------
    def _check_objects(self, r, matrix=False):
        dim = self.n_objects
        return as_certainty_matrix(r, dim) if matrix else as_certainties(r, dim)

    def learn_one(self, position, objects):
        """Process one sample; return a copy of the emitted object vector o_u on a
        transition (the place just left), else None."""
        p = as_position(position)
        r = self._check_objects(objects)
        with self.lock():
            if not hasattr(self, "_arrays"):
                self._allocate(r.shape[0])
            self._ensure_room()
            emit = np.empty(r.shape[0])
            if semmap_step(p, r, self._arrays, self._prm, emit) == 1:
                return emit
            return None

    def learn_many(self, positions, objects) -> np.ndarray:
        """Process samples in order (same result as ``learn_one`` on each);
        return the emitted object vectors, one row per transition."""
        P = as_positions(positions)
        R = self._check_objects(objects, matrix=True)
        if P.shape[0] != R.shape[0]:
            raise InputError(f"positions and objects: {P.shape[0]} positions but {R.shape[0]} object rows")
        with self.lock():
            if not hasattr(self, "_arrays"):
                self._allocate(R.shape[1])
            emits = np.empty((P.shape[0], R.shape[1]))
            n_emitted = np.zeros(1, dtype=np.int64)
            scratch = np.empty(R.shape[1])
            t = 0
            while t < P.shape[0]:
                self._ensure_room()
                t = semmap_run(P, R, t, self._arrays, self._prm, emits, n_emitted, scratch)
            return emits[: n_emitted[0]].copy()

    def nearest_node(self, position) -> int:
        """The winner node for ``position`` (equation (2) of docs/method.md), without learning."""
        p = as_position(position)
        with self.lock():
            if self.n_nodes == 0:
                from ..exceptions import NotFittedError

                raise NotFittedError("the map has no nodes yet")
            centers, acc, obj, edges, links, head, cell_next, node_slot, slot_key, slot_head, sq, state = self._arrays
            s, _ = _winner(p[0], p[1], centers, state[S_NODES], self._prm, cell_next, slot_key, slot_head, sq, state)
            return int(s)

    # -- export / persistence ---------------------------------------------------
    def to_networkx(self):
        """The map as a :class:`networkx.Graph`: node attributes ``pos`` (x, y) and
        ``objects`` (the object vector), in node-id order."""
        import networkx as nx

        with self.lock():
            centers, objects, edges = self.centers_, self.objects_, self.edges_
        g = nx.Graph()
        for j in range(centers.shape[0]):
            g.add_node(j, pos=(float(centers[j, 0]), float(centers[j, 1])), objects=objects[j].copy())
        g.add_edges_from((int(a), int(b)) for a, b in edges)
        return g

    def get_state(self) -> dict:
        """Learned state as plain arrays (see :mod:`semmap.core.persistence`)."""
        with self.lock():
            return {
                "centers": self.centers_,
                "accumulators": self.accumulators_,
                "objects": self.objects_,
                "edges": self.edges_,
                "current": np.array([self.current_node_], dtype=np.int64),
                "n_objects": np.array([-1 if self.n_objects is None else self.n_objects], dtype=np.int64),
            }

    def set_state(self, st: dict) -> "TopologicalMap":
        """Restore state saved by :meth:`get_state` (rebuilding derived indexes)."""
        n_obj = int(np.asarray(st["n_objects"])[0])
        with self.lock():
            if n_obj < 0:
                self.__dict__.pop("_arrays", None)
                self.__dict__.pop("_n_objects", None)
                return self
            centers = np.asarray(st["centers"], dtype=np.float64)
            k = centers.shape[0]
            edges = np.asarray(st["edges"], dtype=np.int64).reshape(-1, 2)
            _check_saved_map(centers, np.asarray(st["accumulators"]), np.asarray(st["objects"]), edges,
                             int(np.asarray(st["current"])[0]), n_obj)
            self._allocate(n_obj, capacity=max(128, k + 1))
            arr = self._arrays
            while arr[3].shape[0] <= edges.shape[0]:
                arr = arr[:3] + (_grow_rows(arr[3], 2 * arr[3].shape[0]), _grow_rows(arr[4], 2 * arr[4].shape[0])) + arr[5:]
            self._arrays = arr
            arr[0][:k] = centers
            arr[1][:k] = st["accumulators"]
            arr[2][:k] = st["objects"]
            state = arr[-1]
            state[S_NODES] = k
            _connect_all(np.ascontiguousarray(edges), arr[3], arr[4], arr[5], state)  # rebuilds the lists
            state[S_CURRENT] = int(np.asarray(st["current"])[0])
            if k >= self._prm[P_LINEAR_MAX]:
                self._rebuild_grid(max(4 * arr[0].shape[0], 4 * k))
            return self

    def __repr__(self) -> str:
        return (f"TopologicalMap(a_t={self.a_t!r}, e={self.e!r}, s_t={self.s_t!r}, "
                f"n_max={self.n_max!r}, distance={self.distance!r})")
