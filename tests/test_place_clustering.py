"""OLARFDSSOM, the on-line subspace-clustering SOM (equations (8)-(17) of docs/method.md).

Hand-computed cases for every equation (the arithmetic is in the comments),
hypothesis invariants, concurrent predict while training, input validation.
"""
from __future__ import annotations

import math
import threading
import time

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from semmap import InputError, NotFittedError, OLARFDSSOM

BASE = dict(a_t=0.5, lp=0.1, beta=0.2, maxcomp=1000, e_b=0.5, e_n=0.25, s=0.1, c=0.1)


# ----------------------------------------------------------------------- helpers


def same_bits(a, b) -> bool:
    a = np.asarray(a)
    b = np.asarray(b)
    return a.dtype == b.dtype and a.shape == b.shape and a.tobytes() == b.tobytes()


def states_equal(s1: dict, s2: dict) -> bool:
    return s1.keys() == s2.keys() and all(same_bits(s1[k], s2[k]) for k in s1)


def som(**kw):
    return OLARFDSSOM(**{**BASE, **kw})


def with_state(model, centers, relevances, wins, ids, neighbors=None, distances=None, nwins=1, next_id=None):
    """Put ``model`` in a hand-made state (node order = row order)."""
    centers = np.asarray(centers, dtype=np.float64)
    k, m = centers.shape
    if neighbors is None:
        neighbors = np.zeros((k, k), dtype=bool)
    model.set_state({
        "dim": np.array([m], dtype=np.int64),
        "centers": centers,
        "distances": np.zeros((k, m)) if distances is None else np.asarray(distances, dtype=np.float64),
        "relevances": np.asarray(relevances, dtype=np.float64),
        "wins": np.asarray(wins, dtype=np.int64),
        "ids": np.asarray(ids, dtype=np.int64),
        "neighbors": np.asarray(neighbors, dtype=bool),
        "counters": np.array([k, nwins, (max(ids) + 1) if next_id is None else next_id], dtype=np.int64),
    })
    return model


def ref_adapt(c, delta, x, e, beta, s):
    """The adaptation (12)-(14) of docs/method.md, written from the formulas (numpy, independent of the kernel)."""
    c, delta, x = (np.asarray(v, dtype=np.float64) for v in (c, delta, x))
    delta = (1 - e * beta) * delta + e * beta * np.abs(x - c)
    if delta.max() == delta.min():
        w = np.ones_like(delta)
    else:
        w = 1.0 / (1.0 + np.exp((delta - delta.mean()) / (s * (delta.max() - delta.min()))))
    c = c + e * (x - c)
    return c, delta, w


def ref_activation(x, c, w, eps=1e-7):
    x, c, w = (np.asarray(v, dtype=np.float64) for v in (x, c, w))
    S = w.sum()
    return S / (S + math.sqrt(np.sum(w * (x - c) ** 2)) + eps)


# ----------------------------------------------------------------- first pattern


def test_first_pattern_creates_one_node():
    m = som(maxcomp=0.5)  # "done": no removal step on the first pattern even with a tiny maxcomp
    m.learn_one([0.3, 0.7])
    assert m.n_clusters_ == 1 and m.n_wins_ == 1
    assert m.centers_.tolist() == [[0.3, 0.7]]
    assert m.distances_.tolist() == [[0.0, 0.0]]
    assert m.relevances_.tolist() == [[1.0, 1.0]]
    assert m.wins_.tolist() == [0] and m.cluster_ids_.tolist() == [0]
    assert m.neighbors_.tolist() == [[False]]
    assert m.n_features_in_ == 2


# --------------------------------------------------------------------- activation


def test_activation_includes_epsilon():
    # node c = (0,0), w = (1,1); x = (3,4): D_w = sqrt(9 + 16) = 5, S = 2
    # ac = 2 / (2 + 5 + 1e-7) = 0.28571428163 (2/7 = 0.28571428571 without epsilon)
    ac = 2.0 / (7.0 + 1e-7)
    assert ac == pytest.approx(ref_activation([3, 4], [0, 0], [1, 1]), rel=1e-15)
    # a_t between ac and 2/7: only the epsilon makes ac < a_t -> insertion
    m = som(a_t=2.0 / 7.0 - 2e-9)
    m.learn_one([0.0, 0.0])
    m.learn_one([3.0, 4.0])
    assert m.n_clusters_ == 2 and m.centers_[1].tolist() == [3.0, 4.0]
    # a_t just below ac -> the winner adapts
    m = som(a_t=ac - 2e-9)
    m.learn_one([0.0, 0.0])
    m.learn_one([3.0, 4.0])
    assert m.n_clusters_ == 1 and m.wins_.tolist() == [1]
    # with epsilon = 0, a_t = 2/7 gives ac = a_t exactly: not below -> adapt
    m = som(a_t=2.0 / 7.0, epsilon=0.0)
    m.learn_one([0.0, 0.0])
    m.learn_one([3.0, 4.0])
    assert m.n_clusters_ == 1


def test_activation_is_relevance_weighted():
    # node 0: c = (0,0), w = (1, 0.01); node 1: c = (1,1), w = (1,1); x = (0, 2)
    #   node 0: D_w = sqrt(1*0 + 0.01*4) = 0.2,  S = 1.01, ac = 1.01 / 1.2100001   = 0.83471
    #   node 1: D_w = sqrt(1 + 1)        = 1.414, S = 2,    ac = 2 / 3.4142136     = 0.58579
    # node 0 wins although it is farther in plain Euclidean distance (2 vs 1.414)
    m = with_state(som(a_t=0.83), [[0, 0], [1, 1]], [[1, 0.01], [1, 1]], [5, 5], [10, 11])
    assert m.predict_one([0.0, 2.0]) == 10
    assert ref_activation([0, 2], [0, 0], [1, 0.01]) == pytest.approx(0.8347106748, rel=1e-9)
    # with a_t just above ac_0 the same pattern creates a node, just below it adapts node 0
    ac0 = 1.01 / (1.01 + 0.2 + 1e-7)
    m = with_state(som(a_t=ac0 + 1e-9), [[0, 0], [1, 1]], [[1, 0.01], [1, 1]], [5, 5], [10, 11])
    m.learn_one([0.0, 2.0])
    assert m.n_clusters_ == 3 and m.cluster_ids_.tolist() == [10, 11, 12]
    m = with_state(som(a_t=ac0 - 1e-9), [[0, 0], [1, 1]], [[1, 0.01], [1, 1]], [5, 5], [10, 11])
    m.learn_one([0.0, 2.0])
    assert m.n_clusters_ == 2 and m.wins_.tolist() == [6, 5]


