"""SEMMAP, the topological map with object memory (equations (1)-(7) of docs/method.md).

Real-data fidelity (docs/method.md, section 5), hand-computed cases for every equation of section 2,
exactness of the grid winner search against a brute-force argmax, invariants on
random streams, and input validation (a rejected call changes nothing).
"""
from __future__ import annotations

import contextlib
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import semmap
import semmap.core.topological_map as tm
from semmap import InputError, NotFittedError, TopologicalMap

A_T = 0.553947076
E = 0.013933267


# ----------------------------------------------------------------------- helpers


def same_bits(a, b) -> bool:
    a = np.asarray(a)
    b = np.asarray(b)
    return a.dtype == b.dtype and a.shape == b.shape and a.tobytes() == b.tobytes()


def states_equal(s1: dict, s2: dict) -> bool:
    return s1.keys() == s2.keys() and all(same_bits(s1[k], s2[k]) for k in s1)


@contextlib.contextmanager
def linear_search_max(value):
    """Set ``LINEAR_SEARCH_MAX_NODES`` (read when a map allocates) for a block.
    (Not the monkeypatch fixture: hypothesis tests must not use function fixtures.)"""
    old = tm.LINEAR_SEARCH_MAX_NODES
    tm.LINEAR_SEARCH_MAX_NODES = value
    try:
        yield
    finally:
        tm.LINEAR_SEARCH_MAX_NODES = old


def brute_winner(centers, p, euclidean=False):
    """argmax_j 1/(1+d_j), the lowest index on ties (np.argmax returns the first)."""
    dx = p[0] - centers[:, 0]
    dy = p[1] - centers[:, 1]
    d = dx * dx + dy * dy
    if euclidean:
        d = np.sqrt(d)
    return int(np.argmax(1.0 / (1.0 + d)))


def map_with_centers(centers, a_t=0.5, distance="squared", n_objects=2):
    """A map whose nodes sit at ``centers`` (through set_state, which builds the grid)."""
    centers = np.asarray(centers, dtype=np.float64)
    k = centers.shape[0]
    m = TopologicalMap(a_t=a_t, e=0.1, s_t=2, distance=distance)
    m.set_state({
        "centers": centers,
        "accumulators": np.zeros((k, n_objects)),
        "objects": np.zeros((k, n_objects)),
        "edges": np.zeros((0, 2), dtype=np.int64),
        "current": np.array([k - 1], dtype=np.int64),
        "n_objects": np.array([n_objects], dtype=np.int64),
    })
    return m


# ------------------------------------------------------- hand-computed equations


def test_first_sample_creates_one_node():
    m = TopologicalMap(a_t=0.5, e=0.1, s_t=3)
    assert m.n_nodes == 0 and m.current_node_ == -1 and m.n_objects is None
    assert m.learn_one([1.0, 2.0], [1.0, 0.0]) is None  # no transition yet
    assert m.n_nodes == 1 and m.n_edges == 0 and m.current_node_ == 0
    assert m.centers_.tolist() == [[1.0, 2.0]]
    assert m.accumulators_.tolist() == [[1.0, 0.0]]
    # o = log_4(1 + 1) = 0.5
    np.testing.assert_allclose(m.objects_, [[0.5, 0.0]], rtol=1e-15)
    assert m.n_objects == 2


def test_default_distance_is_squared():
    assert TopologicalMap(a_t=0.5, e=0.1, s_t=2).distance == "squared"


def test_squared_creates_where_euclidean_adapts():
    # node at (0,0), sample at (1.5, 0), a_t = 0.35:
    #   squared:   d = 2.25, a = 1/3.25 = 0.3077 < 0.35 -> new node
    #   euclidean: d = 1.5,  a = 1/2.5  = 0.4    >= 0.35 -> node 0 adapts: c = 0.1 * 1.5 = 0.15
    sq = TopologicalMap(a_t=0.35, e=0.1, s_t=2)
    eu = TopologicalMap(a_t=0.35, e=0.1, s_t=2, distance="euclidean")
    for m in (sq, eu):
        m.learn_one([0.0, 0.0], [0.0])
        m.learn_one([1.5, 0.0], [0.0])
    assert sq.n_nodes == 2 and sq.centers_.tolist() == [[0.0, 0.0], [1.5, 0.0]]
    assert eu.n_nodes == 1
    np.testing.assert_allclose(eu.centers_, [[0.15, 0.0]], rtol=1e-15)


def test_euclidean_creates_where_squared_adapts():
    # node at (0,0), sample at (0.5, 0), a_t = 0.7:
    #   squared:   d = 0.25, a = 0.8   >= 0.7 -> adapt
    #   euclidean: d = 0.5,  a = 0.667 <  0.7 -> new node
    sq = TopologicalMap(a_t=0.7, e=0.1, s_t=2)
    eu = TopologicalMap(a_t=0.7, e=0.1, s_t=2, distance="euclidean")
    for m in (sq, eu):
        m.learn_one([0.0, 0.0], [0.0])
        m.learn_one([0.5, 0.0], [0.0])
    assert sq.n_nodes == 1 and eu.n_nodes == 2


@pytest.mark.parametrize("distance", ["squared", "euclidean"])
def test_activation_equal_to_threshold_adapts(distance):
    # sample at distance 1: d = 1 either way, a = 1/2 = a_t exactly; a_s < a_t is false -> adapt
    m = TopologicalMap(a_t=0.5, e=0.25, s_t=2, distance=distance)
    m.learn_one([0.0, 0.0], [0.0])
    m.learn_one([1.0, 0.0], [0.0])
    assert m.n_nodes == 1
    assert m.centers_.tolist() == [[0.25, 0.0]]  # c = 0 + 0.25 * (1 - 0)


def test_winner_is_argmax_and_lowest_index_on_ties():
    # a_t = 0.1: nodes at (0,0) and (4,0) (d = 16, a = 1/17 < 0.1 creates node 1)
    m = TopologicalMap(a_t=0.1, e=0.5, s_t=2)
    m.learn_one([0.0, 0.0], [0.0])
    m.learn_one([4.0, 0.0], [0.0])
    assert m.n_nodes == 2 and m.current_node_ == 1
    # (2, 0): d = 4 to both, a = 0.2 >= 0.1 for both: the tie goes to node 0
    assert m.nearest_node([2.0, 0.0]) == 0
    emitted = m.learn_one([2.0, 0.0], [0.0])
    assert m.current_node_ == 0
    assert m.centers_.tolist() == [[1.0, 0.0], [4.0, 0.0]]  # c_0 = 0 + 0.5 * 2
    assert emitted is not None  # moving 1 -> 0 is a transition
    # now (3, 0): d_0 = 4, d_1 = 1 -> node 1 wins although node 0 is current
    m.learn_one([3.0, 0.0], [0.0])
    assert m.current_node_ == 1
    assert m.centers_.tolist() == [[1.0, 0.0], [3.5, 0.0]]


