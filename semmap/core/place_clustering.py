"""OLARFDSSOM: on-line subspace clustering SOM of time-varying structure (equations (8)-(17) of docs/method.md).

Each node ``j`` has a center ``c_j``, a distance vector ``delta_j``, a relevance
vector ``w_j`` (all in R^m), a win counter ``wins_j`` and a unique id never reused.
The rules below are equations (8)-(17) of docs/method.md.

* relevance-weighted distance ``D_w(x, c_j) = sqrt(sum_i w_ji (x_i - c_ji)^2)``;
* activation ``ac_j = S_j / (S_j + D_w(x, c_j) + epsilon)``, ``S_j = sum_i w_ji``;
* neighbours: ``||w_i - w_j|| < c sqrt(m)``, evaluated when a node is inserted
  (against every other node) and for all pairs after each removal step;
* adapting node ``j`` toward ``x`` with rate ``e`` (``e_b`` winner, ``e_n`` neighbours):
  ``delta_j := (1 - e beta) delta_j + e beta |x - c_j|``;
  ``w_ji := 1 / (1 + exp((delta_ji - mean(delta_j)) / (s (max(delta_j) - min(delta_j)))))``
  (``w_j := 1`` when max = min); ``c_j := c_j + e (x - c_j)``;
* training one pattern: empty map -> first node, ``nwins := 1``. Otherwise the
  winner ``s = argmax ac_j``; if ``ac_s < a_t`` and fewer than ``n_max`` nodes, a
  new node (``c = x, delta = 0, w = 1, wins = floor(lp nwins)``) connected by the
  rule; else adapt ``s`` (``e_b``) and its neighbours (``e_n``), ``wins_s += 1``.
  Then if ``nwins >= maxcomp``: remove the nodes with ``wins < lp maxcomp``
  (never the last one: if all would go, the one with most wins stays),
  recompute all connections, ``nwins := 0`` -- win counters are *not* reset.
  Finally ``nwins += 1``;
* clustering: the cluster of ``x`` is the id of its winner; nothing adapts.

Numerics: the relevance rule is scale-invariant in delta, so a last-bit
difference can flip a node between ``w = 1`` and sigmoid values. Every sum here
is an explicit left-to-right loop and every function comes from :mod:`math`, so
the compiled and the pure-Python paths perform the same operations in the same
order and agree bit for bit.
"""
from __future__ import annotations

import math

import numpy as np

from ..exceptions import InputError, NotFittedError
from ..kernels.jit import njit, njit_inline
from .config import validate_olarfdssom_params
from .locking import Lockable
from .validation import as_matrix, as_vector

__all__ = ["OLARFDSSOM", "som_learn_step", "som_learn_run", "som_predict"]

# int64 state vector: node count, nwins, next id to hand out
I_NODES, I_NWINS, I_NEXT_ID = range(3)
# float64 parameter vector
(Q_AT, Q_LP, Q_BETA, Q_MAXCOMP, Q_EB, Q_EN, Q_S, Q_C, Q_NMAX, Q_EPS, Q_CONN) = range(11)
_PARAM_LEN = 11


@njit_inline
def _activation(s_j, d2_j, eps):
    """Equation (9) of docs/method.md: ac_j = S_j / (S_j + D_w(x, c_j) + epsilon), from S_j and D_w^2."""
    return s_j / (s_j + math.sqrt(d2_j) + eps)


@njit_inline
def _activation_pair(x, centers, w, j, k, eps):
    """(ac_j, ac_k) by equations (8) and (9) of docs/method.md: S_j = sum_i w_ji and
    D_w(x, c_j)^2 = sum_i w_ji (x_i - c_ji)^2.

    Two nodes per loop: each node's sums run left to right (the same bits as
    one node at a time), and the processor gets two independent chains of
    additions instead of one whose latency it must wait out. ``k = j`` gives
    one node."""
    s_j = 0.0
    d2_j = 0.0
    s_k = 0.0
    d2_k = 0.0
    for i in range(x.shape[0]):
        s_j += w[j, i]
        diff = x[i] - centers[j, i]
        d2_j += w[j, i] * (diff * diff)
        s_k += w[k, i]
        diff = x[i] - centers[k, i]
        d2_k += w[k, i] * (diff * diff)
    return _activation(s_j, d2_j, eps), _activation(s_k, d2_k, eps)