def test_winner_lowest_index_on_ties():
    # two identical nodes: equal activations, the first one wins (and adapts)
    m = with_state(som(), [[0, 0], [0, 0]], [[1, 1], [1, 1]], [0, 0], [3, 8])
    assert m.predict_one([0.1, 0.1]) == 3
    m.learn_one([0.1, 0.1])
    assert m.wins_.tolist() == [1, 0]


# -------------------------------------------------------------------- insertion


def test_insertion_wins_floor_lp_nwins_and_fresh_node():
    # lp = 0.3, nwins = 7: new node gets floor(2.1) = 2 wins; c = x, delta = 0, w = 1, id = next id
    m = with_state(som(a_t=0.9, lp=0.3), [[0.0, 0.0]], [[1.0, 1.0]], [5], [4],
                   distances=[[0.3, 0.1]], nwins=7, next_id=10)
    # x = (1,1): D_w = sqrt 2, ac = 2 / 3.414 = 0.586 < 0.9 -> insertion
    m.learn_one([1.0, 1.0])
    assert m.n_clusters_ == 2
    assert m.centers_[1].tolist() == [1.0, 1.0]
    assert m.distances_[1].tolist() == [0.0, 0.0]
    assert m.relevances_[1].tolist() == [1.0, 1.0]
    assert m.wins_.tolist() == [5, 2]
    assert m.cluster_ids_.tolist() == [4, 10]
    assert m.n_wins_ == 8
    # node 0 did not move or adapt
    assert m.centers_[0].tolist() == [0.0, 0.0] and m.distances_[0].tolist() == [0.3, 0.1]
    # lp = 0.25, nwins = 8: floor(2.0) = 2; nwins = 7: floor(1.75) = 1
    for nwins, want in [(8, 2), (7, 1), (1, 0)]:
        m = with_state(som(a_t=0.9, lp=0.25), [[0.0, 0.0]], [[1.0, 1.0]], [5], [0], nwins=nwins)
        m.learn_one([1.0, 1.0])
        assert m.wins_[1] == want


# ------------------------------------------------------------------- adaptation


def test_winner_adaptation_order_delta_relevance_center():
    # m = 3, node at 0 (delta 0, w 1); x = (0.1, 0.2, 0.4), e_b = 0.5, beta = 0.2, s = 0.1:
    #   ac = 3 / (3 + sqrt(0.21)) = 0.8675 >= a_t = 0.5 -> adapt
    #   delta = 0.9 * 0 + 0.1 * |x - c_old| = (0.01, 0.02, 0.04)   (old center: delta first)
    #   mean = 0.023333, max - min = 0.03, s (max - min) = 0.003
    #   z = (-4.4444, -1.1111, 5.5556), w = 1/(1+e^z) = (0.988393, 0.752336, 0.003851)
    #   (from the new delta: relevance second; w = 1 if it used the old delta)
    #   c = 0 + 0.5 x = (0.05, 0.1, 0.2)                            (center last)
    m = som()
    m.learn_one([0.0, 0.0, 0.0])
    m.learn_one([0.1, 0.2, 0.4])
    np.testing.assert_allclose(m.distances_[0], [0.01, 0.02, 0.04], rtol=1e-13)
    np.testing.assert_allclose(m.relevances_[0], [0.9883926835547, 0.7523361988609, 0.0038510323559], rtol=1e-9)
    np.testing.assert_allclose(m.centers_[0], [0.05, 0.1, 0.2], rtol=1e-15)
    assert m.wins_.tolist() == [1] and m.n_wins_ == 2
    # second time: delta = 0.9 (0.01, 0.02, 0.04) + 0.1 |x - (0.05, 0.1, 0.2)| = (0.014, 0.028, 0.056)
    # (a center update before delta would give 0.9 delta + 0.1 |x - c_new| = (0.0115, 0.023, 0.046))
    # w is the same (scale-invariant: delta is again proportional to (1, 2, 4)); c = (0.075, 0.15, 0.3)
    m.learn_one([0.1, 0.2, 0.4])
    np.testing.assert_allclose(m.distances_[0], [0.014, 0.028, 0.056], rtol=1e-13)
    np.testing.assert_allclose(m.relevances_[0], [0.9883926835547, 0.7523361988609, 0.0038510323559], rtol=1e-9)
    np.testing.assert_allclose(m.centers_[0], [0.075, 0.15, 0.3], rtol=1e-14)


def test_adaptation_matches_reference_formulas():
    rng = np.random.default_rng(0)
    m = som(a_t=0.0, e_n=0.0)  # a_t = 0: a single node that always adapts
    x0 = rng.random(5)
    m.learn_one(x0)
    c, delta = x0.copy(), np.zeros(5)
    for _ in range(30):
        x = rng.random(5)
        c, delta, w = ref_adapt(c, delta, x, BASE["e_b"], BASE["beta"], BASE["s"])
        m.learn_one(x)
        np.testing.assert_allclose(m.distances_[0], delta, rtol=1e-12)
        np.testing.assert_allclose(m.relevances_[0], w, rtol=1e-9, atol=1e-15)
        np.testing.assert_allclose(m.centers_[0], c, rtol=1e-12)


def test_relevance_is_one_when_max_equals_min():
    m = som()
    m.learn_one([0.0, 0.0, 0.0])
    m.learn_one([0.2, 0.2, 0.2])      # |x - c| equal in every dimension: delta all 0.02
    np.testing.assert_allclose(m.distances_[0], [0.02] * 3, rtol=1e-15)
    assert m.relevances_[0].tolist() == [1.0, 1.0, 1.0]
    m2 = som()
    m2.learn_one([0.5, 0.1])
    m2.learn_one([0.5, 0.1])          # x = c: delta stays 0, w stays 1
    assert m2.distances_[0].tolist() == [0.0, 0.0] and m2.relevances_[0].tolist() == [1.0, 1.0]
    assert m2.wins_.tolist() == [1]