def test_new_node_edge_and_emitted_copy():
    # s_t = 3: o = log_4(1 + phi); phi = 1 -> 0.5, phi = 2 -> log_4 3 = 0.79248, phi = 3 -> 1
    m = TopologicalMap(a_t=0.5, e=0.1, s_t=3)
    m.learn_one([0.0, 0.0], [1.0, 0.0])
    assert m.learn_one([0.0, 0.0], [1.0, 0.0]) is None       # stays at node 0: no emission
    o0 = m.objects_[0].copy()
    np.testing.assert_allclose(o0, [math.log(3.0) / math.log(4.0), 0.0], rtol=1e-15)
    # far: new node 1, edge 0-1, emits o_0 as it is now
    em1 = m.learn_one([5.0, 0.0], [0.0, 1.0])
    assert m.n_nodes == 2 and m.edges_.tolist() == [[0, 1]] and m.current_node_ == 1
    assert same_bits(em1, o0)
    assert m.centers_[1].tolist() == [5.0, 0.0] and m.accumulators_[1].tolist() == [0.0, 1.0]
    # the emitted vector is a copy: writing to it does not touch the map
    em1[:] = 42.0
    assert same_bits(m.objects_[0], o0)
    # back to node 0: phi_0 = 3 -> o_0 = 1; emits o_1 = (0, 0.5); edge not duplicated
    em2 = m.learn_one([0.0, 0.0], [1.0, 0.0])
    np.testing.assert_allclose(em2, [0.0, 0.5], rtol=1e-15)
    np.testing.assert_allclose(m.objects_[0], [1.0, 0.0], rtol=1e-15)
    assert m.edges_.tolist() == [[0, 1]]
    # an emitted vector is a snapshot: a later change of its node does not change it
    em3 = m.learn_one([5.0, 0.0], [0.0, 1.0])       # leaves node 0 (o_0 = (1, 0))
    m.learn_one([5.0, 0.0], [0.0, 1.0])
    m.learn_one([0.0, 0.0], [0.0, 1.0])              # node 0 changes again
    np.testing.assert_allclose(em3, [1.0, 0.0], rtol=1e-15)
    assert m.objects_[0, 1] > 0.0


def test_accumulator_clipping_and_object_values():
    # s_t = 2, always at (0,0), r = (0.8, 0.3): o = log_3(1 + phi)
    #   phi_1 = (0.8, 0.3)             o = (log 1.8 / log 3, log 1.3 / log 3) = (0.53503, 0.23881)
    #   phi_2 = (1.6, 0.6)             o = (0.86975, 0.42781)
    #   phi_3 = (min(2.4, 2) = 2, 0.9) o = (1, 0.58425)
    #   phi_4 = (2, 1.2)               o = (1, 0.71768)
    #   phi_7 = (2, 2.1 -> 2)          o = (1, 1)
    m = TopologicalMap(a_t=0.5, e=0.1, s_t=2)
    expected_phi = [(0.8, 0.3), (1.6, 0.6), (2.0, 0.9), (2.0, 1.2), (2.0, 1.5), (2.0, 1.8), (2.0, 2.0)]
    for phi in expected_phi:
        m.learn_one([0.0, 0.0], [0.8, 0.3])
        np.testing.assert_allclose(m.accumulators_[0], phi, rtol=1e-12)
        want = [math.log(1.0 + v) / math.log(3.0) for v in phi]
        np.testing.assert_allclose(m.objects_[0], want, rtol=1e-12)
    assert m.accumulators_.max() == 2.0 and m.objects_.max() == 1.0
    np.testing.assert_allclose(m.objects_[0], [1.0, 1.0], rtol=1e-15)
    # spot-check two hand values
    m2 = TopologicalMap(a_t=0.5, e=0.1, s_t=2)
    m2.learn_one([0.0, 0.0], [0.8, 0.3])
    np.testing.assert_allclose(m2.objects_[0], [0.5350264, 0.2388144], rtol=1e-6)


def test_object_values_log_base_one_plus_st():
    # s_t = 7: o = log_8(1 + phi); phi = 1 -> 1/3, phi = 3 -> 2/3, phi = 7 -> 1
    m = TopologicalMap(a_t=0.5, e=0.1, s_t=7)
    seen = []
    for _ in range(9):
        m.learn_one([0.0, 0.0], [1.0, 0.0, 0.5])
        seen.append(m.objects_[0].copy())
    np.testing.assert_allclose(seen[0], [1 / 3, 0.0, math.log(1.5) / math.log(8.0)], rtol=1e-14)
    np.testing.assert_allclose(seen[2][0], 2 / 3, rtol=1e-14)
    np.testing.assert_allclose(seen[6][0], 1.0, rtol=1e-15)
    np.testing.assert_allclose(seen[8], [1.0, 0.0, math.log(5.5) / math.log(8.0)], rtol=1e-14)
    assert m.accumulators_[0].tolist() == [7.0, 0.0, 4.5]


def test_center_update():
    # c += e (p - c), e = 0.1, node 0 at (0,0); sample (0.5, 0.2): d = 0.29, a = 0.775 >= 0.5
    #   c = (0.05, 0.02); again: c = (0.05 + 0.1 * 0.45, 0.02 + 0.1 * 0.18) = (0.095, 0.038)
    m = TopologicalMap(a_t=0.5, e=0.1, s_t=2)
    m.learn_one([0.0, 0.0], [0.0])
    m.learn_one([0.5, 0.2], [0.0])
    np.testing.assert_allclose(m.centers_[0], [0.05, 0.02], rtol=1e-15)
    m.learn_one([0.5, 0.2], [0.0])
    np.testing.assert_allclose(m.centers_[0], [0.095, 0.038], rtol=1e-14)
    assert m.n_nodes == 1 and m.n_edges == 0


