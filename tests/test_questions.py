"""Which places the robot asks a person to name (semmap.core.questions): the choice of the
places and the reason given, on cases worked out by hand."""
from __future__ import annotations

import json
import os

import numpy as np
import pytest

from semmap.core.questions import METHODS, SUGGESTING, choose_places, question_reason

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
NO_EDGES = np.zeros((0, 2), dtype=np.int64)


# ------------------------------------------------------------------- the choice
def test_the_methods_of_choose_places_by_hand():
    """Nine places on a line: four empty ones, one between, four others. The greedy
    k-median's first question is the one between (the medoid); its group is everything,
    whose most typical place is an empty one; the densest place too."""
    Y = np.array([[0.0]] * 4 + [[0.2]] + [[0.5]] * 4)
    E = np.zeros((0, 2), dtype=np.int64)
    ask = lambda method, n=1, named=(): choose_places([Y], [E], list(named), n, method=method, neighbours=2)
    assert ask("kmedian") == ask("kmedoids") == [(0, 4)]  # place 4 is the medoid of all nine
    assert ask("typical") == ask("densest") == [(0, 0)]
    # two questions: one per group (the medoids of the two groups the greedy leaves)
    assert ask("kmedoids", 2) == [(0, 0), (0, 5)]
    assert ask("typical", 2) == [(0, 0), (0, 5)]
    # places named already are never asked again, and what they stand for counts as named
    assert ask("kmedian", 1, [(0, 0)]) == [(0, 5)]
    assert ask("densest", 1, [(0, 0)]) == [(0, 5)]  # with places named, no densest start
    for method in METHODS:
        assert len(ask(method, 20)) == 9  # at most every place
        assert ask(method, 0) == []
    with pytest.raises(ValueError, match="method"):
        ask("nearest")


@pytest.mark.parametrize("seed,n_places,dims,n", [(3, 60, 3, 12), (0, 40, 2, 8), (1, 90, 2, 15), (2, 25, 2, 25),
                                                   (4, 70, 2, 30)])
def test_choose_places_is_the_greedy_k_median_evaluated_every_time(seed, n_places, dims, n):
    """The lazily evaluated greedy chooses exactly what evaluating every place's gain at
    each step does (ties: the lowest index), on random vectors with many repeats (many
    ties), up to every place asked."""
    from scipy.spatial.distance import cdist

    X = np.round(np.random.default_rng(seed).random((n_places, dims)), 1)
    D = cdist(X, X)
    chosen = [int(np.argmin(D.sum(axis=1)))]  # the medoid first
    reach = D[chosen[0]].copy()
    while len(chosen) < n:
        gain = np.maximum(reach[None, :] - D, 0.0).sum(axis=1)
        gain[chosen] = -np.inf
        chosen.append(int(np.argmax(gain)))
        reach = np.minimum(reach, D[chosen[-1]])
    picks = choose_places([X], [NO_EDGES], [], n, method="kmedian", context=0.0)
    assert [j for _, j in picks] == chosen


def test_no_question_for_a_count_below_one():
    Y = np.array([[0.0], [1.0]])
    for method in METHODS:
        assert choose_places([Y], [NO_EDGES], [], 0, method=method) == []
        assert choose_places([Y], [NO_EDGES], [], -1, method=method) == []


def test_a_question_that_stands_for_itself_alone_is_kept_without_a_warning():
    """Three places, far apart: each question's group is itself, of typicality 0. The
    medoid first (10: 30 from the others), then the place that brings the most closer
    (30: 20 nearer), then the last."""
    import warnings

    Y = np.array([[0.0], [10.0], [30.0]])
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no mean of an empty slice
        assert choose_places([Y], [NO_EDGES], [], 3, method="typical", context=0.0) == [(0, 1), (0, 2), (0, 0)]
        assert choose_places([Y[:1]], [NO_EDGES], [], 1, method="densest", context=0.0) == [(0, 0)]


def test_the_densest_place_is_the_one_nearest_to_its_neighbours():
    """"densest" asks first about the place with the smallest mean distance to its
    ``neighbours`` nearest other places, written out here with a sort per place."""
    rng = np.random.default_rng(7)
    X = np.vstack([rng.normal(0.0, 1.0, (12, 2)), rng.normal(4.0, 0.3, (5, 2))])
    D = np.sqrt(((X[:, None, :] - X[None, :, :]) ** 2).sum(axis=-1))
    for k in (1, 3, 6, len(X) - 1, len(X) + 5):  # up to every other place (and more asked for)
        typicality = [np.sort(np.delete(D[j], j))[:min(k, len(X) - 1)].mean() for j in range(len(X))]
        picks = choose_places([X], [NO_EDGES], [], 1, method="densest", neighbours=k, context=0.0)
        assert picks == [(0, int(np.argmin(typicality)))], k


def test_the_shipped_chooser_is_what_the_tuning_picked():
    """SUGGESTING is the naming experiment's choice on its training conditions, as the
    recorded `semmap reproduce all` of tests/data/f5da02e has it."""
    with open(os.path.join(REPO, "tests", "data", "f5da02e", "reproduce_all.json")) as f:
        recorded = json.load(f)
    assert SUGGESTING == recorded["naming"]["tuning"]["shipped"]["suggesting"]


def test_the_choice_s_options_are_keywords():
    Y = np.array([[0.0], [1.0]])
    with pytest.raises(TypeError):
        choose_places([Y], [NO_EDGES], [], 1, 0.0)  # context, by position


# ------------------------------------------------------------------- the reason
NAMES = ["desk", "monitor", "stove", "bed"]


@pytest.mark.parametrize("objects,named,nearest,reason", [
    # nothing named yet: the objects seen here, at most two, the most certain first
    ([0.8, 0.9, 0.0, 0.0], [], None, "no place is named yet; monitor and desk were seen here"),
    ([0.8, 0.9, 0.5, 0.0], [], None, "no place is named yet; monitor and desk were seen here"),
    ([0.3, 0.0, 0.0, 0.29], [], None, "no place is named yet; desk was seen here"),  # 0.3 counts as seen
    ([0.0, 0.1, 0.0, 0.0], [], None, "no place is named yet; nothing was seen here, as in many places"),
    # named places: what none of them has seen (0.3 counts as seen there too)
    ([0.8, 0.9, 0.0, 0.0], [[0.0, 0.0, 0.9, 0.0]], "kitchen",
     "no named place has seen monitor and desk (the nearest named place is called kitchen)"),
    ([0.8, 0.9, 0.0, 0.0], [[0.0, 0.3, 0.9, 0.0], [0.1, 0.0, 0.0, 0.0]], "kitchen",
     "no named place has seen desk (the nearest named place is called kitchen)"),
    ([0.8, 0.9, 0.0, 0.0], [0.0, 0.29, 0.9, 0.0], None, "no named place has seen monitor and desk"),  # one row
    ([0.8, 0.9, 0.0, 0.0], [[0.3, 0.0, 0.0, 0.0], [0.0, 0.95, 0.0, 0.0]], "office",
     "it stands for many places unlike the named ones (the nearest named place is called office)"),
    ([0.0, 0.2, 0.0, 0.0], [[0.0, 0.0, 0.9, 0.0]], None,
     "little was seen here, as in many places, and none of them is named"),
])
def test_the_reason_by_hand(objects, named, nearest, reason):
    assert question_reason(np.array(objects), np.array(named, dtype=np.float64), NAMES, nearest) == reason