def test_single_dimension_relevance_always_one():
    m = som(a_t=0.0)
    for v in [0.0, 0.3, 0.9, 0.1]:
        m.learn_one([v])
    assert m.relevances_.tolist() == [[1.0]]


def test_neighbours_adapt_with_e_n_others_do_not():
    # node 0 at (0,0) and node 1 at (3,3) are neighbours; node 2 at (-3,3) is not.
    # x = (0.2, 0.1): ac_0 = 2 / (2 + 0.2236) = 0.899 -> node 0 wins (a_t = 0.5)
    #   node 0 (e_b = 0.5):  delta = 0.1 (0.2, 0.1) = (0.02, 0.01); z = (+5, -5)
    #                        w = (0.0066929, 0.9933071); c = (0.1, 0.05)
    #   node 1 (e_n = 0.25): delta = 0.05 |x - (3,3)| = 0.05 (2.8, 2.9) = (0.14, 0.145)
    #                        mean 0.1425, s (max - min) = 0.0005, z = (-5, +5)
    #                        w = (0.9933071, 0.0066929); c = (3,3) + 0.25 (x - (3,3)) = (2.3, 2.275)
    #   node 2: unchanged
    adj = [[False, True, False], [True, False, False], [False, False, False]]
    m = with_state(som(), [[0, 0], [3, 3], [-3, 3]], np.ones((3, 2)), [1, 1, 1], [0, 1, 2], neighbors=adj)
    before = m.get_state()
    m.learn_one([0.2, 0.1])
    np.testing.assert_allclose(m.distances_[0], [0.02, 0.01], rtol=1e-14)
    np.testing.assert_allclose(m.relevances_[0], [0.0066928509, 0.9933071491], rtol=1e-8)
    np.testing.assert_allclose(m.centers_[0], [0.1, 0.05], rtol=1e-15)
    np.testing.assert_allclose(m.distances_[1], [0.14, 0.145], rtol=1e-13)
    np.testing.assert_allclose(m.relevances_[1], [0.9933071491, 0.0066928509], rtol=1e-8)
    np.testing.assert_allclose(m.centers_[1], [2.3, 2.275], rtol=1e-15)
    for key in ("centers", "distances", "relevances"):
        assert same_bits(m.get_state()[key][2], before[key][2])
    assert m.wins_.tolist() == [2, 1, 1]  # only the winner's counter moves


# ---------------------------------------------------------------- connections


def test_connection_rule_at_insertion_only():
    # c = 0.1, m = 2: neighbours iff ||w_i - w_j|| < 0.1 sqrt 2 = 0.1414
    # node 0: w = (1, 0.5) -> 0.5 away from a fresh node (w = 1): never its neighbour
    # a_t = 0.8, e_n = 0, lp = 0 (no removals), maxcomp = 4.5 (removal step when nwins = 5)
    m = with_state(som(a_t=0.8, e_n=0.0, lp=0.0, maxcomp=4.5, c=0.1),
                   [[0.0, 0.0]], [[1.0, 0.5]], [0], [0], nwins=1)
    m.learn_one([5.0, 0.0])  # ac_0 = 1.5 / 6.5 = 0.23 -> node 1 (w = 1)     nwins 1 -> 2
    m.learn_one([0.0, 5.0])  # ac_0 = 1.5 / 5.04, ac_1 = 2 / 9.07 -> node 2   nwins 2 -> 3
    assert m.neighbors_.tolist() == [[False, False, False], [False, False, True], [False, True, False]]
    # x = (5.3, 0): ac_1 = 2 / 2.3 = 0.87 -> node 1 adapts: delta_1 = 0.1 (0.3, 0)
    # z = (+5, -5), w_1 = (0.0067, 0.9933), now 0.993 away from w_2 = (1, 1)
    m.learn_one([5.3, 0.0])  # nwins 3 -> 4
    w = m.relevances_
    assert np.linalg.norm(w[1] - w[2]) > 0.9
    assert m.neighbors_[1, 2] and m.neighbors_[2, 1]  # unchanged: no removal step yet
    m.learn_one([5.3, 0.0])  # nwins 4 -> 5 (4 < 4.5: still no removal step)
    assert m.neighbors_[1, 2] and m.n_wins_ == 5
    m.learn_one([5.3, 0.0])  # nwins = 5 >= 4.5: removal step (nobody removed), all pairs recomputed
    assert m.n_clusters_ == 3 and m.n_wins_ == 1
    assert not m.neighbors_.any()
    # the rule, checked on the final relevances
    w = m.relevances_
    assert np.linalg.norm(w[0] - w[2]) > 0.1414 and np.linalg.norm(w[1] - w[2]) > 0.1414


def test_connections_recomputed_for_all_pairs_after_removal():
    # nodes 0 and 1: identical relevances but not connected; nodes 0 and 2: relevances
    # 1 apart (> 0.1 sqrt 2) but connected. The winner (node 1, x at its center) has no
    # neighbours and e_b = 0, so no relevance changes: delta stays 0, w_1 stays 1.
    w = [[1.0, 1.0], [1.0, 1.0], [0.0, 1.0]]
    adj = [[False, False, True], [False, False, False], [True, False, False]]
    m = with_state(som(a_t=0.0, lp=0.0, maxcomp=3, e_b=0.0, e_n=0.0), [[0, 0], [1, 1], [2, 2]], w,
                   [1, 1, 1], [0, 1, 2], neighbors=adj, nwins=1)
    m.learn_one([1.0, 1.0])   # nwins 1 -> 2; connections as they were
    assert m.neighbors_.tolist() == adj
    m.learn_one([1.0, 1.0])   # nwins 2 -> 3
    assert m.neighbors_.tolist() == adj
    m.learn_one([1.0, 1.0])   # nwins = 3 >= 3: removal step (nobody goes) recomputes every pair
    assert m.relevances_.tolist() == w
    assert m.neighbors_.tolist() == [[False, True, False], [True, False, False], [False, False, False]]
    assert m.wins_.tolist() == [1, 4, 1]