def test_back_and_forth_adds_one_edge_and_emits_every_transition():
    m = TopologicalMap(a_t=0.5, e=0.0, s_t=2)
    emits = [m.learn_one([0.0, 0.0], [1.0])]
    for i in range(10):
        emits.append(m.learn_one([5.0, 0.0] if i % 2 == 0 else [0.0, 0.0], [0.5]))
    assert m.n_nodes == 2
    assert m.edges_.tolist() == [[0, 1]]
    assert emits[0] is None and all(e is not None for e in emits[1:])


def test_no_self_loops_when_staying():
    m = TopologicalMap(a_t=0.5, e=0.1, s_t=2)
    out = [m.learn_one([0.1 * i, 0.0], [0.1]) for i in range(5)]  # all within d < 1 of node 0
    assert m.n_nodes == 1 and m.n_edges == 0 and all(o is None for o in out)
    assert m.learn_many([[0.0, 0.0]] * 5, [[0.2]] * 5).shape == (0, 1)
    assert m.n_edges == 0


def test_triangle_edges_in_creation_order_i_lt_j():
    m = TopologicalMap(a_t=0.5, e=0.0, s_t=2)
    for p in [(0, 0), (5, 0), (0, 5), (0, 0), (5, 0), (0, 5)]:
        m.learn_one(p, [0.0])
    assert m.edges_.tolist() == [[0, 1], [1, 2], [0, 2]]
    assert m.edges_.dtype == np.int64


def test_n_max_winner_adapts_at_the_limit():
    # n_max = 2; third sample (0, 9) is far from both but the map is full:
    # winner node 0 (d = 81 < d_1 = 106) adapts: c_0 = 0 + 0.5 (0, 9) = (0, 4.5),
    # phi_0 = 0.5 + 0.5 = 1; transition 1 -> 0 (edge exists) emits o_1
    m = TopologicalMap(a_t=0.5, e=0.5, s_t=3, n_max=2)
    m.learn_one([0.0, 0.0], [0.5])
    m.learn_one([5.0, 0.0], [0.25])
    em = m.learn_one([0.0, 9.0], [0.5])
    assert m.n_nodes == 2
    assert m.centers_.tolist() == [[0.0, 4.5], [5.0, 0.0]]
    assert m.accumulators_.tolist() == [[1.0], [0.25]]
    np.testing.assert_allclose(em, [math.log(1.25) / math.log(4.0)], rtol=1e-15)
    assert m.edges_.tolist() == [[0, 1]] and m.current_node_ == 0
    # learn_many honours it too
    m.learn_many(np.arange(40.0).reshape(20, 2) * 10.0, np.full((20, 1), 0.1))
    assert m.n_nodes == 2


def test_n_max_one_never_makes_edges():
    m = TopologicalMap(a_t=0.5, e=0.5, s_t=3, n_max=1)
    out = m.learn_many([[0.0, 0.0], [10.0, 0.0], [0.0, 10.0]], [[0.1], [0.1], [0.1]])
    assert m.n_nodes == 1 and m.n_edges == 0 and out.shape == (0, 1)
    assert m.centers_.tolist() == [[2.5, 5.0]]  # (0,0) -> (5,0) -> (2.5, 5)


def _random_stream(rng, T, n_obj=3, step=0.6, zero_frac=0.5):
    P = np.cumsum(rng.normal(0.0, step, size=(T, 2)), axis=0)
    R = rng.random((T, n_obj))
    R[rng.random((T, n_obj)) < zero_frac] = 0.0
    return P, R


def test_learn_many_equals_learn_one():
    rng = np.random.default_rng(3)
    P, R = _random_stream(rng, 2000)
    a = TopologicalMap(a_t=0.6, e=0.05, s_t=4)
    b = TopologicalMap(a_t=0.6, e=0.05, s_t=4)
    emits_a = [e for e in (a.learn_one(p, r) for p, r in zip(P, R)) if e is not None]
    emits_b = np.concatenate([b.learn_many(P[:1], R[:1]), b.learn_many(P[1:300], R[1:300]),
                              b.learn_many(P[300:], R[300:])])
    assert a.n_nodes > tm.LINEAR_SEARCH_MAX_NODES  # large enough for the grid search to take over
    assert states_equal(a.get_state(), b.get_state())
    assert same_bits(np.array(emits_a), emits_b)


def test_node_ids_stable():
    rng = np.random.default_rng(5)
    P, R = _random_stream(rng, 300)
    m = TopologicalMap(a_t=0.6, e=0.05, s_t=4)
    m.learn_one(P[0], R[0])
    prev = m.get_state()
    for p, r in zip(P[1:], R[1:]):
        m.learn_one(p, r)
        cur = m.get_state()
        k = prev["centers"].shape[0]
        changed = np.flatnonzero(np.any(cur["centers"][:k] != prev["centers"], axis=1)
                                 | np.any(cur["accumulators"][:k] != prev["accumulators"], axis=1))
        assert len(changed) <= 1  # only the winner changes; nodes are never renumbered
        assert cur["centers"].shape[0] - k in (0, 1)
        assert same_bits(cur["edges"][: prev["edges"].shape[0]], prev["edges"])  # edges only appended
        prev = cur


def test_attribute_reads_are_copies():
    m = TopologicalMap(a_t=0.5, e=0.1, s_t=2)
    m.learn_many([[0.0, 0.0], [5.0, 0.0]], [[0.5], [0.5]])
    before = m.get_state()
    m.centers_[:] = 7.0
    m.objects_[:] = 7.0
    m.accumulators_[:] = 7.0
    m.edges_[:] = 0
    assert states_equal(before, m.get_state())


def test_to_networkx_attributes():
    m = TopologicalMap(a_t=0.5, e=0.1, s_t=2)
    for p, r in [((0, 0), (0.5, 0.0)), ((5, 0), (0.0, 1.0)), ((0, 5), (0.2, 0.2)), ((0, 0), (0.1, 0.0))]:
        m.learn_one(p, r)
    g = m.to_networkx()
    assert list(g.nodes) == [0, 1, 2]
    assert {tuple(sorted(e)) for e in g.edges} == {(0, 1), (1, 2), (0, 2)}
    for j in range(3):
        assert g.nodes[j]["pos"] == tuple(m.centers_[j].tolist())
        assert same_bits(g.nodes[j]["objects"], m.objects_[j])
    g.nodes[0]["objects"][:] = 9.0   # the graph holds copies
    assert m.objects_[0, 0] != 9.0


