"""Hand-computed cases and properties of semmap.core.metrics (docs/method.md, section 4)."""
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from semmap.exceptions import InputError
from semmap.core.metrics import (
    accuracy,
    max_matching,
    clustering_error,
    clustering_error_all_dims,
    n_clusters,
    topology_stats,
)

# ----------------------------------------------------------------------- accuracy


def test_accuracy_perfect_with_other_ids():
    assert accuracy([0, 0, 1, 1], [5, 5, 7, 7]) == 1.0


def test_accuracy_impure_clusters():
    # cluster "a" = categories (0, 0, 1) -> label 0, 2 correct;
    # cluster "b" = categories (1, 1, 2) -> label 1, 2 correct; 4 / 6.
    assert accuracy([0, 0, 1, 1, 1, 2], ["a", "a", "a", "b", "b", "b"]) == pytest.approx(4 / 6)


def test_accuracy_more_clusters_than_classes_is_not_penalized():
    # one cluster per item: every cluster is pure -> 1.0 although 6 clusters for 2 classes
    assert accuracy([0, 0, 0, 1, 1, 1], [0, 1, 2, 3, 4, 5]) == 1.0


def test_accuracy_single_cluster_is_majority_share():
    # one cluster labelled 0 (3 of 5 items)
    assert accuracy([0, 0, 0, 1, 2], [9, 9, 9, 9, 9]) == pytest.approx(3 / 5)


def test_accuracy_noise_items_count_as_wrong():
    # items 2 and 3 unassigned; clusters 1 and 2 are pure -> 2 / 4
    assert accuracy([0, 1, 0, 1], [1, 2, -1, -1], noise_label=-1) == 0.5


def test_accuracy_with_every_item_unassigned_is_zero():
    # no found cluster at all: no item is correct
    assert accuracy([0, 1, 1], [-1, -1, -1], noise_label=-1) == 0.0
    assert n_clusters([-1, -1], noise_label=-1) == 0


def test_float_labels_are_scored_and_nan_or_complex_labels_refused():
    assert accuracy([0.5, 0.5, 1.5], [2.0, 2.0, 3.0]) == 1.0
    with pytest.raises(InputError, match="NaN or inf"):
        accuracy([0.0, np.nan], [1, 1])
    with pytest.raises(InputError, match="NaN or inf"):
        n_clusters([1.0, np.inf])
    with pytest.raises(InputError, match="complex128 are not supported"):
        n_clusters(np.array([1 + 2j]))
    with pytest.raises(InputError, match="expected a 1-D array"):
        accuracy(0, 0)  # one label, not an array of them
    with pytest.raises(InputError, match="mutually comparable"):
        accuracy(np.array([0, "a"], dtype=object), [1, 1])


# ------------------------------------------------------------------ clustering error


def test_ce_perfect_is_one():
    assert clustering_error([0, 0, 1, 1, 2], [4, 4, 8, 8, 1]) == 1.0
    assert clustering_error_all_dims([0, 0, 1, 1, 2], [4, 4, 8, 8, 1]) == 1.0


def test_ce_penalizes_splitting_a_true_cluster():
    # True cluster {0,1,2,3} found as {0,1} and {2,3}; one dimension.
    # Only one found cluster can be matched: D_max = 2, |U| = 4 -> 1 - 2/4 = 0.5.
    true = [0, 0, 0, 0]
    split = [0, 0, 1, 1]
    assert clustering_error(true, split) == 0.5
    assert accuracy(true, split) == 1.0  # accuracy does not see the extra cluster
    assert clustering_error(true, split) < clustering_error(true, [0, 0, 0, 0])


def test_ce_penalizes_more_clusters_than_classes():
    # 2 true clusters of 3 items, 6 singleton found clusters: D_max = 1 + 1 = 2,
    # |U| = 6 -> 1 - 4/6 = 1/3.
    assert clustering_error([0, 0, 0, 1, 1, 1], [0, 1, 2, 3, 4, 5]) == pytest.approx(1 / 3)


def test_ce_merging_two_true_clusters():
    # {0,1} and {2,3} found as one cluster: matched with one of them, D_max = 2, |U| = 4.
    assert clustering_error([0, 0, 1, 1], [7, 7, 7, 7]) == 0.5