def test_connection_threshold_is_strict_and_scaled_by_sqrt_m():
    # m = 4, c = 0.25: threshold 0.25 * 2 = 0.5. Node 0 w = (1, 1, 1, 0.5): ||w_0 - 1|| = 0.5
    # -> not < 0.5: a new node is not its neighbour; with w_0 = (1, 1, 1, 0.5 + 1e-9) it is.
    for w3, want in [(0.5, False), (0.5 + 1e-9, True)]:
        m = with_state(som(a_t=0.99, c=0.25), [[0, 0, 0, 0]], [[1, 1, 1, w3]], [0], [0])
        m.learn_one([3.0, 3.0, 3.0, 3.0])
        assert m.neighbors_[0, 1] == want
    # c = 0: nothing is ever connected (0 < 0 is false)
    m = som(c=0.0, a_t=0.99)
    m.partial_fit(np.eye(3))
    assert m.n_clusters_ == 3 and not m.neighbors_.any()


# ------------------------------------------------------------------- removal


def test_removal_step_keeps_wins():
    # maxcomp = 5, lp = 0.4: limit lp * maxcomp = 2.0. wins (3, 1, 2), nwins = 5.
    # x near node 0 -> wins (4, 1, 2); removal: node 1 (1 < 2) goes, node 2 (2 >= 2) stays;
    # wins are not reset; nwins := 0, then += 1
    centers = [[0, 0], [5, 5], [-5, 5]]
    m = with_state(som(a_t=0.5, lp=0.4, maxcomp=5, c=0.0), centers, np.ones((3, 2)), [3, 1, 2], [4, 7, 9],
                   nwins=5, next_id=10)
    m.learn_one([0.1, 0.0])
    assert m.cluster_ids_.tolist() == [4, 9]
    assert m.wins_.tolist() == [4, 2]
    assert m.centers_[1].tolist() == [-5.0, 5.0]  # the survivor's state moved along with it
    assert m.n_wins_ == 1 and m.n_clusters_ == 2
    # ids are never reused: the next node is 10, not 7
    m.learn_one([5.0, 5.0])
    assert m.cluster_ids_.tolist() == [4, 9, 10]


def test_no_removal_before_maxcomp():
    m = with_state(som(a_t=0.5, lp=0.4, maxcomp=5, c=0.0), [[0, 0], [5, 5]], np.ones((2, 2)), [3, 0], [0, 1],
                   nwins=4)
    m.learn_one([0.1, 0.0])  # nwins = 4 < 5 -> no removal, nwins -> 5
    assert m.n_clusters_ == 2 and m.n_wins_ == 5 and m.wins_.tolist() == [4, 0]
    m.learn_one([0.1, 0.0])  # nwins = 5 >= 5 -> node 1 removed
    assert m.cluster_ids_.tolist() == [0] and m.wins_.tolist() == [5] and m.n_wins_ == 1


def test_fractional_maxcomp():
    # maxcomp = 2.5: the removal step comes when nwins = 3 (3 >= 2.5), not at 2
    m = with_state(som(a_t=0.5, lp=0.0, maxcomp=2.5), [[0.0, 0.0]], [[1.0, 1.0]], [0], [0], nwins=1)
    m.learn_one([0.0, 0.0])
    m.learn_one([0.0, 0.0])
    assert m.n_wins_ == 3
    m.learn_one([0.0, 0.0])
    assert m.n_wins_ == 1


def test_node_inserted_at_removal_step_can_go_at_once():
    # lp = 0.3, maxcomp = 5 -> limit 1.5; nwins = 5: the new node gets floor(1.5) = 1 win < 1.5
    m = with_state(som(a_t=0.9, lp=0.3, maxcomp=5), [[0.0, 0.0]], [[1.0, 1.0]], [4], [0], nwins=5, next_id=3)
    m.learn_one([5.0, 5.0])
    assert m.cluster_ids_.tolist() == [0] and m.n_wins_ == 1
    m.learn_one([9.0, 9.0])  # a later node gets a fresh id: 4 (3 was used and removed)
    assert m.cluster_ids_.tolist() == [0, 4]


def test_never_removes_the_last_node():
    # lp = 0.5, maxcomp = 10 -> limit 5; wins (1, 3, 0) + the win of node 2 -> (1, 3, 1): all < 5.
    # All would go: the one with most wins (node 1, id 21) stays, with its wins and center.
    m = with_state(som(a_t=0.5, lp=0.5, maxcomp=10), [[0, 0], [5, 5], [-5, 5]], np.ones((3, 2)),
                   [1, 3, 0], [20, 21, 22], nwins=10)
    m.learn_one([-5.0, 5.1])
    assert m.cluster_ids_.tolist() == [21]
    assert m.wins_.tolist() == [3]
    assert m.centers_.tolist() == [[5.0, 5.0]]
    assert m.n_clusters_ == 1 and m.n_wins_ == 1
    assert m.predict_one([-5.0, 5.0]) == 21


def test_ids_unique_and_never_reused_over_a_stream():
    rng = np.random.default_rng(1)
    m = som(a_t=0.95, lp=0.2, maxcomp=10)
    ever = set()
    prev_ids = set()
    for x in rng.random((600, 4)):
        m.learn_one(x)
        ids = m.cluster_ids_.tolist()
        assert len(set(ids)) == len(ids) and ids == sorted(ids)
        new = set(ids) - prev_ids
        assert not (new & ever)           # a new id was never seen before
        assert all(i > max(ever, default=-1) for i in new)
        ever |= set(ids)
        prev_ids = set(ids)
    assert len(ever) > m.n_clusters_      # some nodes were removed along the way