def test_nearest_node_hand_cases_and_no_learning():
    m = TopologicalMap(a_t=0.5, e=0.1, s_t=2)
    with pytest.raises(NotFittedError):
        m.nearest_node([0.0, 0.0])
    for p in [(0, 0), (5, 0), (0, 5)]:
        m.learn_one(p, [0.0])
    before = m.get_state()
    assert m.nearest_node([4.0, 1.0]) == 1
    assert m.nearest_node([1.0, 1.0]) == 0
    assert m.nearest_node([0.0, 4.0]) == 2
    assert m.nearest_node([2.5, 0.0]) == 0       # equidistant from 0 and 1
    assert m.nearest_node([2.5, 2.5]) == 0       # d = 12.5 to all three nodes
    assert m.nearest_node([100.0, -100.0]) == 1  # far away: still the argmax
    assert states_equal(before, m.get_state())
    with pytest.raises(InputError, match="position"):
        m.nearest_node([1.0, np.nan])
    assert isinstance(NotFittedError("x"), ValueError)


# ------------------------------------------------------------ grid search exactness


@st.composite
def grid_maps(draw):
    seed = draw(st.integers(0, 2 ** 32 - 1))
    rng = np.random.default_rng(seed)
    n = draw(st.integers(60, 2000))
    a_t = draw(st.sampled_from([0.05, 0.3, A_T, 0.9, 0.99, 0.999999, 1.0]))
    distance = draw(st.sampled_from(["squared", "euclidean"]))
    r = 1.0 / a_t - 1.0
    h = math.sqrt(r) if distance == "squared" else r  # the map's cell size
    h = max(h, 1e-6)
    spread = draw(st.sampled_from([0.1, 1.0, 3.0, 10.0]))
    side = h * math.sqrt(n) * spread
    offset = draw(st.sampled_from([0.0, -37.5 * h, 1e3, -1e5]))
    layout = draw(st.sampled_from(["uniform", "lattice", "clusters", "line"]))
    if layout == "uniform":
        c = rng.uniform(0.0, side, size=(n, 2))
    elif layout == "lattice":  # exactly on cell boundaries and half-cells: many exact ties
        c = rng.integers(0, max(2, int(2 * math.sqrt(n) * spread)), size=(n, 2)) * (h / 2.0)
    elif layout == "clusters":
        k = max(1, n // 50)
        mu = rng.uniform(0.0, side, size=(k, 2))
        c = mu[rng.integers(0, k, n)] + rng.normal(0.0, h * 0.3, size=(n, 2))
    else:  # a corridor
        c = np.stack([rng.uniform(0.0, side, n), rng.normal(0.0, 0.01 * h, n)], axis=1)
    dup = draw(st.floats(0.0, 0.3))
    nd = int(dup * n)
    if nd:
        c[rng.integers(0, n, nd)] = c[rng.integers(0, n, nd)]  # exact duplicates
    c = c + offset
    return c, a_t, distance, h, rng


def _queries(c, h, rng):
    n = c.shape[0]
    lo, hi = c.min(axis=0), c.max(axis=0)
    span = np.maximum(hi - lo, h)
    q = [
        rng.uniform(lo - span, hi + span, size=(40, 2)),                      # in and around
        c[rng.integers(0, n, 20)],                                              # exactly on nodes
        c[rng.integers(0, n, 20)] + rng.normal(0.0, 1e-9 * (1 + np.abs(lo).max()), (20, 2)),
        (c[rng.integers(0, n, 30)] + c[rng.integers(0, n, 30)]) / 2.0,        # midpoints: ties
        np.floor(rng.uniform(lo, hi, size=(20, 2)) / h) * h,                   # cell corners
        lo + (hi - lo) * rng.choice([-50.0, -3.0, 4.0, 60.0], size=(10, 2)),  # far away
        np.array([[1e12, -1e12], [-1e30, 1e30], [0.0, 0.0]]),
    ]
    return np.concatenate(q)


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(grid_maps())
def test_grid_nearest_node_equals_brute_force(args):
    c, a_t, distance, h, rng = args
    with linear_search_max(0):  # the grid serves every query (with its own scan fallback)
        m = map_with_centers(c, a_t=a_t, distance=distance)
    assert m.n_nodes == c.shape[0]
    assert m._arrays[-1][tm.S_GRID_OK] == getattr(tm, "GRID_ACTIVE", 1)  # the grid is in use
    for q in _queries(c, h, rng):
        want = brute_winner(c, q, euclidean=(distance == "euclidean"))
        assert m.nearest_node(q) == want, (q.tolist(), want)


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2 ** 32 - 1), n=st.integers(60, 600),
       distance=st.sampled_from(["squared", "euclidean"]))
def test_grid_forced_on_for_small_maps(seed, n, distance):
    rng = np.random.default_rng(seed)
    c = rng.integers(-8, 8, size=(n, 2)) * 0.5 + rng.choice([0.0, 1e-12], size=(n, 2))
    with linear_search_max(0):
        m = map_with_centers(c[: rng.integers(1, 60)], a_t=0.6, distance=distance)
    cc = m.centers_
    for q in np.concatenate([rng.uniform(-6, 6, (30, 2)), (cc[:10] + cc[-10:]) / 2]):
        assert m.nearest_node(q) == brute_winner(cc, q, euclidean=(distance == "euclidean"))
    # the default (scan below LINEAR_SEARCH_MAX_NODES) gives the same answers
    m2 = map_with_centers(cc, a_t=0.6, distance=distance)
    for q in rng.uniform(-6, 6, (30, 2)):
        assert m2.nearest_node(q) == m.nearest_node(q)


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 2 ** 32 - 1), T=st.integers(50, 1500),
       a_t=st.sampled_from([0.2, A_T, 0.9]), step=st.sampled_from([0.3, 1.0, 3.0]),
       distance=st.sampled_from(["squared", "euclidean"]))
def test_learning_with_grid_equals_linear_scan(seed, T, a_t, step, distance):
    rng = np.random.default_rng(seed)
    P, R = _random_stream(rng, T, n_obj=2, step=step)
    P[rng.random(T) < 0.1] = P[0]  # exact revisits of one position
    maps = []
    for limit in (0, 10 ** 12):
        with linear_search_max(limit):
            m = TopologicalMap(a_t=a_t, e=0.05, s_t=3, distance=distance)
            emits = m.learn_many(P, R)
            maps.append((m.get_state(), emits))
    assert states_equal(maps[0][0], maps[1][0])
    assert same_bits(maps[0][1], maps[1][1])