def test_ce_dimension_count_cancels_when_all_dims_relevant():
    true, pred = [0, 0, 0, 1, 1], [0, 0, 1, 1, 1]
    # D_max = 2 + 2 = 4 items, |U| = 5 items, times any number of dimensions
    assert clustering_error(true, pred, n_dims=18) == pytest.approx(0.8)
    assert clustering_error_all_dims(true, pred) == pytest.approx(0.8)
    with pytest.raises(TypeError):  # noise_label is keyword-only
        clustering_error_all_dims(true, pred, -1)
    with pytest.raises(TypeError):
        accuracy(true, pred, -1)
    with pytest.raises(TypeError):
        n_clusters(pred, -1)


def test_ce_relevance_threshold():
    # Two true clusters over 2 dims (all relevant): T0 = items {0,1}, T1 = items {2,3}.
    # Found A = {0,1} with relevances (0.9, 0.2), B = {2,3} with (0.6, 0.5).
    true, pred = [0, 0, 1, 1], ["A", "A", "B", "B"]
    relevances = {"A": [0.9, 0.2], "B": [0.6, 0.5]}
    # threshold 0.5 (inclusive, so B keeps dim 1 at exactly 0.5): A -> dim {0}, B -> dims {0,1}.
    #   T0∩A = 2 items x 1 dim = 2, T1∩B = 2 x 2 = 4: D_max = 6.
    #   U: every item has both dims through its true cluster: 4 x 2 = 8.  1 - 2/8 = 0.75
    assert clustering_error(true, pred, relevances) == pytest.approx(0.75)
    # threshold 0.55: B -> dim {0} only: D_max = 2 + 2 = 4, U = 8 -> 0.5
    assert clustering_error(true, pred, relevances, threshold=0.55) == pytest.approx(0.5)
    # threshold 0.1: everything relevant -> perfect
    assert clustering_error(true, pred, relevances, threshold=0.1) == 1.0
    # threshold 0.95: no relevant dimension at all -> D_max = 0 -> 0.0
    assert clustering_error(true, pred, relevances, threshold=0.95) == 0.0


def test_ce_relevances_as_aligned_array_and_extra_ids():
    true, pred = [0, 0, 1, 1], [3, 3, 1, 1]
    # rows aligned with sorted distinct ids (1, 3)
    aligned = np.array([[0.6, 0.5], [0.9, 0.2]])
    as_dict = {3: [0.9, 0.2], 1: [0.6, 0.5], 99: [0.0, 0.0]}  # id 99 scores no item: ignored
    assert clustering_error(true, pred, aligned) == pytest.approx(0.75)
    assert clustering_error(true, pred, as_dict) == pytest.approx(0.75)


def test_ce_found_dims_outside_true_dims_enlarge_union():
    # One true cluster of 2 items relevant in dim 0 only; the found cluster uses both dims.
    # D_max = 2 x 1 = 2; U = 2 items x |{0} ∪ {0,1}| = 4 -> 1 - 2/4 = 0.5
    score = clustering_error([0, 0], [1, 1], {1: [1.0, 1.0]}, true_relevances={0: [1, 0]})
    assert score == pytest.approx(0.5)
    # over 3 dims (true: {0}): D_max = 2 x 1, U = 2 x 3 -> 1 - 4/6; a zero flag is not relevant
    score = clustering_error([0, 0], [1, 1], {1: [1.0, 1.0, 1.0]}, true_relevances={0: [1, 0, 0]})
    assert score == pytest.approx(1 / 3)
    # nonzero flags are relevant, negative ones too: the same as [1, 0]
    score = clustering_error([0, 0], [1, 1], {1: [1.0, 1.0]}, true_relevances={0: [-1, 0]})
    assert score == pytest.approx(0.5)


def test_ce_noise_items_stay_in_the_union():
    # item 3 unassigned: D_max = 2 (T0∩F1) + 1 (T1∩F2) = 3 items, |U| = 4 -> 0.75
    assert clustering_error([0, 0, 1, 1], [1, 1, 2, -1], noise_label=-1) == pytest.approx(0.75)
    assert clustering_error([0, 1], [-1, -1], noise_label=-1) == 0.0
    # the noise label need not be the smallest value of pred
    assert clustering_error([0, 0, 1, 1], [1, 1, 2, 99], noise_label=99) == pytest.approx(0.75)
    assert accuracy([0, 1, 0, 1], [1, 2, 99, 99], noise_label=99) == 0.5
    # every item unassigned, relevances given (for no scored cluster): still 0.0
    assert clustering_error([0, 1], [-1, -1], {5: [1.0, 1.0]}, noise_label=-1) == 0.0