def test_n_max_winner_adapts_at_the_limit():
    m = som(a_t=0.99, n_max=2)
    m.learn_one([0.0, 0.0])
    m.learn_one([5.0, 5.0])
    # far from both: no insertion at the limit; node 1 (nearer) adapts: c = (5,5) + 0.5 ((9,9) - (5,5))
    m.learn_one([9.0, 9.0])
    assert m.n_clusters_ == 2 and m.wins_.tolist() == [0, 1]
    assert m.centers_[1].tolist() == [7.0, 7.0]
    m.partial_fit(np.arange(40.0).reshape(20, 2) * 3.0)
    assert m.n_clusters_ == 2
    m1 = som(a_t=0.99, n_max=1)
    m1.partial_fit(np.eye(4))
    assert m1.n_clusters_ == 1 and m1.wins_.tolist() == [3]


def test_predict_does_not_change_the_model():
    rng = np.random.default_rng(2)
    m = som(a_t=0.9, maxcomp=20)
    m.partial_fit(rng.random((200, 3)))
    before = m.get_state()
    Q = rng.random((100, 3))
    p1 = m.predict(Q)
    p2 = np.array([m.predict_one(q) for q in Q])
    assert states_equal(before, m.get_state())
    assert same_bits(p1, p2) and p1.dtype == np.int64
    assert set(p1.tolist()) <= set(m.cluster_ids_.tolist())
    assert m.predict(np.zeros((0, 3))).shape == (0,)


def test_predict_is_id_of_the_winner():
    rng = np.random.default_rng(4)
    m = som(a_t=0.9, maxcomp=15)
    m.partial_fit(rng.random((300, 3)))
    c, w, ids = m.centers_, m.relevances_, m.cluster_ids_
    for x in rng.random((50, 3)):
        acs = [ref_activation(x, c[j], w[j]) for j in range(len(ids))]
        assert m.predict_one(x) == ids[int(np.argmax(acs))]


def test_fit_forgets_and_equals_fresh_partial_fit():
    rng = np.random.default_rng(6)
    X1, X2 = rng.random((100, 3)), rng.random((80, 5))
    a = som(a_t=0.9, maxcomp=15).partial_fit(X1)
    a.fit(X2)
    b = som(a_t=0.9, maxcomp=15).partial_fit(X2)
    assert states_equal(a.get_state(), b.get_state())


# ------------------------------------------------------------------ invariants

params = st.fixed_dictionaries({
    "a_t": st.floats(0.5, 0.999), "lp": st.floats(0.01, 0.2), "beta": st.floats(0.001, 0.1),
    "maxcomp": st.floats(2.0, 40.0), "e_b": st.floats(0.001, 0.2), "e_n_frac": st.floats(0.0, 1.0),
    "s": st.floats(0.01, 0.1), "c": st.floats(0.0, 0.5),
    "n_max": st.one_of(st.just(10000), st.integers(1, 12)),
})


def _make(p):
    p = dict(p)
    p["e_n"] = p.pop("e_n_frac") * p["e_b"]
    return OLARFDSSOM(**p)


def _data(seed, n, m, kind):
    rng = np.random.default_rng(seed)
    if kind == "uniform":
        return rng.random((n, m))
    if kind == "sparse":  # many all-zero vectors, like COLD object vectors
        X = rng.random((n, m)) * (rng.random((n, m)) < 0.3)
        X[rng.random(n) < 0.3] = 0.0
        return X
    centers = rng.random((4, m))
    return np.clip(centers[rng.integers(0, 4, n)] + rng.normal(0, 0.05, (n, m)), 0, 1)


@settings(max_examples=60, deadline=None)
@given(p=params, seed=st.integers(0, 2 ** 32 - 1), n=st.integers(1, 150), m=st.integers(1, 8),
       kind=st.sampled_from(["uniform", "sparse", "clusters"]))
def test_invariants(p, seed, n, m, kind):
    X = _data(seed, n, m, kind)
    one = _make(p)
    ever = set()
    for x in X:
        one.learn_one(x)
        w = one.relevances_
        assert np.all((w > 0.0) & (w <= 1.0))
        ids = one.cluster_ids_
        assert np.all(np.diff(ids) > 0)              # unique, increasing in node order
        assert one.n_clusters_ >= 1
        assert one.n_clusters_ <= p["n_max"]
        assert one.n_clusters_ == len(ids) == len(one.wins_) == one.centers_.shape[0]
        assert 1 <= one.n_wins_ <= math.ceil(p["maxcomp"]) + 1
        new = set(ids.tolist()) - ever
        assert all(i > max(ever, default=-1) for i in new)
        ever |= set(ids.tolist())
        nb = one.neighbors_
        assert np.array_equal(nb, nb.T) and not nb.diagonal().any()
    pred = one.predict(X)
    assert set(pred.tolist()) <= set(one.cluster_ids_.tolist())
    # partial_fit on the whole X (and on chunks) == learn_one on each row, bit for bit
    batch = _make(p).partial_fit(X)
    assert states_equal(one.get_state(), batch.get_state())
    chunks = _make(p)
    for part in np.array_split(X, 3):
        if len(part):
            chunks.partial_fit(part)
    assert states_equal(one.get_state(), chunks.get_state())


# --------------------------------------------------------------------- threads