def test_a_node_that_moves_into_the_cell_below_is_found_there():
    """With the grid on and cells 1 m wide (a_t = 0.5), node 0 adapts from y = 1.02 to
    0.98, into the cell of the query point (0.5, 0.8). There node 0 (0.0324 away) is
    nearer than node 1 (0.0361), and both are nearer than the cell's edge (0.2, squared
    0.04), so the search ends with that cell: node 0 must have been filed again."""
    with linear_search_max(0):
        m = TopologicalMap(a_t=0.5, e=0.5, s_t=2)
        m.set_state({"centers": np.array([[0.5, 1.02], [0.31, 0.8]]), "accumulators": np.zeros((2, 2)),
                     "objects": np.zeros((2, 2)), "edges": np.zeros((0, 2), dtype=np.int64),
                     "current": np.array([1], dtype=np.int64), "n_objects": np.array([2], dtype=np.int64)})
        m.learn_one([0.5, 0.94], [0.0, 0.0])  # node 0 wins (0.0064 away) and moves half way
    assert m.n_nodes == 2 and m.centers_[0].tolist() == pytest.approx([0.5, 0.98])
    assert m.nearest_node([0.5, 0.8]) == 0
    for q in ([0.5, 0.99], [0.4, 0.7], [0.31, 0.81], [0.5, 1.5]):
        assert m.nearest_node(q) == brute_winner(m.centers_, np.array(q)), q


# ------------------------------------------------------------------ invariants


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 2 ** 32 - 1), T=st.integers(1, 400), n_obj=st.integers(1, 5),
       a_t=st.floats(0.05, 0.99), e=st.floats(0.0, 1.0), s_t=st.integers(1, 15),
       n_max=st.one_of(st.none(), st.integers(1, 30)), step=st.sampled_from([0.1, 1.0, 5.0]),
       distance=st.sampled_from(["squared", "euclidean"]))
def test_invariants_on_random_streams(seed, T, n_obj, a_t, e, s_t, n_max, step, distance):
    rng = np.random.default_rng(seed)
    P, R = _random_stream(rng, T, n_obj=n_obj, step=step)
    R[rng.random(R.shape) < 0.1] = 1.0
    m = TopologicalMap(a_t=a_t, e=e, s_t=s_t, n_max=n_max, distance=distance)
    half = T // 2
    emits = [m.learn_many(P[:half], R[:half])] if half else []
    emits += [m.learn_one(p, r) for p, r in zip(P[half:], R[half:])]
    edges = m.edges_
    assert edges.shape == (m.n_edges, 2)
    assert np.all(edges[:, 0] < edges[:, 1])                    # i < j, so no self-loops
    assert len({tuple(x) for x in edges.tolist()}) == len(edges)  # no duplicates
    assert edges.size == 0 or (edges.min() >= 0 and edges.max() < m.n_nodes)
    o, phi = m.objects_, m.accumulators_
    assert np.all((o >= 0.0) & (o <= 1.0))
    assert np.all((phi >= 0.0) & (phi <= s_t))
    assert 1 <= m.n_nodes <= (n_max if n_max is not None else T)
    assert 0 <= m.current_node_ < m.n_nodes
    # the map is connected: every node was created from the current one
    g = m.to_networkx()
    import networkx as nx
    assert nx.is_connected(g)
    for em in emits:
        if em is not None:
            assert np.all((em >= 0.0) & (em <= 1.0))


# ------------------------------------------------------------------- validation


def _trained_map():
    m = TopologicalMap(a_t=0.5, e=0.1, s_t=2)
    m.learn_many([[0.0, 0.0], [5.0, 0.0], [5.1, 0.0]], [[0.1, 0.2, 0.3], [0.0, 1.0, 0.0], [0.5, 0.5, 0.5]])
    return m


BAD_CALLS = [
    # (method, args, message fragment)
    ("learn_one", ([0.0, 0.0, 0.0], [0.1, 0.2, 0.3]), "position"),
    ("learn_one", ([[0.0, 0.0]], [0.1, 0.2, 0.3]), "position"),
    ("learn_one", (0.0, [0.1, 0.2, 0.3]), "position"),
    ("learn_one", ([0.0, 0.0], [[0.1, 0.2, 0.3]]), "objects"),
    ("learn_one", ([0.0, 0.0], [0.1, 0.2]), "dimension"),
    ("learn_one", ([0.0, 0.0], [0.1, 0.2, 0.3, 0.4]), "dimension"),
    ("learn_one", ([np.nan, 0.0], [0.1, 0.2, 0.3]), "NaN"),
    ("learn_one", ([0.0, np.inf], [0.1, 0.2, 0.3]), "inf"),
    ("learn_one", ([0.0, 0.0], [0.1, np.nan, 0.3]), "NaN"),
    ("learn_one", ([0.0, 0.0], [0.1, 1.5, 0.3]), "outside"),
    ("learn_one", ([0.0, 0.0], [-0.01, 0.5, 0.3]), "outside"),
    ("learn_one", ([0.0, 0.0], []), "empty"),
    ("learn_one", ([], [0.1, 0.2, 0.3]), "position"),
    ("learn_one", (["a", "b"], [0.1, 0.2, 0.3]), "dtype"),
    ("learn_one", ([0.0, 0.0], ["x", "y", "z"]), "dtype"),
    ("learn_one", ([0.0, 0.0], np.array([0.1, 0.2, 0.3], dtype=complex)), "dtype"),
    ("learn_one", ([0.0, 0.0], [[0.1], [0.2, 0.3]]), "objects"),
    ("learn_one", ([1e200, 0.0], [0.1, 0.2, 0.3]), "position"),
    ("learn_many", ([[0.0, 0.0], [1.0, 1.0]], [[0.1, 0.2, 0.3]]), "positions"),
    ("learn_many", ([[0.0, 0.0]], [[0.1, 0.2, 0.3], [0.1, 0.2, 0.3]]), "positions"),
    ("learn_many", (np.zeros((0, 2)), np.zeros((0, 3))), "no samples"),
    ("learn_many", ([[0.0, 0.0]], [[0.1, 0.2]]), "dimension"),
    ("learn_many", ([[0.0, 0.0, 1.0]], [[0.1, 0.2, 0.3]]), "dimension"),
    ("learn_many", ([0.0, 0.0], [0.1, 0.2, 0.3]), "2-D"),
    ("learn_many", ([[0.0, 0.0], [1.0, np.nan]], [[0.1, 0.2, 0.3]] * 2), "NaN"),
    ("learn_many", ([[0.0, 0.0], [1.0, 1.0]], [[0.1, 0.2, 0.3], [0.1, 0.2, 1.01]]), "outside"),
    ("learn_many", ([[0.0, 0.0]], np.zeros((1, 0))), "zero dimensions"),
    ("learn_many", ([["a", "b"]], [[0.1, 0.2, 0.3]]), "dtype"),
    ("nearest_node", ([0.0, 0.0, 0.0],), "position"),
    ("nearest_node", ([np.inf, 0.0],), "inf"),
]