def test_ce_rejects_bad_input():
    with pytest.raises(InputError, match="same items"):
        clustering_error([0, 1], [0])
    with pytest.raises(InputError, match="same items"):
        clustering_error([0], [0, 1])
    with pytest.raises(InputError, match="no items"):
        clustering_error([], [])
    with pytest.raises(InputError, match=r"no relevance vector for cluster\(s\) \[2\]"):
        clustering_error([0, 0], [1, 2], {1: [1.0]})
    with pytest.raises(InputError, match="inconsistent numbers of dimensions"):
        clustering_error([0, 0], [1, 1], {1: [1.0, 0.0]}, n_dims=3)
    with pytest.raises(InputError, match="one row per distinct cluster"):
        clustering_error([0, 0], [1, 2], np.ones((3, 2)))
    with pytest.raises(InputError, match="NaN"):
        clustering_error([0, 0], [1, 1], {1: [np.nan]})
    with pytest.raises(ValueError):  # InputError is a ValueError
        accuracy([[0, 1]], [[0, 1]])
    with pytest.raises(InputError, match="expected a 1-D array of labels, got shape"):
        accuracy([[0, 1]], [[0, 1]])


def test_ce_rejects_bad_relevances_n_dims_and_threshold():
    with pytest.raises(InputError, match="1-D and of equal length"):
        clustering_error([0, 0], [1, 2], {1: [1.0], 2: [1.0, 0.0]})
    with pytest.raises(InputError, match="1-D and of equal length"):
        clustering_error([0, 0], [1, 1], {1: [[1.0]]})
    with pytest.raises(InputError, match="1-D and of equal length"):
        clustering_error([0, 0], [1, 1], {1: 0.5})
    with pytest.raises(InputError, match="one row per distinct cluster"):
        clustering_error([0, 0], [1, 1], np.ones(1))  # one value per cluster, not a row
    with pytest.raises(InputError, match="one row per distinct cluster"):
        clustering_error([0, 0], [1, 2], np.ones((1, 2)))  # fewer rows than clusters
    with pytest.raises(InputError, match="one row per distinct cluster"):
        clustering_error([0, 0], [1, 1], np.ones((1, 2, 2)))  # 3-D
    # the message names the first ten clusters without a vector
    with pytest.raises(InputError, match=r"cluster\(s\) \[0, 1, 2, 3, 4, 5, 6, 7, 8, 9\]$"):
        clustering_error([0] * 12, list(range(12)), {})
    with pytest.raises(InputError, match="must be numbers"):
        clustering_error([0, 0], [1, 1], {1: ["a"]})
    assert clustering_error([0, 1], [0, 1], n_dims=1) == 1.0
    for bad in (0, -2, 2.5):
        with pytest.raises(InputError, match="positive integer"):
            clustering_error([0, 1], [0, 1], n_dims=bad)
    with pytest.raises(InputError, match="finite"):
        clustering_error([0, 1], [0, 1], threshold=float("nan"))


def test_ce_without_any_relevant_micro_object_is_perfect():
    # no dimension is relevant for the found cluster (0.1 < 0.5) nor for the true one:
    # both clusterings are empty sets of micro-objects, and they agree
    assert clustering_error([0, 0], [1, 1], {1: [0.1]}, true_relevances={0: [0]}) == 1.0


# --------------------------------------------------------------------- n_clusters


def test_n_clusters_counts_distinct_assigned_ids():
    assert n_clusters([4, 4, 17, 2]) == 3
    assert n_clusters(["x"]) == 1
    assert n_clusters([-1, -1, 0], noise_label=-1) == 1
    assert n_clusters([3, 99, 9, 99], noise_label=99) == 2  # the noise label need not be the smallest


# ------------------------------------------------------------------ topology_stats