@njit_inline
def _winner(x, centers, w, n_nodes, eps):
    """Equation (10) of docs/method.md: s = argmax_j ac_j (the lowest index on ties) and ac_s; nodes are
    evaluated two at a time, compared in index order."""
    best = -1.0
    s = -1
    j = 0
    while j + 1 < n_nodes:
        a, b = _activation_pair(x, centers, w, j, j + 1, eps)
        if a > best:
            best = a
            s = j
        if b > best:
            best = b
            s = j + 1
        j += 2
    if j < n_nodes:
        a, _ = _activation_pair(x, centers, w, j, j, eps)
        if a > best:
            best = a
            s = j
    return s, best


@njit_inline
def _neighbours(w, i, j, threshold):
    """The connection rule, equation (11) of docs/method.md: ||w_i - w_j|| < c sqrt(m)."""
    d2 = 0.0
    for k in range(w.shape[1]):
        diff = w[i, k] - w[j, k]
        d2 += diff * diff
    return math.sqrt(d2) < threshold


@njit_inline
def _adapt(x, centers, delta, w, j, e, beta, s):
    """Move node j toward x with rate e: delta, then relevances, then center
    (equations (12), (13), (14) of docs/method.md)."""
    m = x.shape[0]
    eb = e * beta
    keep = 1.0 - eb
    for i in range(m):
        delta[j, i] = keep * delta[j, i] + eb * abs(x[i] - centers[j, i])
    d_max = delta[j, 0]
    d_min = delta[j, 0]
    total = 0.0
    for i in range(m):
        v = delta[j, i]
        if v > d_max:
            d_max = v
        if v < d_min:
            d_min = v
        total += v
    mean = total / m
    spread = s * (d_max - d_min)
    if spread == 0.0:  # max = min (the product only vanishes there, or below 1e-308)
        for i in range(m):
            w[j, i] = 1.0
    else:
        # Dimensions whose delta is exactly 0 (objects never seen at the node's
        # places: most of them) share one relevance, computed once: the same
        # operations on the same inputs, so the same bits, at a fraction of the exps.
        w_zero = -1.0
        for i in range(m):
            d = delta[j, i]
            if d == 0.0 and w_zero >= 0.0:
                w[j, i] = w_zero
                continue
            z = (d - mean) / spread
            # exp overflows past 709.78: the sigmoid is then 0 to double precision
            wi = 0.0 if z > 709.0 else 1.0 / (1.0 + math.exp(z))
            w[j, i] = wi
            if d == 0.0:
                w_zero = wi
    for i in range(m):
        centers[j, i] = centers[j, i] + e * (x[i] - centers[j, i])


@njit_inline
def _init_node(x, centers, delta, w, wins, ids, istate, j, n_wins):
    for i in range(x.shape[0]):
        centers[j, i] = x[i]
        delta[j, i] = 0.0
        w[j, i] = 1.0
    wins[j] = n_wins
    ids[j] = istate[I_NEXT_ID]
    istate[I_NEXT_ID] += 1


@njit_inline
def _remove_losers(centers, delta, w, wins, ids, adj, istate, prm):
    """The removal step, equation (16) of docs/method.md: remove every node with
    wins < lp*maxcomp (never the last), then reconnect all."""
    n = istate[I_NODES]
    limit = prm[Q_LP] * prm[Q_MAXCOMP]
    kept = 0
    for j in range(n):
        if wins[j] >= limit:
            kept += 1
    keep_only = -1
    if kept == 0:  # all would go: the one with most wins (the first of them) stays
        keep_only = 0
        for j in range(1, n):
            if wins[j] > wins[keep_only]:
                keep_only = j
    t = 0
    for j in range(n):
        if (keep_only < 0 and wins[j] >= limit) or j == keep_only:
            if t != j:
                for i in range(centers.shape[1]):
                    centers[t, i] = centers[j, i]
                    delta[t, i] = delta[j, i]
                    w[t, i] = w[j, i]
                wins[t] = wins[j]
                ids[t] = ids[j]
            t += 1
    istate[I_NODES] = t
    threshold = prm[Q_CONN]
    for i in range(t):
        adj[i, i] = False
        for j in range(i + 1, t):
            c = _neighbours(w, i, j, threshold)
            adj[i, j] = c
            adj[j, i] = c