@pytest.mark.parametrize("method,args,fragment", BAD_CALLS)
def test_rejected_input_leaves_state_unchanged(method, args, fragment):
    m = _trained_map()
    before = m.get_state()
    with pytest.raises(InputError, match=fragment) as info:
        getattr(m, method)(*args)
    assert isinstance(info.value, ValueError)
    assert states_equal(before, m.get_state())
    # the map still works as before: the same next sample gives the same result
    ref = _trained_map()
    assert same_bits(m.learn_one([0.2, 0.0], [0.3, 0.3, 0.3]), ref.learn_one([0.2, 0.0], [0.3, 0.3, 0.3]))
    assert states_equal(ref.get_state(), m.get_state())


@pytest.mark.parametrize("method,args,fragment", [c for c in BAD_CALLS
                                                  if c[0] != "nearest_node" and c[2] != "dimension"])
def test_rejected_first_input_allocates_nothing(method, args, fragment):
    m = TopologicalMap(a_t=0.5, e=0.1, s_t=2)
    with pytest.raises(InputError, match=fragment):
        getattr(m, method)(*args)
    assert m.n_nodes == 0 and m.n_objects is None and m.current_node_ == -1
    m.learn_one([0.0, 0.0], [0.5])   # any dimension is still accepted
    assert m.n_objects == 1


def test_dimension_fixed_by_first_sample():
    m = TopologicalMap(a_t=0.5, e=0.1, s_t=2)
    m.learn_many([[0.0, 0.0]], [[0.1, 0.2]])
    with pytest.raises(InputError, match="expected dimension 2, got 3"):
        m.learn_one([0.0, 0.0], [0.1, 0.2, 0.3])
    with pytest.raises(InputError, match="expected dimension 2, got 1"):
        m.learn_many([[0.0, 0.0]], [[0.1]])


@pytest.mark.parametrize("params,fragment", [
    ({"a_t": 0.0, "e": 0.1, "s_t": 2}, "a_t"),
    ({"a_t": 1.5, "e": 0.1, "s_t": 2}, "a_t"),
    ({"a_t": 0.5, "e": -0.1, "s_t": 2}, "e"),
    ({"a_t": 0.5, "e": 0.1, "s_t": 0}, "s_t"),
    ({"a_t": 0.5, "e": 0.1, "s_t": 2, "n_max": 0}, "n_max"),
    ({"a_t": 0.5, "e": 0.1, "s_t": 2, "n_max": 2.5}, "n_max"),
    ({"a_t": 0.5, "e": 0.1, "s_t": 2, "distance": "manhattan"}, "distance"),
    ({"a_t": float("nan"), "e": 0.1, "s_t": 2}, "a_t"),
])
def test_bad_parameters_rejected_at_first_sample(params, fragment):
    m = TopologicalMap(**params)
    with pytest.raises(InputError, match=fragment):
        m.learn_one([0.0, 0.0], [0.5])
    assert m.n_nodes == 0 and m.n_objects is None


def test_input_error_is_exported_value_error():
    assert issubclass(semmap.InputError, ValueError)
    assert issubclass(semmap.NotFittedError, semmap.InputError)


# ------------------------------------------------------- linear scan exactness

def test_scan_tie_of_activations_goes_to_the_lowest_index_not_the_closest_node():
    # a = 1/(1+d) rounds to 1.0 for both: node 0 wins although node 1 is closer
    m = map_with_centers([[1e-9, 0.0], [0.0, 0.0], [5.0, 5.0]], a_t=0.5)
    assert 1.0 / (1.0 + 1e-18) == 1.0
    assert m.nearest_node([0.0, 0.0]) == 0
    # far away: node 0 is farther than node 1 by one ulp of d, and 1/(1+d) rounds
    # both to the same activation, so the tie goes to node 0
    x = 2.0 ** 25 * (1 - 1e-9)
    c = np.array([[x, 0.26], [x, 0.0]])
    d = (c ** 2).sum(axis=1)
    assert d[0] > d[1] and 1.0 / (1.0 + d[0]) == 1.0 / (1.0 + d[1])
    m = map_with_centers(c, a_t=0.5)
    assert m.nearest_node([0.0, 0.0]) == brute_winner(c, np.zeros(2)) == 0
    m = map_with_centers(c[::-1], a_t=0.5)
    assert m.nearest_node([0.0, 0.0]) == 0  # now node 0 is the closer one