def test_topology_stats_line_with_shortcut():
    # 6 nodes at x = 0..5, chain edges of length 1 and one edge 0-5 of length 5.
    centers = [[x, 0.0] for x in range(6)]
    edges = [(0, 1), (1, 2), (2, 3), (3, 4), (4, 5), (0, 5)]
    stats = topology_stats(centers, edges)
    assert stats["n_nodes"] == 6 and stats["n_edges"] == 6 and stats["n_components"] == 1
    np.testing.assert_allclose(stats["edge_lengths"], [1, 1, 1, 1, 1, 5])
    assert stats["median_edge_length"] == 1.0 and stats["max_edge_length"] == 5.0
    assert stats["median_spacing"] == 1.0
    # 5 > 3 x 1: the shortcut is an outlier; with factor 6 it is not
    assert stats["outlier_edges"].tolist() == [[0, 5]] and stats["n_outlier_edges"] == 1
    assert topology_stats(centers, edges, factor=6.0)["n_outlier_edges"] == 0


def test_topology_stats_degenerate_maps():
    stats = topology_stats([[0.0, 0.0]], [])
    assert stats["n_nodes"] == 1 and stats["n_edges"] == 0 and stats["n_components"] == 1
    assert math.isnan(stats["median_edge_length"]) and math.isnan(stats["median_spacing"])
    assert stats["outlier_edges"].shape == (0, 2)
    # two separate pieces: nodes {0,1} joined, node 2 alone
    assert topology_stats([[0, 0], [1, 0], [9, 9]], [(0, 1)])["n_components"] == 2
    assert topology_stats([[9, 9], [0, 0], [1, 0]], [(1, 2)])["n_components"] == 2  # no edge at node 0


def test_topology_stats_rejects_bad_edges():
    with pytest.raises(InputError, match="out of range"):
        topology_stats([[0, 0], [1, 0]], [(0, 2)])
    with pytest.raises(InputError, match="shape"):
        topology_stats([[0, 0], [1, 0]], [0, 1])
    with pytest.raises(InputError, match="out of range"):
        topology_stats([[0, 0], [1, 0]], [(-1, 0)])
    with pytest.raises(InputError, match="out of range"):
        topology_stats([[0, 0], [1, 0]], [(0, 3)])
    with pytest.raises(InputError, match="shape"):
        topology_stats([[0, 0], [1, 0]], [[0], [1]])
    with pytest.raises(InputError, match="shape"):
        topology_stats([[0, 0], [1, 0]], [[0, 1, 1]])
    with pytest.raises(InputError, match="shape"):
        topology_stats([[0, 0], [1, 0]], np.zeros((1, 2, 2), dtype=int))
    with pytest.raises(InputError, match="integer array"):
        topology_stats([[0, 0], [1, 0]], [(0.0, 1.0)])


def test_topology_stats_rejects_bad_centers_and_factor():
    with pytest.raises(InputError, match="centers: expected a 2-D numeric array"):
        topology_stats([0.0, 1.0], [])
    with pytest.raises(InputError, match="centers: expected a 2-D numeric array"):
        topology_stats([["a", "b"]], [])
    with pytest.raises(InputError, match="centers: expected a 2-D numeric array"):
        topology_stats(np.zeros((2, 2, 2)), [])
    with pytest.raises(InputError, match="centers: contains NaN or inf"):
        topology_stats([[0.0, np.inf]], [])
    for bad in (0.0, -1.0, np.inf, np.nan):
        with pytest.raises(InputError, match="factor must be a positive number"):
            topology_stats([[0, 0], [1, 0]], [(0, 1)], factor=bad)
    assert topology_stats([[0, 0], [1, 0]], [(0, 1)], factor=0.5)["n_outlier_edges"] == 1  # 1 > 0.5 x 1