def test_concurrent_predict_sees_complete_states():
    rng = np.random.default_rng(7)
    centers = rng.random((5, 6))
    X = np.clip(centers[rng.integers(0, 5, 1500)] + rng.normal(0, 0.08, (1500, 6)), 0, 1)
    Q = np.concatenate([centers, rng.random((11, 6))])
    params = dict(a_t=0.95, lp=0.15, beta=0.05, maxcomp=25, e_b=0.05, e_n=0.01, s=0.05, c=0.2)

    # single-thread replay: predictions and relevances of every complete state
    replay = OLARFDSSOM(**params)
    valid_pred, valid_rel = set(), set()
    for x in X:
        replay.learn_one(x)
        valid_pred.add(tuple(replay.predict(Q).tolist()))
        r = replay.relevances_
        valid_rel.add((r.shape, r.tobytes()))

    model = OLARFDSSOM(**params)
    model.learn_one(X[0])
    errors, counts = [], [0, 0]
    done = threading.Event()
    started = threading.Barrier(4, timeout=30)
    deadline = time.monotonic() + 2.5

    def trainer():
        try:
            started.wait()
            t, k = 1, 0
            while t < len(X):
                size = [1, 7, 1, 40, 3][k % 5]
                if size == 1:
                    model.learn_one(X[t])
                else:
                    model.partial_fit(X[t:t + size])
                t += size
                k += 1
                time.sleep(0)
        except Exception as exc:  # pragma: no cover - reported below
            errors.append(repr(exc))
        finally:
            done.set()

    def reader(kind):
        try:
            started.wait()
            while True:
                finished = done.is_set() or time.monotonic() > deadline
                if kind == "predict":
                    p = tuple(model.predict(Q).tolist())
                    if p not in valid_pred:
                        errors.append(f"prediction of no complete state: {p}")
                    counts[0] += 1
                else:
                    r = model.relevances_
                    if (r.shape, r.tobytes()) not in valid_rel:
                        errors.append("relevances of no complete state")
                    model.predict_one(Q[0])
                    counts[1] += 1
                if finished:
                    break
        except Exception as exc:
            errors.append(repr(exc))

    threads = [threading.Thread(target=trainer)] + [
        threading.Thread(target=reader, args=(k,)) for k in ("predict", "predict", "relevances")]
    for th in threads:
        th.start()
    for th in threads:
        th.join(timeout=30.0)
    assert not any(th.is_alive() for th in threads)
    assert not errors, errors[:5]
    assert counts[0] > 0 and counts[1] > 0
    assert done.is_set()
    assert states_equal(model.get_state(), replay.get_state())  # and the same final model


# ------------------------------------------------------------------ validation


def _trained():
    m = som(a_t=0.9, maxcomp=10)
    m.partial_fit(np.random.default_rng(0).random((30, 3)))
    return m


BAD = [
    ("learn_one", ([0.1, 0.2],), "dimension"),
    ("learn_one", ([0.1, 0.2, 0.3, 0.4],), "dimension"),
    ("learn_one", ([0.1, np.nan, 0.3],), "NaN"),
    ("learn_one", ([0.1, np.inf, 0.3],), "inf"),
    ("learn_one", ([],), "empty"),
    ("learn_one", ([[0.1, 0.2, 0.3]],), "1-D"),
    ("learn_one", (["a", "b", "c"],), "dtype"),
    ("learn_one", ([0.1, 1e300, 0.3],), "magnitude"),
    ("partial_fit", (np.zeros((0, 3)),), "no samples"),
    ("partial_fit", (np.zeros((4, 2)),), "dimension"),
    ("partial_fit", ([0.1, 0.2, 0.3],), "2-D"),
    ("partial_fit", (np.vstack([np.zeros((5, 3)), [[0.1, np.nan, 0.2]]]),), "NaN"),
    ("partial_fit", ([["a", "b", "c"]],), "dtype"),
    ("partial_fit", ([[0.1, 0.2], [0.3]],), "X"),
    ("fit", (np.zeros((0, 3)),), "no samples"),
    ("fit", ([[np.nan, 0.1, 0.2]],), "NaN"),
    ("predict", (np.zeros((2, 4)),), "dimension"),
    ("predict", ([0.1, 0.2, 0.3],), "2-D"),
    ("predict", ([[0.1, np.nan, 0.3]],), "NaN"),
    ("predict_one", ([0.1, 0.2],), "dimension"),
    ("predict_one", ([np.inf, 0.2, 0.3],), "inf"),
]


@pytest.mark.parametrize("method,args,fragment", BAD)
def test_rejected_input_leaves_state_unchanged(method, args, fragment):
    m = _trained()
    before = m.get_state()
    with pytest.raises(InputError, match=fragment) as info:
        getattr(m, method)(*args)
    assert isinstance(info.value, ValueError)
    assert states_equal(before, m.get_state())
    ref = _trained()
    x = [0.5, 0.5, 0.5]
    m.learn_one(x)
    ref.learn_one(x)
    assert states_equal(ref.get_state(), m.get_state())


@pytest.mark.parametrize("method,args,fragment",
                         [b for b in BAD if b[0] in ("learn_one", "partial_fit", "fit") and b[2] != "dimension"])
def test_rejected_first_input_fits_nothing(method, args, fragment):
    m = som()
    with pytest.raises(InputError, match=fragment):
        getattr(m, method)(*args)
    assert m.n_features_in_ is None and m.n_clusters_ == 0
    with pytest.raises(NotFittedError):
        m.predict([[0.0]])


def test_not_fitted():
    m = som()
    for call in (lambda: m.predict([[0.1, 0.2]]), lambda: m.predict_one([0.1, 0.2]),
                 lambda: m.relevances_, lambda: m.cluster_ids_):
        with pytest.raises(NotFittedError, match="not learned"):
            call()
    assert issubclass(NotFittedError, InputError) and issubclass(NotFittedError, ValueError)
    assert m.n_clusters_ == 0 and m.n_wins_ == 0


@pytest.mark.parametrize("bad,fragment", [
    ({"s": 0.0}, "s"), ({"a_t": 1.5}, "a_t"), ({"maxcomp": 0}, "maxcomp"), ({"lp": -0.1}, "lp"),
    ({"e_b": 2.0}, "e_b"), ({"c": -1.0}, "c"), ({"n_max": 0}, "n_max"), ({"beta": float("nan")}, "beta"),
])
def test_bad_parameters(bad, fragment):
    m = som(**bad)
    with pytest.raises(InputError, match=fragment):
        m.learn_one([0.1, 0.2])
    assert m.n_features_in_ is None
    with pytest.raises(InputError):
        OLARFDSSOM.from_config({**BASE, **bad})


def test_dimension_fixed_after_first_pattern():
    m = som()
    m.learn_one([0.1, 0.2, 0.3])
    with pytest.raises(InputError, match="expected dimension 3, got 2"):
        m.learn_one([0.1, 0.2])
    with pytest.raises(InputError, match="expected dimension 3, got 4"):
        m.partial_fit(np.zeros((2, 4)))