@st.composite
def near_tie_maps(draw):
    """Small maps (scanned, no grid) built to make the activations of different
    nodes round to the same value: duplicates, ulp-sized offsets, points at equal
    or nearly equal distances, tiny and huge scales."""
    seed = draw(st.integers(0, 2 ** 32 - 1))
    rng = np.random.default_rng(seed)
    n = draw(st.integers(1, 95))
    scale = draw(st.sampled_from([1e-12, 1e-9, 1e-3, 1.0, 1e3, 1e7, 1e12]))
    base = rng.normal(0.0, scale, size=(n, 2))
    kind = draw(st.sampled_from(["ring", "ulps", "duplicates", "random", "far"]))
    if kind == "far":  # seen from the origin, distances differ by ulps of d: 1/(1+d) collides
        x = 2.0 ** draw(st.integers(5, 40)) * (1 - 1e-9)
        base = np.stack([np.full(n, x), rng.uniform(0.0, 2.0, n) * x * 2.0 ** -25], 1)
    elif kind == "ring":  # every node at (nearly) the same distance from the origin
        ang = rng.uniform(0, 2 * np.pi, n)
        base = np.stack([np.cos(ang), np.sin(ang)], 1) * scale
    elif kind == "ulps":  # one point, moved by a few ulps
        base = np.full((n, 2), scale) + rng.integers(-4, 5, size=(n, 2)) * np.spacing(scale)
    elif kind == "duplicates":
        base = base[rng.integers(0, max(1, n // 3), n)]
    queries = np.concatenate([np.zeros((1, 2)), base[rng.integers(0, n, 5)],
                              rng.normal(0.0, scale, size=(5, 2)),
                              rng.normal(0.0, 1e6 * scale, size=(3, 2))])
    distance = draw(st.sampled_from(["squared", "euclidean"]))
    return base, queries, distance


@settings(max_examples=200, deadline=None)
@given(near_tie_maps())
def test_scan_equals_brute_force_argmax_on_near_ties(args):
    c, queries, distance = args
    m = map_with_centers(c, a_t=0.5, distance=distance)
    assert m._arrays[-1][tm.S_GRID_OK] == tm.GRID_LATER  # the linear scan serves every query
    for q in queries:
        assert m.nearest_node(q) == brute_winner(m.centers_, q, euclidean=(distance == "euclidean")), q.tolist()


@pytest.mark.parametrize("far_at", [10, 150, 299])
def test_a_node_beyond_the_grid_range_switches_to_the_scan(far_at):
    """A node whose cell index would overflow turns the grid off for good, before
    it is built (10), while it is in use (150) or at the end (299); learning and
    growing go on with the scan, exactly as a map that never had a grid."""
    rng = np.random.default_rng(far_at)
    P, R = _random_stream(rng, 400, step=2.0)
    P[far_at] = [3e17, -1e16]  # beyond 2^50 cells of about 0.9 m
    P[far_at + 1:far_at + 3] = [[3e17, -1e16 + 5.0], [3e17 + 5.0, -1e16]]
    with linear_search_max(10 ** 12):
        ref = TopologicalMap(a_t=A_T, e=0.05, s_t=4)
        ref_emits = ref.learn_many(P, R)
    m = TopologicalMap(a_t=A_T, e=0.05, s_t=4)
    emits = m.learn_many(P, R)
    assert m.n_nodes > tm.LINEAR_SEARCH_MAX_NODES
    assert m._arrays[-1][tm.S_GRID_OK] == tm.GRID_OFF
    assert emits.tobytes() == ref_emits.tobytes()
    for k, v in ref.get_state().items():
        assert m.get_state()[k].tobytes() == v.tobytes(), k
    for q in np.concatenate([P[::17], [[3e17, -1e16], [0.0, 0.0]]]):
        assert m.nearest_node(q) == brute_winner(m.centers_, q)


# ------------------------------------------------------------------ saved state


def _walk(seed, n, n_obj=3):
    """A random walk with steps of about a node spacing and noisy object readings."""
    rng = np.random.default_rng(seed)
    positions = np.cumsum(rng.normal(0.0, 1.5, (n, 2)), axis=0)
    objects = np.clip(rng.random((n, n_obj)) * (rng.random((n, 1)) < 0.7), 0.0, 1.0)
    return positions, objects


@pytest.mark.parametrize("linear_max", [10 ** 12, 0])  # the linear scan, then the grid, for every map size
def test_a_saved_state_continues_learning_bit_for_bit(linear_max):
    """Saved mid-stream (past the first allocation of 128 nodes) and set into a new map,
    the state reads back as it was saved, and the map learns on exactly as one that was
    never saved: centers, accumulators, objects, edges and the current node."""
    P, R = _walk(5, 700)
    with linear_search_max(linear_max):
        whole = TopologicalMap(a_t=A_T, e=E, s_t=5)
        whole.learn_many(P, R)
        first = TopologicalMap(a_t=A_T, e=E, s_t=5)
        first.learn_many(P[:400], R[:400])
        saved = first.get_state()
        assert saved["centers"].shape[0] > 128 and saved["edges"].shape[0] > 128
        assert saved["accumulators"].any() and not np.array_equal(saved["accumulators"], saved["objects"])
        again = TopologicalMap(a_t=A_T, e=E, s_t=5).set_state(saved)
        assert states_equal(again.get_state(), saved)
        assert again.nearest_node(P[399]) == first.nearest_node(P[399])
        again.learn_many(P[400:], R[400:])
    assert states_equal(again.get_state(), whole.get_state())


def test_a_saved_map_with_more_edges_than_the_first_allocation_round_trips():
    """Every pair of 30 nodes joined: 435 edges, more than the 2 x 128 rows allocated
    first. The edges read back in their order, and learning near a node adds no edge
    twice (the edge lists were rebuilt from the pairs)."""
    k = 30
    centers = np.column_stack([np.arange(k) * 5.0, np.zeros(k)])
    edges = np.array([(i, j) for i in range(k) for j in range(i + 1, k)], dtype=np.int64)
    m = TopologicalMap(a_t=0.5, e=0.1, s_t=2)
    m.set_state({"centers": centers, "accumulators": np.zeros((k, 2)), "objects": np.zeros((k, 2)),
                 "edges": edges, "current": np.array([0], dtype=np.int64),
                 "n_objects": np.array([2], dtype=np.int64)})
    assert same_bits(m.edges_, edges) and same_bits(m.centers_, centers)
    for j in (5, 0, 29, 5):  # back and forth between joined nodes
        m.learn_one(centers[j], [0.5, 0.0])
    assert m.n_nodes == k and same_bits(m.edges_, edges)
    m.learn_one([500.0, 0.0], [0.0, 0.5])  # far from all: a new node, joined to the current one
    assert m.n_nodes == k + 1
    assert m.edges_.tolist() == edges.tolist() + [[5, k]]



def test_a_map_without_nodes_reads_empty_and_round_trips():
    fresh = TopologicalMap(a_t=0.5, e=0.1, s_t=2)
    assert fresh.centers_.shape == (0, 2) and fresh.edges_.shape == (0, 2) and fresh.edges_.dtype == np.int64
    assert fresh.accumulators_.shape == (0, 0) and fresh.n_nodes == 0 and fresh.current_node_ == -1
    assert fresh.n_objects is None
    roomy = TopologicalMap(a_t=0.5, e=0.1, s_t=2)
    roomy.make_room(3)  # allocated for 3 objects, still without a node
    assert roomy.n_objects == 3 and roomy.accumulators_.shape == (0, 3) and roomy.centers_.shape == (0, 2)
    saved = roomy.get_state()
    assert int(saved["current"][0]) == -1
    back = TopologicalMap(a_t=0.5, e=0.1, s_t=2).set_state(saved)
    assert states_equal(back.get_state(), saved)
    back.learn_one([1.0, 2.0], [0.1, 0.2, 0.3])
    roomy.learn_one([1.0, 2.0], [0.1, 0.2, 0.3])
    roomy.make_room(3)  # again, with a node: keeps it
    assert states_equal(back.get_state(), roomy.get_state()) and roomy.n_nodes == 1



def _three_node_state(**change):
    st = {"centers": np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]]), "accumulators": np.full((3, 2), 0.5),
          "objects": np.full((3, 2), 0.2), "edges": np.array([[0, 1], [1, 2]], dtype=np.int64),
          "current": np.array([2], dtype=np.int64), "n_objects": np.array([2], dtype=np.int64)}
    st.update(change)
    return st