@njit_inline
def som_learn_step(x, arrays, prm):
    """Train on one pattern: equations (10), (15) and (16) of docs/method.md. Returns the index of the node that won or
    was inserted, before any removal. The caller guarantees room for one node.

    Examples
    --------
    The estimator :class:`OLARFDSSOM` holds the arrays and calls this for each
    pattern (its ``learn_one``):

    >>> import numpy as np
    >>> som = OLARFDSSOM(a_t=0.9, lp=0.1, beta=0.1, maxcomp=100, e_b=0.1, e_n=0.01, s=0.05, c=0.1)
    >>> som.learn_one([0.0, 0.0])  # the first node; allocates the arrays
    >>> som_learn_step(np.array([1.0, 1.0]), *som.kernel_state())  # far: a new node (15)
    1
    >>> som_learn_step(np.array([0.95, 1.0]), *som.kernel_state())  # near node 1: it adapts
    1
    >>> som.cluster_ids_.tolist(), som.wins_.tolist()
    ([0, 1], [0, 1])
    """
    centers, delta, w, wins, ids, adj, istate = arrays
    n = istate[I_NODES]
    if n == 0:
        _init_node(x, centers, delta, w, wins, ids, istate, 0, 0)
        adj[0, 0] = False
        istate[I_NODES] = 1
        istate[I_NWINS] = 1
        return 0
    s, a_s = _winner(x, centers, w, n, prm[Q_EPS])
    if a_s < prm[Q_AT] and n < prm[Q_NMAX]:
        _init_node(x, centers, delta, w, wins, ids, istate, n, int(math.floor(prm[Q_LP] * istate[I_NWINS])))
        threshold = prm[Q_CONN]
        adj[n, n] = False
        for j in range(n):
            c = _neighbours(w, n, j, threshold)
            adj[n, j] = c
            adj[j, n] = c
        istate[I_NODES] = n + 1
        result = n
    else:
        _adapt(x, centers, delta, w, s, prm[Q_EB], prm[Q_BETA], prm[Q_S])
        for j in range(n):
            if adj[s, j]:
                _adapt(x, centers, delta, w, j, prm[Q_EN], prm[Q_BETA], prm[Q_S])
        wins[s] += 1
        result = s
    if istate[I_NWINS] >= prm[Q_MAXCOMP]:
        _remove_losers(centers, delta, w, wins, ids, adj, istate, prm)
        istate[I_NWINS] = 0
    istate[I_NWINS] += 1
    return result


@njit
def som_learn_run(X, start, arrays, prm):
    """Train on rows ``start..`` of X until done or out of room; returns the
    index of the first row not processed.

    Examples
    --------
    >>> import numpy as np
    >>> som = OLARFDSSOM(a_t=0.9, lp=0.1, beta=0.1, maxcomp=100, e_b=0.1, e_n=0.01, s=0.05, c=0.1)
    >>> som.learn_one([0.0, 0.0])
    >>> som_learn_run(np.array([[1.0, 1.0], [0.0, 0.1]]), 0, *som.kernel_state())
    2
    >>> som.n_clusters_
    2
    """
    capacity = arrays[0].shape[0]
    istate = arrays[6]
    for t in range(start, X.shape[0]):
        if istate[I_NODES] >= capacity and capacity < prm[Q_NMAX]:
            return t
        som_learn_step(X[t], arrays, prm)
    return X.shape[0]


@njit
def som_predict(X, arrays, prm, out):
    """Cluster ids of the rows of X (the winner's id, equation (17) of docs/method.md);
    nothing adapts.

    Examples
    --------
    >>> import numpy as np
    >>> som = OLARFDSSOM(a_t=0.9, lp=0.1, beta=0.1, maxcomp=100, e_b=0.1, e_n=0.01, s=0.05, c=0.1)
    >>> _ = som.partial_fit([[0.0, 0.0], [1.0, 1.0]])
    >>> out = np.empty(2, dtype=np.int64)
    >>> som_predict(np.array([[0.9, 1.0], [0.1, 0.0]]), *som.kernel_state(), out)
    >>> out.tolist()
    [1, 0]
    """
    centers, delta, w, wins, ids, adj, istate = arrays
    for t in range(X.shape[0]):
        s, _ = _winner(X[t], centers, w, istate[I_NODES], prm[Q_EPS])
        out[t] = ids[s]