def test_topology_stats_two_nodes_and_no_node():
    stats = topology_stats([[0, 0], [3, 4]], [(0, 1)])
    assert stats["median_spacing"] == 5.0 and stats["median_edge_length"] == 5.0
    assert stats["max_edge_length"] == 5.0 and stats["n_outlier_edges"] == 0
    # an edge exactly 3 x the median (the default factor) is not an outlier: outliers exceed it
    line = topology_stats([[0, 0], [1, 0], [2, 0], [5, 0]], [(0, 1), (1, 2), (2, 3)])
    assert line["median_edge_length"] == 1.0 and line["n_outlier_edges"] == 0
    assert topology_stats([[0, 0], [1, 0], [2, 0], [5, 0]], [(0, 1), (1, 2), (2, 3)], factor=2.9)["n_outlier_edges"] == 1
    # 3.5 > 3 x 1 with the default factor
    assert topology_stats([[0, 0], [1, 0], [2, 0], [5.5, 0]], [(0, 1), (1, 2), (2, 3)])["n_outlier_edges"] == 1
    empty = topology_stats(np.zeros((0, 2)), [])
    assert (empty["n_nodes"], empty["n_edges"], empty["n_components"]) == (0, 0, 0)
    assert math.isnan(empty["median_spacing"]) and math.isnan(empty["max_edge_length"])


# ---------------------------------------------------------------------- properties

labelings = st.integers(min_value=1, max_value=30).flatmap(
    lambda n: st.tuples(
        st.lists(st.integers(0, 4), min_size=n, max_size=n),
        st.lists(st.integers(0, 6), min_size=n, max_size=n),
    )
)


def _relabel(labels, seed):
    """Apply a random bijection of ids to a labelling."""
    ids = sorted(set(labels))
    shuffled = np.random.default_rng(seed).permutation(len(ids))
    mapping = {old: 100 + int(new) for old, new in zip(ids, shuffled)}
    return [mapping[x] for x in labels], mapping


@settings(max_examples=150, deadline=None)
@given(labelings, st.integers(0, 2**32 - 1), st.floats(0.0, 1.0))
def test_scores_in_unit_interval_and_invariant_to_cluster_ids(pair, seed, threshold):
    true, pred = pair
    rng = np.random.default_rng(seed)
    relevances = {c: rng.random(3) for c in set(pred)}
    new_pred, mapping = _relabel(pred, seed)
    new_relevances = {mapping[c]: r for c, r in relevances.items()}
    new_true, _ = _relabel(true, seed + 1)

    for score_of in (
        lambda t, p, r: accuracy(t, p),
        lambda t, p, r: clustering_error_all_dims(t, p),
        lambda t, p, r: clustering_error(t, p, r, threshold=threshold),
    ):
        score = score_of(true, pred, relevances)
        assert 0.0 <= score <= 1.0
        assert score_of(new_true, new_pred, new_relevances) == pytest.approx(score)
    assert n_clusters(new_pred) == n_clusters(pred) == len(set(pred))


@settings(max_examples=100, deadline=None)
@given(labelings, st.integers(0, 2**32 - 1))
def test_relabelled_truth_is_perfect_and_full_space_ce_is_symmetric(pair, seed):
    true, pred = pair
    same, _ = _relabel(true, seed)
    assert accuracy(true, same) == 1.0
    assert clustering_error_all_dims(true, same) == 1.0
    assert clustering_error_all_dims(true, pred) == pytest.approx(clustering_error_all_dims(pred, true))
    # CE never exceeds accuracy in full space: a matched cluster's intersection is at
    # most its majority count
    assert clustering_error_all_dims(true, pred) <= accuracy(true, pred) + 1e-12


# ------------------------------------------------------------------ max_matching


@settings(max_examples=300, deadline=None)
@given(st.integers(0, 9), st.integers(0, 9), st.sampled_from([2, 3, 50, 10 ** 6]), st.integers(0, 2 ** 32))
def test_max_matching_is_scipys_optimal_assignment(rows, cols, high, seed):
    """The clustering error's matching (semmap.core.metrics.max_matching) reaches the same
    optimum as scipy's linear_sum_assignment, ties (small ranges) included."""
    from scipy.optimize import linear_sum_assignment

    w = np.random.default_rng(seed).integers(0, high, (rows, cols))
    expected = 0
    if w.size:
        r, c = linear_sum_assignment(w, maximize=True)
        expected = int(w[r, c].sum())
    assert max_matching(w) == expected


def test_max_matching_by_hand():
    assert max_matching(np.zeros((0, 3), dtype=np.int64)) == 0
    assert max_matching(np.array([[5]])) == 5
    # the greedy choice (9) is not the best: 8 + 7
    assert max_matching(np.array([[9, 8], [7, 0]])) == 15
    assert max_matching(np.array([[9, 8], [7, 0]]).T) == 15