@pytest.mark.parametrize("change,message", [
    ({"centers": np.zeros((3, 3))}, r"centers of shape \(3, 3\), expected \(K, 2\)"),
    ({"centers": np.zeros(6)}, r"centers of shape \(6,\), expected \(K, 2\)"),
    ({"accumulators": np.zeros((3, 3))}, r"accumulators of shape \(3, 3\), expected \(3, 2\)"),
    ({"objects": np.zeros((2, 2))}, r"objects of shape \(2, 2\), expected \(3, 2\)"),
    ({"centers": np.array([[0.0, 0.0], [np.nan, 0.0], [2.0, 0.0]])}, "centers contain NaN or inf"),
    ({"objects": np.full((3, 2), np.inf)}, "objects contain NaN or inf"),
    ({"edges": np.array([[0, 1], [-1, 2]])}, "an edge is not a pair i < j of existing nodes"),
    ({"edges": np.array([[0, 1], [1, 3]])}, "an edge is not a pair i < j of existing nodes"),
    ({"edges": np.array([[0, 1], [2, 1]])}, "an edge is not a pair i < j of existing nodes"),
    ({"edges": np.array([[0, 1], [1, 1]])}, "an edge is not a pair i < j of existing nodes"),
    ({"edges": np.array([[0, 1], [0, 1]])}, "duplicate edges"),
    ({"current": np.array([3])}, r"current node 3 outside 0\.\.2"),
    ({"current": np.array([-1])}, r"current node -1 outside 0\.\.2"),  # a map with nodes has a current one
    ({"current": np.array([-2])}, r"current node -2 outside 0\.\.2"),
])
def test_a_saved_map_that_does_not_fit_together_is_refused_and_changes_nothing(change, message):
    m = TopologicalMap(a_t=0.5, e=0.1, s_t=2)
    m.learn_many([[0.0, 5.0], [3.0, 5.0]], [[0.1, 0.0], [0.0, 0.2]])
    before = m.get_state()
    with pytest.raises(InputError, match="saved map: " + message):
        m.set_state(_three_node_state(**change))
    assert states_equal(before, m.get_state())
    assert states_equal(TopologicalMap(a_t=0.5, e=0.1, s_t=2).set_state(_three_node_state()).get_state(),
                        _three_node_state())


def test_object_vector_is_the_nodes_row_of_objects():
    m = TopologicalMap(a_t=0.5, e=0.1, s_t=2)
    m.learn_many([[0.0, 0.0], [5.0, 0.0], [5.1, 0.0]], [[0.1, 0.2, 0.3], [0.0, 1.0, 0.0], [0.5, 0.5, 0.5]])
    for j in range(m.n_nodes):
        assert same_bits(m.object_vector(j), m.objects_[j])
    assert not np.array_equal(m.objects_, m.accumulators_)  # o = log_{1+s_t}(1 + phi), not phi
    for bad in (-1, m.n_nodes):
        with pytest.raises(InputError, match=rf"node {bad}: the map has nodes 0\.\.{m.n_nodes - 1}"):
            m.object_vector(bad)


# ------------------------------------------------------------ real data (docs/method.md, section 5)
# (last in the file: they are the slow tests, and a mutation run stops at the first failure)


def _build_all(seqs, s_t):
    out = []
    for s in seqs:
        m = TopologicalMap(a_t=A_T, e=E, s_t=s_t)
        m.learn_many(s.positions, s.objects)
        out.append(m)
    return out


@pytest.mark.parametrize("s_t", [5, 7])
def test_cold_fidelity_and_grid_modes(cold_sequences, s_t, monkeypatch):
    default = _build_all(cold_sequences, s_t)
    for s, m in zip(cold_sequences, default):
        assert m.n_nodes == s.n_nodes, s.name
    assert sum(m.n_nodes for m in default) == 695
    assert sum(m.n_edges for m in default) == 710
    if s_t == 7:
        for s, m in zip(cold_sequences, default):
            np.testing.assert_allclose(m.objects_, s.node_objects, rtol=0, atol=1e-9, err_msg=s.name)

    # grid winner search forced on for every map size, then forced off: same maps, bit for bit
    monkeypatch.setattr(tm, "LINEAR_SEARCH_MAX_NODES", 0)
    grid = _build_all(cold_sequences, s_t)
    monkeypatch.setattr(tm, "LINEAR_SEARCH_MAX_NODES", 10 ** 12)
    linear = _build_all(cold_sequences, s_t)
    for s, a, b, c in zip(cold_sequences, default, grid, linear):
        for attr in ("centers_", "edges_", "objects_", "accumulators_"):
            assert same_bits(getattr(a, attr), getattr(b, attr)), (s.name, attr, "grid")
            assert same_bits(getattr(a, attr), getattr(c, attr)), (s.name, attr, "linear")


def test_cold_without_square_gives_786_nodes(cold_sequences):
    # Equation (1) of docs/method.md: the plain Euclidean distance printed in the paper gives 786 nodes.
    total = 0
    for s in cold_sequences:
        m = TopologicalMap(a_t=A_T, e=E, s_t=5, distance="euclidean")
        m.learn_many(s.positions, s.objects)
        total += m.n_nodes
    assert total == 786


def test_cold_edges_are_short(cold_sequences):
    # docs/method.md, section 4: an edge joins physically adjacent places; nodes are created about
    # sqrt(1/a_t - 1) = 0.897 apart, so no edge should be far longer than that.
    for s in cold_sequences[:6]:
        m = TopologicalMap(a_t=A_T, e=E, s_t=5)
        m.learn_many(s.positions, s.objects)
        c = m.centers_
        lengths = np.hypot(*(c[m.edges_[:, 0]] - c[m.edges_[:, 1]]).T)
        assert lengths.max() < 3.0, s.name