def _check_saved_model(st: dict, k: int, m: int) -> None:
    """Refuse saved state whose arrays do not fit together (InputError)."""
    counters = np.asarray(st["counters"])
    if counters.shape != (3,) or k < 0 or counters[I_NWINS] < 0:
        raise InputError("saved place model: bad counters")
    for name in ("centers", "distances", "relevances"):
        a = np.asarray(st[name])
        if a.shape != (k, m):
            raise InputError(f"saved place model: {name} of shape {a.shape}, expected {(k, m)}")
        if not np.all(np.isfinite(a)):
            raise InputError(f"saved place model: {name} contain NaN or inf")
    w = np.asarray(st["relevances"])
    if w.size and (w.min() < 0.0 or w.max() > 1.0):
        raise InputError("saved place model: relevances outside [0, 1]")
    wins, ids = np.asarray(st["wins"]), np.asarray(st["ids"])
    if wins.shape != (k,) or ids.shape != (k,) or (k and wins.min() < 0):
        raise InputError("saved place model: wins / ids do not match the node count")
    if np.unique(ids).size != k or (k and (ids.min() < 0 or ids.max() >= counters[I_NEXT_ID])):
        raise InputError("saved place model: cluster ids not unique or beyond the next id")
    nb = np.asarray(st["neighbors"])
    if nb.shape != (k, k) or nb.dtype != np.bool_ or not np.array_equal(nb, nb.T) or (k and nb.diagonal().any()):
        raise InputError("saved place model: connections not a symmetric (K, K) boolean matrix")


def _grow(a: np.ndarray, rows: int) -> np.ndarray:
    out = np.zeros((rows,) + a.shape[1:], dtype=a.dtype)
    out[: a.shape[0]] = a
    return out