def test_fit_rejected_for_bad_parameter_keeps_the_model():
    m = _trained()
    before = m.get_state()
    m.s = 0.0  # invalid (s must be > 0)
    with pytest.raises(InputError, match="s"):
        m.fit(np.random.default_rng(1).random((5, 3)))
    assert states_equal(before, m.get_state())


# ------------------------------------------------------- saved state, and equation (13) at its edges
def _sparse_stream(n=120, m=6, seed=3):
    """Patterns whose last two dimensions are always 0 (objects never seen): their
    distances stay exactly 0, the case the kernel computes once per node."""
    X = np.random.default_rng(seed).random((n, m))
    X[:, -2:] = 0.0
    return X


def test_saved_state_continues_learning_bit_for_bit():
    # removals (maxcomp 15), neighbours (c large enough) and many nodes all happen after the restore
    params = dict(BASE, a_t=0.95, maxcomp=15, c=0.5)
    X = _sparse_stream()
    whole = OLARFDSSOM(**params).partial_fit(X)
    first = OLARFDSSOM(**params).partial_fit(X[:50])
    saved = first.get_state()
    assert saved["neighbors"].any() and saved["distances"].any() and saved["relevances"].max() < 1.0
    assert saved["counters"][2] > saved["counters"][0]  # nodes were removed before the save
    restored = OLARFDSSOM(**params).set_state(saved)
    assert states_equal(restored.get_state(), saved)
    restored.partial_fit(X[50:])
    assert states_equal(restored.get_state(), whole.get_state())
    assert restored.n_clusters_ > 1 and np.array_equal(restored.predict(X), whole.predict(X))


def test_an_empty_saved_model_with_its_dimension_is_a_model_without_nodes():
    st = {"dim": np.array([2]), "centers": np.zeros((0, 2)), "distances": np.zeros((0, 2)),
          "relevances": np.zeros((0, 2)), "wins": np.zeros(0, dtype=np.int64), "ids": np.zeros(0, dtype=np.int64),
          "neighbors": np.zeros((0, 0), dtype=bool), "counters": np.array([0, 1, 0])}
    m = som().set_state(st)
    assert m.n_features_in_ == 2 and m.n_clusters_ == 0
    m.learn_one([0.2, 0.4])
    assert m.n_clusters_ == 1 and m.centers_.tolist() == [[0.2, 0.4]]


def _corrupt(st, key, change):
    st = {k: np.array(v, copy=True) for k, v in st.items()}
    st[key] = change(st[key])
    return st


def _flip_one(nb):
    nb[0, 1] = not nb[0, 1]
    return nb


def _diagonal(nb):
    nb[0, 0] = True
    return nb


CORRUPT = [
    ("counters", lambda c: c[:2], "bad counters"),
    ("counters", lambda c: np.array([c[0], -1, c[2]]), "bad counters"),
    ("centers", lambda a: a[:, :-1], "centers of shape"),
    ("distances", lambda a: a[:-1], "distances of shape"),
    ("relevances", lambda a: np.vstack([a, a[:1]]), "relevances of shape"),
    ("centers", lambda a: np.where(a == a.flat[0], np.inf, a), "centers contain NaN or inf"),
    ("distances", lambda a: np.where(a == a.flat[0], np.nan, a), "distances contain NaN or inf"),
    ("relevances", lambda a: np.minimum(a + 0.6, 1.6), r"relevances outside \[0, 1\]"),
    ("relevances", lambda a: a - 0.7, r"relevances outside \[0, 1\]"),
    ("wins", lambda a: np.append(a, 1), "wins / ids"),
    ("wins", lambda a: a[:-1], "wins / ids"),
    ("wins", lambda a: np.where(np.arange(a.size) == 0, -1, a), "wins / ids"),
    ("ids", lambda a: np.append(a, a.max() + 1), "wins / ids"),
    ("ids", lambda a: a[:-1], "wins / ids"),
    ("ids", lambda a: np.where(np.arange(a.size) == 0, -1, a), "beyond the next id"),
    ("ids", lambda a: np.where(np.arange(a.size) == 1, a[0], a), "not unique"),
    ("ids", lambda a: a - a.max() - 1, "beyond the next id"),
    ("ids", lambda a: a + 100, "beyond the next id"),
    ("neighbors", _flip_one, "symmetric"),
    ("neighbors", _diagonal, "symmetric"),
    ("neighbors", lambda nb: nb.astype(np.int64), "boolean"),
    ("neighbors", lambda nb: np.pad(nb, ((0, 1), (0, 1))), "symmetric"),
    ("neighbors", lambda nb: nb[:-1, :-1], "symmetric"),
]


def test_an_id_equal_to_the_next_id_is_refused():
    saved = _trained().get_state()
    bad = _corrupt(saved, "ids", lambda a: np.where(a == a.max(), saved["counters"][2], a))
    with pytest.raises(InputError, match="beyond the next id"):
        OLARFDSSOM(**BASE).set_state(bad)


def test_a_saved_state_of_more_nodes_than_the_first_allocation_loads_and_continues():
    params = dict(BASE, a_t=0.98, maxcomp=40, c=0.5)
    X = _sparse_stream(200)
    saved = OLARFDSSOM(**params).partial_fit(X[:100]).get_state()
    assert saved["counters"][0] > 16  # more than the 16 rows allocated at first
    restored = OLARFDSSOM(**params).set_state(saved)
    assert states_equal(restored.get_state(), saved)
    restored.partial_fit(X[100:])
    assert states_equal(restored.get_state(), OLARFDSSOM(**params).partial_fit(X).get_state())


def test_make_room_allocates_once_and_keeps_what_was_learned():
    m = som()
    m.make_room(3)
    assert m.n_features_in_ == 3 and m.n_clusters_ == 0
    m.partial_fit(_sparse_stream(30, 3))
    before = m.get_state()
    m.make_room(3)
    assert states_equal(m.get_state(), before)