class OLARFDSSOM(Lockable):
    """On-line Local Adaptive Receptive Field Dimension Selective SOM (equations (8)-(17) of docs/method.md).

    A streaming subspace-clustering estimator: ``learn_one`` / ``partial_fit``
    train, ``predict_one`` / ``predict`` cluster without adapting. Predictions
    from other threads while one thread trains are safe and always see a
    complete model state.

    Parameters
    ----------
    a_t : float
        Activation threshold: a pattern whose best activation is below it
        creates a node.
    lp : float
        Lowest cluster percentage: nodes with fewer than ``lp * maxcomp`` wins
        are removed at each removal step; new nodes start with
        ``floor(lp * nwins)`` wins.
    beta : float
        Relevance (distance vector) learning rate.
    maxcomp : float
        Competitions between removal steps.
    e_b, e_n : float
        Learning rates of the winner and of its neighbours.
    s : float
        Relevance smoothness (> 0).
    c : float
        Connection threshold: neighbours if ``||w_i - w_j|| < c sqrt(m)``.
    n_max : int
        Maximum node count.
    epsilon : float
        The small constant in the activation's denominator.

    Attributes
    ----------
    centers_, distances_, relevances_ : ndarray (K, m)
        ``c``, ``delta`` and ``w`` of every node, in node order.
    wins_ : ndarray (K,) of int
    cluster_ids_ : ndarray (K,) of int, unique, never reused
    n_clusters_ : int
    neighbors_ : ndarray (K, K) of bool, the symmetric connection matrix
    n_wins_ : int, competitions since the last removal step

    Examples
    --------
    >>> som = OLARFDSSOM(a_t=0.9, lp=0.1, beta=0.1, maxcomp=100, e_b=0.1, e_n=0.01, s=0.05, c=0.1)
    >>> som.learn_one([0.0, 1.0])
    >>> som.learn_one([1.0, 0.0])          # far from node 0: a second cluster
    >>> som.n_clusters_, som.predict_one([0.9, 0.1])
    (2, 1)
    """

    def __init__(self, a_t, lp, beta, maxcomp, e_b, e_n, s, c, n_max=10000, epsilon=1e-7):
        self.a_t = a_t
        self.lp = lp
        self.beta = beta
        self.maxcomp = maxcomp
        self.e_b = e_b
        self.e_n = e_n
        self.s = s
        self.c = c
        self.n_max = n_max
        self.epsilon = epsilon

    @classmethod
    def from_config(cls, params: dict) -> "OLARFDSSOM":
        """Build from a parameter mapping such as ``get_config("A").olarfdssom``."""
        p = validate_olarfdssom_params(params)
        return cls(**p)

    def get_params(self) -> dict:
        return {k: getattr(self, k) for k in
                ("a_t", "lp", "beta", "maxcomp", "e_b", "e_n", "s", "c", "n_max", "epsilon")}

    # -- state ---------------------------------------------------------------
    def _param_vector(self, m: int) -> np.ndarray:
        p = validate_olarfdssom_params({k: v for k, v in self.get_params().items() if v is not None})
        prm = np.zeros(_PARAM_LEN)
        prm[Q_AT], prm[Q_LP], prm[Q_BETA], prm[Q_MAXCOMP] = p["a_t"], p["lp"], p["beta"], p["maxcomp"]
        prm[Q_EB], prm[Q_EN], prm[Q_S], prm[Q_C] = p["e_b"], p["e_n"], p["s"], p["c"]
        prm[Q_NMAX] = float(p.get("n_max") or 10000)
        prm[Q_EPS] = float(p["epsilon"]) if p.get("epsilon") is not None else 1e-7
        prm[Q_CONN] = p["c"] * math.sqrt(m)
        return prm

    def _allocate(self, m: int, capacity: int = 16) -> None:
        self._prm = self._param_vector(m)
        cap = int(min(max(capacity, 2), self._prm[Q_NMAX]))
        self._arrays = (
            np.zeros((cap, m)),                 # centers c
            np.zeros((cap, m)),                 # distance vectors delta
            np.ones((cap, m)),                  # relevances w
            np.zeros(cap, dtype=np.int64),      # wins
            np.zeros(cap, dtype=np.int64),      # cluster ids
            np.zeros((cap, cap), dtype=np.bool_),  # connections
            np.zeros(3, dtype=np.int64),        # node count, nwins, next id
        )
        self._dim = m

    def _ensure_room(self) -> None:
        centers, delta, w, wins, ids, adj, istate = self._arrays
        cap = centers.shape[0]
        if istate[I_NODES] < cap or cap >= self._prm[Q_NMAX]:
            return
        new = int(min(2 * cap, self._prm[Q_NMAX]))
        adj2 = np.zeros((new, new), dtype=np.bool_)
        adj2[:cap, :cap] = adj
        w2 = np.ones((new, w.shape[1]))
        w2[:cap] = w
        self._arrays = (_grow(centers, new), _grow(delta, new), w2, _grow(wins, new), _grow(ids, new), adj2, istate)

    @property
    def n_features_in_(self) -> int | None:
        return getattr(self, "_dim", None)

    @property
    def n_clusters_(self) -> int:
        a = self.__dict__.get("_arrays")
        return 0 if a is None else int(a[6][I_NODES])

    @property
    def n_wins_(self) -> int:
        a = self.__dict__.get("_arrays")
        return 0 if a is None else int(a[6][I_NWINS])

    def _view(self, index: int) -> np.ndarray:
        with self.lock():
            a = self.__dict__.get("_arrays")
            if a is None:
                raise NotFittedError("OLARFDSSOM has not learned anything yet")
            k = int(a[6][I_NODES])
            v = a[index][:k]
            return (v[:, :k] if index == 5 else v).copy()

    centers_ = property(lambda self: self._view(0), doc="Node centers c (K, m).")
    distances_ = property(lambda self: self._view(1), doc="Distance vectors delta (K, m).")
    relevances_ = property(lambda self: self._view(2), doc="Relevance vectors w (K, m).")
    wins_ = property(lambda self: self._view(3), doc="Win counters (K,).")
    cluster_ids_ = property(lambda self: self._view(4), doc="Unique cluster ids (K,).")
    neighbors_ = property(lambda self: self._view(5), doc="Connection matrix (K, K).")

    # -- for loops that drive the kernels ----------------------------------------
    def make_room(self, m: int) -> None:
        """Allocate the state for ``m``-dimensional patterns (before the first one)
        and grow it so that one more step of :func:`som_learn_step` fits (up to ``n_max``
        nodes).

        For loops that run the kernels on :meth:`kernel_state` themselves (the
        mapper's fused loop, :func:`semmap.core.mapper.observe_run`): call it,
        holding :meth:`lock`, before each call of such a loop."""
        with self.lock():
            if self.n_features_in_ is None:
                self._allocate(m)
            self._ensure_room()

    def kernel_state(self) -> tuple[tuple, np.ndarray]:
        """``(arrays, parameters)``: the live state the kernels of this module work on
        (not copies), valid until the next :meth:`make_room`; the caller holds :meth:`lock`.

        Examples
        --------
        >>> som = OLARFDSSOM(a_t=0.9, lp=0.1, beta=0.1, maxcomp=10, e_b=0.1, e_n=0.01, s=0.05, c=0.1)
        >>> som.make_room(2)
        >>> som_learn_step(np.array([1.0, 0.0]), *som.kernel_state())  # the first node: node 0
        0
        >>> som.n_clusters_
        1
        """
        return self._arrays, self._prm

    # -- learning -------------------------------------------------------------
    def learn_one(self, x) -> None:
        """Train on one pattern."""
        v = as_vector(x, "x", dim=self.n_features_in_)
        with self.lock():
            if self.n_features_in_ is None:
                self._allocate(v.shape[0])
            self._ensure_room()
            som_learn_step(v, self._arrays, self._prm)

    def partial_fit(self, X, y=None) -> "OLARFDSSOM":
        """Train on the rows of X in order (same result as ``learn_one`` on each)."""
        X = as_matrix(X, "X", dim=self.n_features_in_)
        with self.lock():
            if self.n_features_in_ is None:
                self._allocate(X.shape[1])
            t = 0
            while t < X.shape[0]:
                self._ensure_room()
                t = som_learn_run(X, t, self._arrays, self._prm)
            return self

    def fit(self, X, y=None) -> "OLARFDSSOM":
        """Forget everything, then train on the rows of X in order."""
        X = as_matrix(X, "X")
        self._param_vector(X.shape[1])  # bad parameters must not cost the current model
        with self.lock():
            self.__dict__.pop("_arrays", None)
            self.__dict__.pop("_dim", None)
            return self.partial_fit(X)

    def predict_one(self, x) -> int:
        """Cluster id of one pattern (its winner's id)."""
        v = as_vector(x, "x", dim=self.n_features_in_)
        return int(self.predict(v[None, :])[0])

    def predict(self, X) -> np.ndarray:
        """Cluster ids of the rows of X; the model does not change."""
        with self.lock():
            if self.n_features_in_ is None or self.n_clusters_ == 0:
                raise NotFittedError("OLARFDSSOM has not learned anything yet")
            X = as_matrix(X, "X", dim=self.n_features_in_, allow_empty=True)
            out = np.empty(X.shape[0], dtype=np.int64)
            som_predict(X, self._arrays, self._prm, out)
            return out

    # -- persistence -----------------------------------------------------------
    def get_state(self) -> dict:
        with self.lock():
            if self.n_features_in_ is None:
                return {"dim": np.array([-1], dtype=np.int64)}
            a = self._arrays
            k = int(a[6][I_NODES])
            return {
                "dim": np.array([self._dim], dtype=np.int64),
                "centers": a[0][:k].copy(), "distances": a[1][:k].copy(), "relevances": a[2][:k].copy(),
                "wins": a[3][:k].copy(), "ids": a[4][:k].copy(), "neighbors": a[5][:k, :k].copy(),
                "counters": a[6].copy(),
            }

    def set_state(self, st: dict) -> "OLARFDSSOM":
        with self.lock():
            dim = int(np.asarray(st["dim"])[0])
            if dim >= 0:  # checked before anything is dropped: a refused state leaves the model as it was
                counters = np.asarray(st["counters"])
                k = int(counters[I_NODES]) if counters.shape == (3,) else -1
                _check_saved_model(st, k, dim)
            self.__dict__.pop("_arrays", None)
            self.__dict__.pop("_dim", None)
            if dim < 0:
                return self
            self._allocate(dim, capacity=max(16, k + 1))
            a = self._arrays
            a[0][:k], a[1][:k], a[2][:k] = st["centers"], st["distances"], st["relevances"]
            a[3][:k], a[4][:k] = st["wins"], st["ids"]
            a[5][:k, :k] = st["neighbors"]
            a[6][:] = st["counters"]
            return self

    def __repr__(self) -> str:
        args = ", ".join(f"{k}={v!r}" for k, v in self.get_params().items())
        return f"OLARFDSSOM({args})"