@pytest.mark.parametrize("key,change,fragment", CORRUPT)
def test_a_saved_state_that_does_not_fit_together_is_refused_and_changes_nothing(key, change, fragment):
    saved = _trained().get_state()
    assert saved["counters"][0] >= 3  # enough nodes for every corruption
    target = OLARFDSSOM(**{**BASE, "a_t": 0.9}).partial_fit(_sparse_stream(20, 3))
    before = target.get_state()
    with pytest.raises(InputError, match=fragment):
        target.set_state(_corrupt(saved, key, change))
    assert states_equal(target.get_state(), before)
    assert states_equal(OLARFDSSOM(**BASE).set_state(saved).get_state(), saved)  # the state itself loads


def test_relevances_of_never_seen_dimensions_follow_equation_13_too():
    m = som(a_t=0.0, e_n=0.0)  # one node that always adapts
    X = _sparse_stream(40, 6, seed=5)
    X[:, 1] = 0.0  # a never-seen dimension between seen ones as well
    m.learn_one(X[0])
    c, delta = X[0].copy(), np.zeros(6)
    for x in X[1:]:
        c, delta, w = ref_adapt(c, delta, x, BASE["e_b"], BASE["beta"], BASE["s"])
        m.learn_one(x)
        assert (m.distances_[0][[1, 4, 5]] == 0.0).all()
        np.testing.assert_allclose(m.relevances_[0], w, rtol=1e-12, atol=0)
        assert m.relevances_[0][1] == m.relevances_[0][4] == m.relevances_[0][5]


@pytest.mark.parametrize("z", [708.5, 709.9, 1000.0])
def test_relevance_past_the_exponential_range(z):
    # two dimensions, distances (e_b beta |x|, 0): the first is z = 1 / (2 s) above the mean
    s = 1.0 / (2.0 * z)
    m = som(a_t=0.0, e_n=0.0, s=s)
    m.learn_one([0.0, 0.0])
    m.learn_one([1.0, 0.0])
    d = BASE["e_b"] * BASE["beta"]
    zed = (d - d / 2) / (s * (d - 0.0))
    expected = 0.0 if zed > 709.0 else 1.0 / (1.0 + math.exp(zed))  # exp overflows past 709.78
    assert (expected > 0.0) == (z < 709.0)
    assert m.relevances_[0][0] == pytest.approx(expected, rel=1e-12, abs=0.0)
    assert m.relevances_[0][1] == pytest.approx(1.0 / (1.0 + math.exp(-zed)), rel=1e-12)


def test_the_default_epsilon_is_1e_7():
    X = np.random.default_rng(11).random((80, 4))
    default = som(a_t=0.9).partial_fit(X)
    assert states_equal(default.get_state(), som(a_t=0.9, epsilon=1e-7).partial_fit(X).get_state())
    assert not states_equal(default.get_state(), som(a_t=0.9, epsilon=0.5).partial_fit(X).get_state())


def test_relevances_return_to_one_when_the_distances_become_equal():
    # relevances (0.5, 0.8) learned earlier, distances (0.2, 0.2); x = c + (0.2, 0.2):
    # delta = (1 - e_b beta) 0.2 + e_b beta 0.2 = 0.2 in both, max = min, so w = (1, 1) (equation (13))
    m = with_state(som(), [[0.0, 0.0]], [[0.5, 0.8]], [1], [0], distances=[[0.2, 0.2]])
    m.learn_one([0.2, 0.2])
    assert m.distances_[0][0] == m.distances_[0][1] and m.relevances_.tolist() == [[1.0, 1.0]]


@pytest.mark.parametrize("n,tied", [(3, (0, 2)), (4, (1, 2)), (4, (1, 3)), (5, (2, 4)), (5, (0, 4))])
def test_the_winner_is_the_lowest_index_among_any_tied_nodes(n, tied):
    # nodes are compared two at a time: ties within a pair, across pairs and with the odd last node
    centers = [[0.0, 0.0] if j in tied else [5.0 + j, 5.0] for j in range(n)]
    m = with_state(som(), centers, np.ones((n, 2)), [0] * n, list(range(10, 10 + n)))
    assert m.predict_one([0.1, 0.1]) == 10 + tied[0]


def test_nodes_at_exactly_the_limit_stay_and_ties_keep_the_first():
    # lp = 0.4, maxcomp = 5: limit 2.0. wins (2, 2) at the limit, the win goes to a third node: both stay
    m = with_state(som(a_t=0.5, lp=0.4, maxcomp=5, c=0.0), [[0, 0], [5, 5], [-5, 5]], np.ones((3, 2)),
                   [2, 2, 0], [1, 2, 3], nwins=5)
    m.learn_one([-5.0, 5.1])
    assert m.cluster_ids_.tolist() == [1, 2]
    # limit 5: wins (1, 3, 3) after node 0 wins -> (2, 3, 3), all below: the first of the two with most stays
    m = with_state(som(a_t=0.5, lp=0.5, maxcomp=10), [[0, 0], [5, 5], [-5, 5]], np.ones((3, 2)),
                   [1, 3, 3], [20, 21, 22], nwins=10)
    m.learn_one([0.0, 0.1])
    assert m.cluster_ids_.tolist() == [21] and m.wins_.tolist() == [3]


def test_a_model_without_nodes_cannot_predict_and_its_first_pattern_is_node_0():
    from semmap.core.place_clustering import som_learn_step

    empty = with_state(som(), np.zeros((0, 2)), np.zeros((0, 2)), [], [], next_id=0)
    assert empty.n_features_in_ == 2 and empty.n_clusters_ == 0
    for call in (lambda: empty.predict([[0.0, 0.0]]), lambda: empty.predict_one([0.0, 0.0])):
        with pytest.raises(NotFittedError):
            call()
    assert som_learn_step(np.array([0.3, 0.1]), *empty.kernel_state()) == 0
    assert empty.cluster_ids_.tolist() == [0] and empty.predict_one([0.0, 0.0]) == 0


def test_an_unfitted_model_saves_and_loads_as_unfitted():
    saved = som().get_state()
    restored = OLARFDSSOM(**BASE).set_state(saved)
    assert restored.n_features_in_ is None and restored.n_clusters_ == 0
    assert states_equal(restored.get_state(), saved)
    fitted = som().partial_fit([[0.1, 0.2]])
    assert fitted.set_state(saved).n_features_in_ is None  # loading an unfitted state forgets
